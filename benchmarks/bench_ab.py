"""Same-process A/B of two graspopt source trees on bench_core.py's cases, interleaved grasp by grasp.

Both trees are imported into one process (their modules swapped in and out of
``sys.modules``); for every grasp, each tree's call runs ``--reps`` times in
alternation (order swapped each repetition), so a slow spell of this shared
machine hits both alike.  A tree builds its own ``Grasp`` from the same arrays
before timing (as bench_core.py does).  The table gives, per case, the median
over grasps of each tree's per-grasp best time and the median of the
per-grasp ratio B/A (below 1: B is faster).

    git worktree add ../graspopt-old <commit>     # a checkout of the earlier version to compare against
    python benchmarks/bench_ab.py ../graspopt-old . --n 200 --reps 3

The markdown table is written to ``--out`` (default ``benchmarks/results/bench_ab.md``).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path
from typing import Any, Callable

import numpy as np
from tqdm import tqdm

HERE = Path(__file__).resolve().parent
CASES = [(2, "soft"), (3, "point"), (4, "point"), (5, "point")]
GRAVITY = np.array([0, 0, -9.81 * 0.2, 0, 0, 0])


def load(tree: Path) -> tuple[Any, dict[str, Any]]:
    """Import graspopt from ``tree``; its modules, to swap in before each of its calls."""
    for k in [k for k in sys.modules if k == "graspopt" or k.startswith("graspopt.")]:
        del sys.modules[k]
    sys.path.insert(0, str(tree))
    import graspopt
    sys.path.remove(str(tree))
    assert graspopt.__file__.startswith(str(tree)), graspopt.__file__
    g = graspopt.Grasp.from_arrays([[0.05, 0, 0], [-0.05, 0, 0]], [[1, 0, 0], [-1, 0, 0]], mu=0.5, model="soft",
                                   torsion=0.005)
    for call in analyses(graspopt).values():   # every lazy import happens now, inside this tree
        call(g)
    return graspopt, {k: v for k, v in sys.modules.items() if k == "graspopt" or k.startswith("graspopt.")}


def use(mods: dict[str, Any]) -> None:
    """Make ``mods`` (one tree's modules) the graspopt that imports see."""
    for k in [k for k in sys.modules if k == "graspopt" or k.startswith("graspopt.")]:
        del sys.modules[k]
    sys.modules.update(mods)


def analyses(go: Any) -> dict[str, Callable[[Any], Any]]:
    return {"force_closure": go.force_closure,
            "min_friction": go.min_friction,
            "distribute_forces": lambda g: go.distribute_forces(g, GRAVITY, objective="min_total_normal",
                                                                max_normal_force=20.0)}


def time_case(trees: list[tuple[Any, dict[str, Any]]], name: str, m: int, model: str, n: int,
              reps: int) -> tuple[float, float, float]:
    """(median A, median B, median ratio B/A) in seconds over ``n`` grasps."""
    from bench_core import random_grasps   # the same grasps as bench_core.py (built with tree B's graspopt)

    arrays = [(g.points, g.normals) for g in random_grasps(m, n, seed=m, model=model)]
    per: list[list[float]] = [[], []]
    ratios = []
    for p, nrm in arrays:
        best = [np.inf, np.inf]
        grasps, calls = [], []
        for go, mods in trees:
            use(mods)
            grasps.append(go.Grasp.from_arrays(p, nrm, mu=0.5, model=model, torsion=0.005))
            calls.append(analyses(go)[name])
        for r in range(reps + 1):
            for i in ((0, 1) if r % 2 == 0 else (1, 0)):
                use(trees[i][1])
                t0 = time.perf_counter()
                calls[i](grasps[i])
                if r:   # the first pass warms both trees' caches for this grasp's structure
                    best[i] = min(best[i], time.perf_counter() - t0)
        per[0].append(best[0])
        per[1].append(best[1])
        ratios.append(best[1] / best[0])
    return float(np.median(per[0])), float(np.median(per[1])), float(np.median(ratios))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("tree_a", type=Path, help="source tree A (the baseline)")
    ap.add_argument("tree_b", type=Path, help="source tree B")
    ap.add_argument("--n", type=int, default=200, help="grasps per case (default 200)")
    ap.add_argument("--reps", type=int, default=3, help="timed calls per grasp and tree, the fastest counts")
    ap.add_argument("--out", type=Path, default=HERE / "results" / "bench_ab.md")
    args = ap.parse_args()
    trees = [load(args.tree_a.resolve()), load(args.tree_b.resolve())]
    sys.path.insert(0, str(HERE))
    rows = []
    jobs = [(a, m, md) for m, md in CASES for a in ("force_closure", "min_friction", "distribute_forces")]
    for a, m, md in tqdm(jobs, desc="cases"):
        ta, tb, ratio = time_case(trees, a, m, md, args.n, args.reps)
        rows.append(f"| {a} | {m} ({md}) | {ta * 1e6:.0f} | {tb * 1e6:.0f} | {ratio:.3f} |")
    head = [f"A = `{args.tree_a}`, B = `{args.tree_b}`: `python benchmarks/bench_ab.py A B --n {args.n} "
            f"--reps {args.reps}` (clarabel; per-grasp best of {args.reps} interleaved calls; medians over "
            f"{args.n} grasps, in microseconds).", "",
            "| analysis | m | A | B | B/A (median per grasp) |", "|---|---|---|---|---|"]
    text = "\n".join(head + rows) + "\n"
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(text)
    print(text)


if __name__ == "__main__":
    main()
