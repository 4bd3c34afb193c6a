"""Wall time of graspopt.sim.lift_test per trial, in one process: decomposition, first trial, the rest.

For every mesh in problems/meshes: the collision geometry from scratch (CoACD for a concave mesh,
no disk cache), then ``--trials`` antipodal poses under each named setting; the first trial of a
setting also compiles the scene (MuJoCo) or connects the process's client (PyBullet).
Writes benchmarks/results/sim_speed.md (MuJoCo, the default) or the file given by ``--out``.

    PYTHONPATH=. python benchmarks/bench_sim_speed.py
    PYTHONPATH=. python benchmarks/bench_sim_speed.py --engine both --out benchmarks/results/sim_speed_pybullet.md
"""

from __future__ import annotations

import argparse
import glob
import os
import sys
import time
import warnings

import numpy as np

import graspopt as go
from graspopt.sim import ENGINES, lift_test, sim_geometry

HERE = os.path.dirname(os.path.abspath(__file__))
MESHES = os.path.join(os.path.dirname(HERE), "problems", "meshes")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--trials", type=int, default=10)
    ap.add_argument("--out", default=os.path.join(HERE, "results", "sim_speed.md"))
    ap.add_argument("--engine", choices=["mujoco", "pybullet", "both"], default="mujoco")
    args = ap.parse_args(argv)
    warnings.simplefilter("ignore", go.mesh.MeshRepairWarning)
    settings = [(e, s) for e in (sorted(ENGINES) if args.engine == "both" else [args.engine]) for s in ENGINES[e]]
    lines = ["# graspopt.sim.lift_test: wall time per trial (one process)\n",
             f"`PYTHONPATH=. python benchmarks/bench_sim_speed.py --trials {args.trials} --engine {args.engine}`; "
             f"load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores at the start; mu = 0.5, shake on, "
             "default schedule (2.1 s simulated, 2 ms steps).  `first` includes compiling the scene.\n",
             "| object | parts | geometry (s) | setting | first (s) | median (s) | max (s) | held |",
             "|---|---|---|---|---|---|---|---|"]
    for path in sorted(glob.glob(os.path.join(MESHES, "*.obj"))):
        name = os.path.splitext(os.path.basename(path))[0]
        obj = go.ObjectMesh.load(path)
        go.clear_caches()
        t = time.perf_counter()
        geometry = sim_geometry(obj)
        t_geometry = time.perf_counter() - t
        poses = [g.pose for g in go.synthesize_antipodal(obj, mu=0.5, top_k=args.trials)]
        for engine, setting in settings:
            times, held = [], 0
            for i, pose in enumerate(poses):
                r = lift_test(obj, pose, mu=0.5, seed=i, setting=setting, engine=engine)
                times.append(r.wall_time)
                held += r.success
            rest = np.array(times[1:]) if len(times) > 1 else np.array(times)
            lines.append(f"| {name} | {len(geometry.parts)} ({geometry.method}) | {t_geometry:.2f} | {setting} | "
                         f"{times[0]:.3f} | {np.median(rest):.3f} | {rest.max():.3f} | {held}/{len(poses)} |")
            print(lines[-1], file=sys.stderr)
    with open(args.out, "w") as fh:
        fh.write("\n".join(lines) + "\n")
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    sys.exit(main())
