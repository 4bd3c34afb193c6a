"""Throughput of graspopt.batch.min_friction against graspopt.min_friction, in the same run.

Random grasps (contacts on a 5 cm sphere, radial normals plus Gaussian noise 0.4, as in
``bench_batch.py``; soft fingers with 1 cm torsion length), per class:

* batch: median over ``--reps`` calls of N grasps each, with the single-grasp fallback (every grasp
  gets a certified bracket) and without it (``fallback=False``: the kernel's share alone);
* the single-grasp path, ``graspopt.min_friction`` on ``--single`` of the same grasps: median per call;
* agreement: on ``--agree`` grasps, the batch bracket and the single path's overlap to 1e-6
  (``lower_b <= mu_s (1 + 1e-6)`` and ``lower_s <= mu_b (1 + 1e-6)``);
* with ``--old DIR`` (another checkout of graspopt): the batch with fallback of that tree against this
  one in child processes, alternating ``--rounds`` times on the same grasps (each child: the median of
  ``--reps`` calls), the medians over the rounds and their ratio.

    PYTHONPATH=. python benchmarks/bench_batch_min_friction.py --n 20000 --agree 1000 [--old ../graspopt-old]

The markdown table goes to ``benchmarks/results/bench_batch_min_friction.md``.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from bench_batch import grasps, timed   # the same random grasps and timing as bench_batch.py

HERE = Path(__file__).resolve().parent
CLASSES = [("point", 3, None), ("point", 4, None), ("soft", 3, 0.01)]
REL = 1e-6


def child(model: str, m: int, n_grasps: int, reps: int) -> None:
    """Print the batch-with-fallback rate of this process's graspopt (``--child``)."""
    import graspopt.batch as gb

    p, n, _ = grasps(n_grasps, m, seed=m)
    kw = {"model": model, "torsion": 0.01 if model == "soft" else None}
    gb.min_friction(p[:8], n[:8], **kw)
    print(json.dumps(n_grasps / timed(lambda: gb.min_friction(p, n, **kw), reps)))


def ab_rates(old: Path, model: str, m: int, args: argparse.Namespace) -> tuple[float, float]:
    """Medians over ``args.rounds`` alternating child runs: (rate of the tree at ``old``, rate of this tree)."""
    rates: dict[str, list[float]] = {"old": [], "new": []}
    for _ in range(args.rounds):
        for name, tree in (("old", old), ("new", HERE.parent)):
            env = dict(os.environ, PYTHONPATH=f"{tree}{os.pathsep}{HERE}")
            out = subprocess.run([sys.executable, str(Path(__file__).resolve()), "--child", model, str(m),
                                  str(args.n), str(args.reps)], env=env, capture_output=True, text=True,
                                 check=True, cwd=tree)
            rates[name].append(float(out.stdout.strip().splitlines()[-1]))
    return float(np.median(rates["old"])), float(np.median(rates["new"]))


def main() -> None:
    if len(sys.argv) > 1 and sys.argv[1] == "--child":
        child(sys.argv[2], int(sys.argv[3]), int(sys.argv[4]), int(sys.argv[5]))
        return
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--n", type=int, default=20000, help="grasps per batch call (default 20000)")
    ap.add_argument("--reps", type=int, default=3, help="batch calls per setting, the median counts")
    ap.add_argument("--single", type=int, default=200, help="grasps timed on the single path (default 200)")
    ap.add_argument("--agree", type=int, default=1000, help="grasps checked against the single path")
    ap.add_argument("--old", type=Path, default=None, help="another graspopt checkout to compare against")
    ap.add_argument("--rounds", type=int, default=3, help="alternating child runs per tree with --old")
    ap.add_argument("--out", type=Path, default=HERE / "results" / "bench_batch_min_friction.md")
    args = ap.parse_args()

    import numba

    import graspopt as go
    import graspopt.batch as gb

    threads = numba.get_num_threads()
    rows: list[str] = []
    ab_rows: list[str] = []
    for model, m, torsion in CLASSES:
        p, n, _ = grasps(args.n, m, seed=m)
        kw = {"model": model, "torsion": torsion}
        gb.min_friction(p[:8], n[:8], **kw)                     # compile / load the cache
        full = args.n / timed(lambda: gb.min_friction(p, n, **kw), args.reps)
        r = gb.min_friction(p, n, fallback=False, **kw)
        kernel = args.n / timed(lambda: gb.min_friction(p, n, fallback=False, **kw), args.reps)
        k = r.status == "kernel"
        per = []
        for i in range(args.single):
            g = go.Grasp.from_arrays(p[i], n[i], mu=1.0, model=model, torsion=torsion or 0.0)
            t = time.perf_counter()
            go.min_friction(g)
            per.append(time.perf_counter() - t)
        single_rate = 1.0 / float(np.median(per))
        ra = gb.min_friction(p[:args.agree], n[:args.agree], **kw)
        agree = 0
        for i in range(args.agree):
            s = go.min_friction(go.Grasp.from_arrays(p[i], n[i], mu=1.0, model=model, torsion=torsion or 0.0))
            agree += int(ra.lower[i] <= s.mu * (1 + REL) and s.lower <= ra.mu[i] * (1 + REL))
        gaps = r.gap[k & np.isfinite(r.gap)]
        rows.append(f"| {model}, m = {m} | {full:,.0f} | {kernel:,.0f} | {single_rate:,.0f} | "
                    f"{full / single_rate:.1f}x | {k.mean():.1%} | {np.mean(r.solves[k]):.2f} | "
                    f"{np.quantile(gaps, 0.99):.1e} | {agree} / {args.agree} |")
        print(rows[-1], flush=True)
        if args.old is not None:
            old_rate, new_rate = ab_rates(args.old, model, m, args)
            ab_rows.append(f"| {model}, m = {m} | {old_rate:,.0f} | {new_rate:,.0f} | {new_rate / old_rate:.2f} |")
            print(ab_rows[-1], flush=True)
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    lines = ["# bench_batch_min_friction: graspopt.batch.min_friction against graspopt.min_friction", "",
             f"`python benchmarks/bench_batch_min_friction.py --n {args.n} --reps {args.reps} --single "
             f"{args.single} --agree {args.agree}`; numba threads: {threads}, load average at the end: {load:.2f} "
             "(the machine is shared).", "",
             "Grasps per second with a certified bracket (batch: median of the calls of N grasps; single path: "
             "1 / median per call):", "",
             "| class | batch, with fallback | kernel share alone | single path | ratio (with fallback / single) | "
             "closed by the kernel | kernel solves per grasp (mean) | kernel gap, 99th percentile | "
             "brackets overlapping the single path's (1e-6) |",
             "|---|---|---|---|---|---|---|---|---|"] + rows
    if ab_rows:
        lines += ["", f"Batch with fallback, the checkout `{os.path.relpath(args.old, HERE.parent)}` (old) against this "
                  f"tree (new): child processes alternating {args.rounds} times, medians over the rounds of each "
                  "child's median of the calls, grasps per second:", "",
                  "| class | old | new | new / old |", "|---|---|---|---|"] + ab_rows
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
