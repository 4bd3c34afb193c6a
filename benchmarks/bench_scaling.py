"""Time per contact from m = 3 to m = 128, with graspopt's BLAS pinning on and off in the same run.

graspopt runs its own small linear algebra on one BLAS thread (:mod:`graspopt._blas`); multithreaded
OpenBLAS on tiny matrices costs far more than the arithmetic.  This script times ``force_closure``,
``min_friction`` and ``distribute_forces`` on random point-contact grasps for growing m, and exact
epsilon for small m, twice per round: pinned (the default) and unpinned (BLAS left as the process
has it), alternating so that a slow spell of the shared machine hits both.  The table shows the best
per-round median, the time per contact and the unpinned/pinned ratio; every measurement goes to a CSV
as it is taken.

    python benchmarks/bench_scaling.py                    # 3 rounds
    python benchmarks/bench_scaling.py --busy 1           # with one other core kept busy
    python benchmarks/bench_scaling.py --rounds 1 --n 10  # quick look

Multithreaded BLAS hurts most when the other cores are busy (a loaded workstation, a thread or process
pool, CI): ``--busy N`` starts N processes that spin on the CPU for the whole run.
"""

from __future__ import annotations

import argparse
import csv
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
from tqdm import tqdm

import graspopt as go
from graspopt import _blas

SIZES = (3, 4, 8, 16, 32, 64, 128)
EPS_SIZES = (3, 4, 6, 8)


def random_grasps(m: int, n: int, seed: int) -> list:
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(n):
        p = rng.normal(size=(m, 3))
        p /= np.linalg.norm(p, axis=1, keepdims=True)
        out.append(go.Grasp.from_arrays(0.05 * p, p + 0.25 * rng.normal(size=(m, 3)), mu=0.5))
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--n", type=int, default=40, help="grasps per case and round (default 40)")
    ap.add_argument("--rounds", type=int, default=3, help="rounds; the table shows the best median (default 3)")
    ap.add_argument("--busy", type=int, default=0, help="processes spinning on the CPU during the run (default 0)")
    ap.add_argument("--out", default=str(Path(__file__).parent / "results" / "bench_scaling.csv"))
    args = ap.parse_args()
    spinners = [subprocess.Popen([sys.executable, "-c", "while True: pass"]) for _ in range(args.busy)]
    try:
        run(args)
    finally:
        for s in spinners:
            s.kill()


def run(args: argparse.Namespace) -> None:
    gravity = np.array([0, 0, -9.81 * 0.2, 0, 0, 0])
    analyses = {
        # Clarabel throughout (the compiled single-grasp route uses no BLAS): this measures BLAS threads
        "force_closure": (SIZES, lambda g: go.force_closure(g, backend="clarabel")),
        "min_friction": (SIZES, lambda g: go.min_friction(g)),
        "distribute_forces": (SIZES, lambda g: go.distribute_forces(g, gravity, max_normal_force=50.0)),
        "epsilon (exact, rtol 1e-2)": (EPS_SIZES, lambda g: go.quality.epsilon(g, rtol=1e-2)),
    }
    libs = _blas.blas_threads()
    print(f"BLAS libraries and their threads: {libs}; cores available: {len(os.sched_getaffinity(0))}; "
          f"busy processes: {args.busy}")
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    new = not os.path.exists(args.out)
    fh = open(args.out, "a", newline="")
    wr = csv.writer(fh)
    if new:
        wr.writerow(["analysis", "m", "blas", "busy", "round", "grasp", "seconds"])
    jobs = [(a, m, mode) for a, (sizes, _) in analyses.items() for m in sizes for mode in ("pinned", "unpinned")]
    best: dict = {}
    saved = _blas._libs
    try:
        for rnd, (analysis, m, mode) in tqdm([(r, j) for r in range(args.rounds) for j in jobs],
                                             desc="rounds x cases"):
            fn = analyses[analysis][1]
            _blas._libs = saved if mode == "pinned" else []     # [] = no library to pin: BLAS as it is
            grasps = random_grasps(m, args.n, seed=m)
            for g in random_grasps(m, 2, seed=1000 + m):
                fn(g)                                            # warm the caches
            times = []
            for i, g in enumerate(grasps):
                t0 = time.perf_counter()
                fn(g)
                dt = time.perf_counter() - t0
                times.append(dt)
                wr.writerow([analysis, m, mode, args.busy, rnd, i, f"{dt:.7f}"])
            fh.flush()
            key = (analysis, m, mode)
            best[key] = min(best.get(key, np.inf), float(np.median(times)))
    finally:
        _blas._libs = saved
        fh.close()
    print(f"\nbest per-round median over {args.rounds} rounds of {args.n} grasps, {args.busy} busy processes "
          f"(CSV: {args.out})")
    print("| analysis | m | pinned [us] | per contact [us] | unpinned [us] | unpinned / pinned |")
    print("|---|---|---|---|---|---|")
    for analysis, (sizes, _) in analyses.items():
        for m in sizes:
            a, b = best[(analysis, m, "pinned")], best[(analysis, m, "unpinned")]
            print(f"| {analysis} | {m} | {a * 1e6:.0f} | {a * 1e6 / m:.0f} | {b * 1e6:.0f} | {b / a:.2f}x |")


if __name__ == "__main__":
    main()
