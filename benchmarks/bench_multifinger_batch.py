"""synthesize_multifinger with graspopt.batch against one program per set, in one process.

Three versions, alternating per seed:

* ``loop``: one margin program (and its dual gradient) per set everywhere (numba hidden from the
  synthesis module);
* ``batched sampling``: the sampled sets scored in one graspopt.batch call, the local search one program
  per move (the batch's forward-difference gradients switched off);
* ``batched``: the sampling and every local-search iteration (moves and their forward-difference
  gradients) in one graspopt.batch call each.

    PYTHONPATH=. python benchmarks/bench_multifinger_batch.py --runs 4
    PYTHONPATH=. python benchmarks/bench_multifinger_batch.py --runs 16 --local-search-only \
        --versions "batched sampling" batched --mesh problems/meshes/tm_fuze.obj problems/meshes/pb_domino.obj
"""

from __future__ import annotations

import argparse
import time
from contextlib import contextmanager
from pathlib import Path
from typing import Any, Iterator

import numpy as np

import graspopt as go
from graspopt.synthesis import multifinger

HERE = Path(__file__).resolve().parent
MESHES = HERE.parent / "problems" / "meshes"
VERSIONS = ("loop", "batched sampling", "batched")


@contextmanager
def version(name: str) -> Iterator[None]:
    """``name`` of VERSIONS for the calls inside the block."""
    real_available, real_moves = multifinger.available, multifinger._Evaluator.batch_moves
    if name == "loop":
        multifinger.available = lambda module: False  # type: ignore[assignment]
    elif name == "batched sampling":
        multifinger._Evaluator.batch_moves = lambda self, *args: None  # type: ignore[method-assign,assignment]
    try:
        yield
    finally:
        multifinger.available = real_available  # type: ignore[assignment]
        multifinger._Evaluator.batch_moves = real_moves  # type: ignore[method-assign]


def run(obj: go.ObjectMesh, seed: int, local_search: bool) -> tuple[float, float, float, Any]:
    """Wall time, best margin, mean margin of the top 5, stats."""
    t = time.perf_counter()
    r = go.synthesize_multifinger(obj, 3, mu=0.5, top_k=5, seed=seed, local_search=local_search)
    wall = time.perf_counter() - t
    margins = [g.scores["margin"] for g in r]
    return wall, margins[0] if margins else float("nan"), float(np.mean(margins)) if margins else float("nan"), r.stats


def table(obj: go.ObjectMesh, name: str, runs: int, versions: list[str], sampling: bool) -> None:
    rows: dict[tuple[str, bool], list[tuple[float, float, float, Any]]] = {}
    for seed in range(runs):
        for v in (versions if seed % 2 == 0 else versions[::-1]):
            with version(v):
                for ls in (True, False) if sampling else (True,):
                    if ls or v != "batched sampling":     # without local search it is "batched"
                        rows.setdefault((v, ls), []).append(run(obj, seed, ls))
    print(f"Mesh `{name}`, seeds 0-{runs - 1}, 3 fingers, mu = 0.5, top 5 (wall time and local-search time: "
          "medians; margins: means over the seeds):")
    print()
    print(f"| search | version | wall [s] | local search [s] | speed-up (wall, against {versions[0]}) | best margin "
          "| top-5 mean margin | evaluations | batch rows |")
    print("|---|---|---|---|---|---|---|---|---|")
    for ls in (True, False) if sampling else (True,):
        ref = np.median([x[0] for x in rows[next((v, ls) for v in versions if (v, ls) in rows)]])
        for v in versions:
            if (v, ls) not in rows:
                continue
            r = rows[(v, ls)]
            wall = np.median([x[0] for x in r])
            t_ls = np.median([x[3].get("time_local_search", 0.0) for x in r])
            print(f"| {'local search' if ls else 'sampling only'} | {v} | {wall:.3f} | {t_ls:.3f} | {ref / wall:.1f}x "
                  f"| {np.mean([x[1] for x in r]):.4f} | {np.mean([x[2] for x in r]):.4f} "
                  f"| {np.median([x[3]['evaluations'] for x in r]):.0f} "
                  f"| {np.median([x[3]['batch_rows'] for x in r]):.0f} |")
    print()


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--mesh", nargs="+", default=[str(MESHES / "ycb_003_cracker_box.obj")])
    ap.add_argument("--runs", type=int, default=4)
    ap.add_argument("--versions", nargs="+", choices=VERSIONS, default=list(VERSIONS),
                    help="the first is the reference of the speed-ups")
    ap.add_argument("--local-search-only", action="store_true", help="skip the sampling-only searches")
    args = ap.parse_args()
    for path in args.mesh:
        obj = go.ObjectMesh.load(path)
        go.synthesize_multifinger(obj, 3, mu=0.5, top_k=5, seed=0)       # warm up (kernel compiled or loaded)
        table(obj, Path(path).name, args.runs, args.versions, not args.local_search_only)


if __name__ == "__main__":
    main()
