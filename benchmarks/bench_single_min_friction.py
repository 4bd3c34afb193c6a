"""Single grasps through the public API: ``graspopt.min_friction`` with its compiled route, against Clarabel
and against ``graspopt.force_closure`` on the same grasps in the same run.

For each class, ``--n`` random grasps (contacts on a 5 cm sphere, normals radial plus Gaussian noise 0.4;
soft fingers with torsion length 5 mm) are built once; then, grasp by grasp and ``--reps`` times each in
turn, ``graspopt.force_closure(g)`` (default: its kernel route), ``graspopt.min_friction(g)`` (default: the
compiled route where it applies) and ``graspopt.min_friction(g, backend="clarabel")`` (the general path)
are timed, so a slow spell of this shared machine hits all three alike.  Reported: the median over grasps
of each call's best time, the median over grasps of the per-grasp ratios min_friction / force_closure and
Clarabel / min_friction, the share of the grasps the route decided (``backend == "kernel"``), and the
median of the route's own time where it decided.

    python benchmarks/bench_single_min_friction.py --n 200 --reps 7

Writes the table to ``--out`` (default ``benchmarks/results/single_min_friction.md``).
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path

import numpy as np

import graspopt as go
from bench_single_kernel import best   # the fastest of reps calls

HERE = Path(__file__).resolve().parent
CLASSES = [("point", 3), ("point", 4), ("point", 6), ("soft", 2), ("soft", 3)]


def make(rng: np.random.Generator, model: str, m: int) -> go.Grasp:
    p = rng.normal(size=(m, 3))
    p *= 0.05 / np.linalg.norm(p, axis=1, keepdims=True)
    n = p / 0.05 + 0.4 * rng.normal(size=(m, 3))
    kw = {"torsion": 0.005} if model == "soft" else {}
    return go.Grasp.from_arrays(p, n, mu=rng.uniform(0.2, 1.0, m), model=model, **kw)


def row(model: str, m: int, n: int, reps: int, seed: int) -> str:
    rng = np.random.default_rng(seed)
    grasps = [make(rng, model, m) for _ in range(n)]
    go.force_closure(grasps[0])   # compile or load the kernels outside the timings
    go.min_friction(grasps[0])
    fc, mf, cl, routed = [], [], [], []
    for g in grasps:
        fc.append(best(lambda: go.force_closure(g), reps))
        mf.append(best(lambda: go.min_friction(g), reps))
        cl.append(best(lambda: go.min_friction(g, backend="clarabel"), reps))
        routed.append(go.min_friction(g).backend == "kernel")
    fc_a, mf_a, cl_a, used = np.array(fc), np.array(mf), np.array(cl), np.array(routed)
    own = f"{np.median(mf_a[used]) * 1e6:.1f}" if used.any() else "-"
    return (f"| {model}, m = {m} | {np.median(mf_a) * 1e6:.1f} | {np.median(fc_a) * 1e6:.1f} | "
            f"{np.median(mf_a / fc_a):.2f} | {np.median(cl_a) * 1e6:.1f} | {np.median(cl_a / mf_a):.1f}x | "
            f"{100 * used.mean():.0f}% | {own} |")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--n", type=int, default=200)
    ap.add_argument("--reps", type=int, default=7)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", type=Path, default=HERE / "results" / "single_min_friction.md")
    args = ap.parse_args()
    os.environ.pop("GRASPOPT_KERNEL", None)
    rows = [row(model, m, args.n, args.reps, args.seed + 10 * m) for model, m in CLASSES]
    load = os.getloadavg()[0]
    text = "\n".join([
        "# bench_single_min_friction: graspopt.min_friction's compiled route against Clarabel and force_closure",
        "",
        f"`python benchmarks/bench_single_min_friction.py --n {args.n} --reps {args.reps} --seed {args.seed}`; "
        f"load average at the end: {load:.2f} (the machine is shared).",
        "",
        "Microseconds per call, medians over grasps of each call's best of the repetitions (the same grasps and "
        "the same run for all three calls); ratios are medians of the per-grasp ratios:",
        "",
        "| class | min_friction (us) | force_closure (us) | min_friction / force_closure | "
        "min_friction, Clarabel (us) | Clarabel / min_friction | decided by the kernel | "
        "min_friction where the kernel decided (us) |",
        "|---|---|---|---|---|---|---|---|",
        *rows,
        "",
        "",
    ])
    args.out.write_text(text)
    print(text)


if __name__ == "__main__":
    main()
