"""Single grasps through the public API: ``graspopt.force_closure`` with the compiled kernel against Clarabel.

For each class, ``--n`` random grasps (contacts on a 5 cm sphere, normals radial plus Gaussian
noise 0.4, ``mu`` uniform in [0.2, 1]) are built once; then every grasp is timed through
``graspopt.force_closure(g)`` with ``GRASPOPT_KERNEL`` unset (the kernel decides where it can) and
set to ``off`` (Clarabel), alternating per grasp and ``--reps`` times, so a slow spell of this shared
machine hits both alike.  Reported: the median over grasps of each route's best time, their ratio,
the share the kernel decided, and the median time of ``Grasp.from_arrays`` (input validation) for
the same arrays.

    python benchmarks/bench_single_kernel.py --n 300 --reps 5

Writes the table to ``--out`` (default ``benchmarks/results/single_kernel.md``).
"""

from __future__ import annotations

import argparse
import os
import time
from pathlib import Path
from typing import Any, Callable

import numpy as np
from tqdm import tqdm

import graspopt as go

HERE = Path(__file__).resolve().parent
CLASSES = [("point", 3), ("point", 4), ("point", 6), ("soft", 2), ("soft", 3)]


def make(rng: np.random.Generator, model: str, m: int) -> tuple[Any, ...]:
    p = rng.normal(size=(m, 3))
    p *= 0.05 / np.linalg.norm(p, axis=1, keepdims=True)
    n = p / 0.05 + 0.4 * rng.normal(size=(m, 3))
    kw = {"torsion": 0.005} if model == "soft" else {}
    return p, n, rng.uniform(0.2, 1.0, m), model, kw


def best(fn: Callable[[], Any], reps: int, env: str | None = None) -> float:
    """The fastest of ``reps`` calls of ``fn`` in seconds, with ``GRASPOPT_KERNEL`` set to ``env`` (None: unset)."""
    if env is None:
        os.environ.pop("GRASPOPT_KERNEL", None)
    else:
        os.environ["GRASPOPT_KERNEL"] = env
    out = np.inf
    for _ in range(reps):
        t = time.perf_counter()
        fn()
        out = min(out, time.perf_counter() - t)
    return out


def row(model: str, m: int, n: int, reps: int, seed: int) -> str:
    rng = np.random.default_rng(seed)
    data = [make(rng, model, m) for _ in range(n)]
    grasps = [go.Grasp.from_arrays(p, nn, mu=mu, model=mdl, **kw) for p, nn, mu, mdl, kw in data]
    go.force_closure(grasps[0])   # compile or load the kernel outside the timings
    kern, clar, build, used = [], [], [], 0
    for (p, nn, mu, mdl, kw), g in zip(tqdm(data, desc=f"{model} m={m}", leave=False), grasps):
        build.append(best(lambda: go.Grasp.from_arrays(p, nn, mu=mu, model=mdl, **kw), reps, None))
        k = best(lambda: go.force_closure(g), reps, None)
        c = best(lambda: go.force_closure(g), reps, "off")
        kern.append(k)
        clar.append(c)
        os.environ.pop("GRASPOPT_KERNEL", None)
        used += go.force_closure(g).backend == "kernel"
    k_us, c_us = np.median(kern) * 1e6, np.median(clar) * 1e6
    ratio = np.median(np.array(clar) / np.array(kern))
    return (f"| {model}, m = {m} | {k_us:.1f} | {c_us:.1f} | {ratio:.1f}x | {100 * used / n:.0f}% | "
            f"{np.median(build) * 1e6:.1f} |")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--n", type=int, default=300)
    ap.add_argument("--reps", type=int, default=5)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", type=Path, default=HERE / "results" / "single_kernel.md")
    args = ap.parse_args()
    rows = [row(model, m, args.n, args.reps, args.seed) for model, m in CLASSES]
    load = os.getloadavg()[0]
    text = "\n".join([
        "# bench_single_kernel: graspopt.force_closure on one grasp, compiled kernel against Clarabel", "",
        f"`python benchmarks/bench_single_kernel.py --n {args.n} --reps {args.reps}`; cores: {os.cpu_count()}, "
        f"load average at the end: {load:.2f} (the machine is shared).", "",
        "Microseconds per call, medians over grasps of the best of the repetitions (the Grasp built "
        "beforehand; building it, with its input checks, is the last column):", "",
        "| class | kernel route [us] | Clarabel [us] | speed-up (median per grasp) | kernel decided | "
        "`Grasp.from_arrays` [us] |",
        "|---|---|---|---|---|---|", *rows, ""])
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(text)
    print(text)


if __name__ == "__main__":
    main()
