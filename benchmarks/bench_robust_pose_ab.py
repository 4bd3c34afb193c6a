"""Same-process A/B of two graspopt source trees on graspopt.quality.robust_pose (100 samples, max_force 20 N).

Both trees are imported into one process (their modules swapped in and out of ``sys.modules``, as
``bench_ab.py`` does); on each mesh's best antipodal pose, the two trees' calls alternate (order
swapped every repetition), so a slow spell of this shared machine hits both alike.  Per tree: the
median and fastest wall time, and the median of this thread's CPU time per call; the per-repetition
ratio B/A; and whether both trees give the same per-sample verdicts and margins.

    python benchmarks/bench_robust_pose_ab.py ../graspopt-old . --reps 60

The markdown goes to ``--out`` (default ``benchmarks/results/bench_robust_pose_ab.md``).
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

HERE = Path(__file__).resolve().parent
MESHES = ("tm_fuze", "ycb_003_cracker_box")


def load(tree: Path) -> tuple[Any, dict[str, Any]]:
    """Import graspopt from ``tree``; its modules, to swap in before each of its calls."""
    for k in [k for k in sys.modules if k == "graspopt" or k.startswith("graspopt.")]:
        del sys.modules[k]
    sys.path.insert(0, str(tree))
    import graspopt
    sys.path.remove(str(tree))
    assert graspopt.__file__.startswith(str(tree)), graspopt.__file__
    return graspopt, {k: v for k, v in sys.modules.items() if k == "graspopt" or k.startswith("graspopt.")}


def use(mods: dict[str, Any]) -> None:
    for k in [k for k in sys.modules if k == "graspopt" or k.startswith("graspopt.")]:
        del sys.modules[k]
    sys.modules.update(mods)


def mesh_case(trees: list[tuple[Any, dict[str, Any]]], name: str, reps: int) -> tuple[str, bool]:
    path = HERE.parent / "problems" / "meshes" / f"{name}.obj"
    calls, results = [], []
    for go, mods in trees:   # each tree its own mesh object and pose (tree A's pose for both)
        use(mods)
        obj = go.ObjectMesh.load(path)
        pose = go.synthesize_antipodal(obj, mu=0.5, top_k=1, seed=0)[0].pose if not calls else pose
        call = (lambda go=go, obj=obj, pose=pose:
                go.quality.robust_pose(obj, pose, None, 0.5, max_force=20.0, samples=100, seed=0))
        results.append(call())   # warm-up (lazy imports, caches), inside this tree
        # keep the modules the call imported lazily (else every swap drops them and they load again)
        mods.update({k: v for k, v in sys.modules.items() if k == "graspopt" or k.startswith("graspopt.")})
        calls.append(call)
    wall: list[list[float]] = [[], []]
    cpu: list[list[float]] = [[], []]
    for r in range(reps):
        for i in ((0, 1) if r % 2 == 0 else (1, 0)):
            use(trees[i][1])
            c, t = time.thread_time(), time.perf_counter()
            calls[i]()
            wall[i].append(time.perf_counter() - t)
            cpu[i].append(time.thread_time() - c)
    a, b = results
    same = bool(np.array_equal(a.force_closure, b.force_closure) and np.array_equal(a.margins, b.margins)
                and np.array_equal(a.holds, b.holds))
    ratio = float(np.median(np.array(wall[1]) / np.array(wall[0])))
    ms = [1e3 * float(np.median(w)) for w in wall]
    fast = [1e3 * float(np.min(w)) for w in wall]
    cp = [1e3 * float(np.median(c)) for c in cpu]
    row = (f"| {name} | {ms[0]:.2f} | {ms[1]:.2f} | {ratio:.3f} | {fast[0]:.2f} | {fast[1]:.2f} | {cp[0]:.2f} | "
           f"{cp[1]:.2f} | {b.p_force_closure:.2f} | {b.p_hold:.2f} | {'yes' if same else 'NO'} |")
    return row, same


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("tree_a", type=Path, help="source tree A (the baseline)")
    ap.add_argument("tree_b", type=Path, help="source tree B")
    ap.add_argument("--reps", type=int, default=60, help="timed calls per tree and mesh")
    ap.add_argument("--out", type=Path, default=HERE / "results" / "bench_robust_pose_ab.md")
    args = ap.parse_args()
    trees = [load(args.tree_a.resolve()), load(args.tree_b.resolve())]
    load_before = os.getloadavg()
    rows = []
    for name in MESHES:
        row, _ = mesh_case(trees, name, args.reps)
        rows.append(row)
        print(row, flush=True)
    load_after = os.getloadavg()
    head = [f"A = `{args.tree_a}`, B = `{args.tree_b}`: `python benchmarks/bench_robust_pose_ab.py A B --reps "
            f"{args.reps}`; `robust_pose(obj, pose, mu=0.5, max_force=20, samples=100, seed=0)` on the best "
            f"antipodal pose; {args.reps} calls per tree, alternating; milliseconds, medians.  Load average "
            f"(1, 5, 15 min) before: {', '.join(f'{v:.2f}' for v in load_before)}; after: "
            f"{', '.join(f'{v:.2f}' for v in load_after)} (2 cores, shared).", "",
            "| mesh | A wall | B wall | B/A (median per repetition) | A fastest | B fastest | A CPU | B CPU | "
            "P(fc) | P(hold) | same verdicts and margins |", "|---|---|---|---|---|---|---|---|---|---|---|"]
    text = "\n".join(head + rows) + "\n"
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(text)
    print(text)


if __name__ == "__main__":
    main()
