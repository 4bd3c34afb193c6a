"""Same-process A/B of exact epsilon on the symmetric rings (m = 3, 5, 6), two graspopt source trees.

Both trees are imported into one process (as in bench_ab.py) and called alternately, order swapped each
repetition; the table gives each tree's fastest call, hull facets and bracket.

    git worktree add ../graspopt-old <commit>
    python benchmarks/bench_epsilon_ab.py ../graspopt-old . --reps 5
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_ab import load  # noqa: E402


def swap(mods: dict) -> None:
    for k in [k for k in sys.modules if k == "graspopt" or k.startswith("graspopt.")]:
        del sys.modules[k]
    sys.modules.update(mods)


def ring(go, m: int, mu: float = 0.5, a: float = 0.05):
    ang = 2 * np.pi * np.arange(m) / m
    n = np.stack([np.cos(ang), np.sin(ang), np.zeros(m)], axis=1)
    return go.Grasp.from_arrays(a * n, n, mu=mu)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("a", type=Path)
    ap.add_argument("b", type=Path)
    ap.add_argument("--reps", type=int, default=5)
    ap.add_argument("--rtol", type=float, default=1e-3)
    args = ap.parse_args()
    trees = [load(args.a.resolve()), load(args.b.resolve())]
    print("| ring | A: fastest [s] | A: facets | B: fastest [s] | B: facets | B/A | A bracket | B bracket |")
    print("|---|---|---|---|---|---|---|---|")
    for m in (3, 5, 6):
        best = [np.inf, np.inf]
        info: list = [None, None]
        for rep in range(args.reps):
            for k in ((0, 1) if rep % 2 == 0 else (1, 0)):
                go, mods = trees[k]
                swap(mods)
                g = ring(go, m)
                t = time.perf_counter()
                q = go.quality.epsilon(g, rtol=args.rtol)
                best[k] = min(best[k], time.perf_counter() - t)
                info[k] = q
        qa, qb = info
        print(f"| {m} at {360 // m} deg | {best[0]:.3f} | {qa.facets:,} | {best[1]:.3f} | {qb.facets:,} | "
              f"{best[1] / best[0]:.2f} | [{qa.lower:.6f}, {qa.upper:.6f}] | [{qb.lower:.6f}, {qb.upper:.6f}] |",
              flush=True)


if __name__ == "__main__":
    main()
