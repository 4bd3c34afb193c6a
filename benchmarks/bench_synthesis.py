"""Synthesis speed on the 16k-face YCB cracker box, and local search against pure sampling.

    python benchmarks/bench_synthesis.py            # 5 runs each, seeds 0..4
    python benchmarks/bench_synthesis.py --runs 2 --mesh problems/meshes/tm_fuze.obj

Also times the antipodal search on the same mesh scaled down (``--small-scale``, default 0.02: the
cracker box 5.6 mm across, far smaller than the gripper), and the first call on a mesh (``cold``: the
collision structures built) against later ones.

Prints a Markdown table (wall time per run, candidates per second through
each stage) and writes it with the raw numbers to benchmarks/results/.
"""

from __future__ import annotations

import argparse
import csv
import json
import time
import warnings
from pathlib import Path

import numpy as np
from tqdm import tqdm

import graspopt as go

HERE = Path(__file__).resolve().parent
DEFAULT_MESH = HERE.parent / "problems" / "meshes" / "ycb_003_cracker_box.obj"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--mesh", default=str(DEFAULT_MESH))
    ap.add_argument("--runs", type=int, default=5)
    ap.add_argument("--small-scale", type=float, default=0.02)
    ap.add_argument("--out", default=str(HERE / "results" / "bench_synthesis"))
    args = ap.parse_args()
    obj = go.ObjectMesh.load(args.mesh)
    gripper = go.ParallelJawGripper(max_width=0.085)
    go.clear_caches()
    t = time.perf_counter()
    go.synthesize_antipodal(obj, gripper, mu=0.5, top_k=10, seed=99)  # warm-up: BVHs, solver caches
    cold = time.perf_counter() - t
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")           # the small object triggers the units warning on purpose
        small = go.ObjectMesh.load(args.mesh, scale=args.small_scale)
    rows = []
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    with open(f"{out}.csv", "w", newline="") as fh:
        wr = csv.writer(fh)
        wr.writerow(["pipeline", "seed", "wall_s", "stats_json", "best_margin", "n_grasps"])
        for seed in tqdm(range(args.runs), desc="antipodal"):
            t = time.perf_counter()
            r = go.synthesize_antipodal(obj, gripper, mu=0.5, top_k=10, seed=seed)
            wall = time.perf_counter() - t
            rows.append(("antipodal", seed, wall, r.stats, len(r)))
            wr.writerow(["antipodal", seed, f"{wall:.4f}", json.dumps(r.stats), r[0].scores["margin"] if r else "",
                         len(r)])
            fh.flush()
        for seed in tqdm(range(args.runs), desc="antipodal, small object"):
            t = time.perf_counter()
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                r = go.synthesize_antipodal(small, gripper, mu=0.5, top_k=10, seed=seed)
            wall = time.perf_counter() - t
            rows.append(("antipodal small", seed, wall, r.stats, len(r)))
            wr.writerow(["antipodal small", seed, f"{wall:.4f}", json.dumps(r.stats),
                         r[0].scores["margin"] if r else "", len(r)])
            fh.flush()
        for ls in (True, False):
            name = "3-finger local search" if ls else "3-finger sampling only"
            for seed in tqdm(range(args.runs), desc=name):
                t = time.perf_counter()
                r = go.synthesize_multifinger(obj, 3, mu=0.5, top_k=5, seed=seed, local_search=ls)
                wall = time.perf_counter() - t
                rows.append((name, seed, wall, r.stats, [g.scores["margin"] for g in r]))
                wr.writerow([name, seed, f"{wall:.4f}", json.dumps(r.stats), r[0].scores["margin"] if r else "",
                             len(r)])
                fh.flush()

    lines = [f"Mesh: `{Path(args.mesh).name}` ({len(obj.mesh.faces)} faces), {args.runs} runs (seeds 0..{args.runs - 1}), "
             "2-core machine.", "",
             "| pipeline | median wall [s] | max wall [s] | stage throughput (median) |", "|---|---|---|---|"]
    for key, label in (("antipodal", "antipodal top-10 (collision-free approach)"),
                       ("antipodal small", f"antipodal top-10, mesh scaled x{args.small_scale:g} "
                                           f"({small.size * 1e3:.1f} mm across)")):
        ant = [r for r in rows if r[0] == key]
        st = ant[0][3]
        med = lambda k: float(np.median([r[3][k] for r in ant]))  # noqa: E731
        thr = (f"rays {st['rays'] / med('time_rays'):,.0f}/s; collision {st['poses_checked']:,.0f} poses in "
               f"{med('time_collision'):.3f} s; exact scoring {st['scored'] / med('time_scoring'):,.0f} grasps/s")
        walls = [r[2] for r in ant]
        lines.append(f"| {label} | {np.median(walls):.3f} | {max(walls):.3f} | {thr} |")
    lines.append(f"| antipodal top-10, first call on the mesh (caches cleared) | {cold:.3f} | {cold:.3f} | "
                 "includes building the collision structures |")
    for name in ("3-finger local search", "3-finger sampling only"):
        rs = [r for r in rows if r[0] == name]
        walls = [r[2] for r in rs]
        ev = np.median([r[3]["evaluations"] for r in rs])
        lines.append(f"| {name} top-5 | {np.median(walls):.3f} | {max(walls):.3f} | "
                     f"{ev:.0f} exact evaluations, {ev / np.median(walls):,.0f} evaluations/s |")
    lines += ["", "Same evaluation budget, 3 fingers, mu = 0.5: force-closure margin of the grasps found "
              "(mean over seeds).", "", "| search | best margin | mean of top-5 |", "|---|---|---|"]
    for name in ("3-finger local search", "3-finger sampling only"):
        rs = [r for r in rows if r[0] == name]
        best = np.mean([max(r[4]) for r in rs])
        top = np.mean([np.mean(r[4]) for r in rs])
        lines.append(f"| {name.split('3-finger ')[1]} | {best:.3f} | {top:.3f} |")
    text = "\n".join(lines)
    Path(f"{out}.md").write_text(text + "\n")
    print(text)


if __name__ == "__main__":
    main()
