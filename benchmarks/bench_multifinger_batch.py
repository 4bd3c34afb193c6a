"""synthesize_multifinger with the sampling phase batched (graspopt.batch) against one program per set.

Same process, alternating per seed; the loop is forced by hiding numba from the synthesis module.

    PYTHONPATH=. python benchmarks/bench_multifinger_batch.py --runs 5
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

import graspopt as go
from graspopt.synthesis import multifinger

HERE = Path(__file__).resolve().parent


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--mesh", default=str(HERE.parent / "problems" / "meshes" / "ycb_003_cracker_box.obj"))
    ap.add_argument("--runs", type=int, default=5)
    args = ap.parse_args()
    obj = go.ObjectMesh.load(args.mesh)
    real = multifinger.available
    go.synthesize_multifinger(obj, 3, mu=0.5, top_k=5, seed=0)          # warm up (kernel compiled or loaded)
    rows: dict[tuple[str, bool], list[tuple[float, float, int]]] = {}
    for seed in range(args.runs):
        for batched in ((True, False) if seed % 2 == 0 else (False, True)):
            multifinger.available = real if batched else (lambda name: False)   # type: ignore[assignment]
            for ls in (True, False):
                t = time.perf_counter()
                r = go.synthesize_multifinger(obj, 3, mu=0.5, top_k=5, seed=seed, local_search=ls)
                wall = time.perf_counter() - t
                rows.setdefault(("local search" if ls else "sampling only", batched), []).append(
                    (wall, r[0].scores["margin"] if len(r) else float("nan"), r.stats["evaluations"]))
    multifinger.available = real
    print(f"Mesh `{Path(args.mesh).name}`, {args.runs} seeds, 3 fingers, top 5 (median wall time; best margin):")
    print()
    print("| search | one program per set [s] | batched sampling [s] | speed-up | best margin (loop / batch) |")
    print("|---|---|---|---|---|")
    for name in ("local search", "sampling only"):
        a, b = rows[(name, False)], rows[(name, True)]
        wa, wb = np.median([x[0] for x in a]), np.median([x[0] for x in b])
        ma, mb = np.median([x[1] for x in a]), np.median([x[1] for x in b])
        print(f"| {name} | {wa:.3f} | {wb:.3f} | {wa / wb:.1f}x | {ma:.3f} / {mb:.3f} |")


if __name__ == "__main__":
    main()
