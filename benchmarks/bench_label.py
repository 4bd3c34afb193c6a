"""Grasps per second through the whole ``graspopt.label`` pipeline on a mesh collection.

    python benchmarks/bench_label.py                       # the project's problems/meshes, 5 repeats
    python benchmarks/bench_label.py --meshes DIR --repeats 5 --top-k 5 --n-samples 300

Parallel-jaw grasps (python-fcl) on every mesh of the folder, for one process, a 2-process pool and a
2-worker Dask ``LocalCluster`` (processes, one thread each; skipped without distributed), each repeat
into a fresh output folder so that nothing is skipped.  Reports the median wall time and grasps per
second, and the share of the meshes' compute time per stage (mesh loading and repair, sampling = surface
samples and ray casts, collision checks of the gripper, scoring = the exact conic programs of every
collision-free candidate, writing), timed inside the pipeline (``LabelSummary.stage_fractions``).

Meshes whose files are not in metres are rescaled to real object sizes first (copies in a temporary
folder; the table says which and why): the manifest of the collection gives each file's units.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import trimesh

import graspopt as go
from graspopt.label import read_grasps

HERE = Path(__file__).resolve().parent
DEFAULT_MESHES = str(HERE.parent / "problems" / "meshes")   # metres (problems/meshes/MANIFEST.md)

#: file -> (scale factor, why) for the files of a larger third-party collection (passed with --meshes)
#: that are not in metres; from that collection's MANIFEST.md (units column and notes)
RESCALE = {
    "tm_featuretype.STL": (0.0254, "machined part in inches (manifest): 5 x 2.5 x 1.4 in"),
    "tm_angle_block.STL": (0.0254, "CAD part, 1.3 x 1.0 x 1.4 units: read as inches (3.4 cm block)"),
    "tm_idler_riser.STL": (0.0254, "CAD part, 2.7 x 3.0 x 0.6 units: read as inches (7.5 cm part)"),
    "tm_fandisk.obj": (0.06, "unitless test model 1.7 units across: scaled to 10 cm"),
    "pb_torus.obj": (0.06, "unitless, 1.5 units across: scaled to a 9 cm ring"),
    "pb_random_009.obj": (0.015, "procedural, unitless, 6.1 units long: scaled to 9 cm"),
    "pb_random_003.obj": (0.015, "procedural, unitless, 6.2 units long: scaled to 9 cm"),
    "pb_toys_concave_box.obj": (0.1, "a toy tray 2 m across in the file: scaled to 20 cm"),
}


def prepare(src: Path, dst: Path) -> list[tuple[str, str, float, float]]:
    """Copy the meshes of ``src`` into ``dst``, rescaled where :data:`RESCALE` says; returns
    (file, note, scale, size in metres after scaling) per mesh."""
    rows = []
    for name in sorted(os.listdir(src)):
        if name.rsplit(".", 1)[-1].lower() not in ("obj", "stl"):
            continue
        mesh = trimesh.load(src / name, force="mesh", skip_materials=True)
        factor, why = RESCALE.get(name, (1.0, "metres (manifest)"))
        if factor != 1.0:
            mesh.apply_scale(factor)
        mesh.export(dst / name)
        rows.append((name, why, factor, float(np.linalg.norm(mesh.extents))))
    return rows


def timed_runs(meshes: Path, work: Path, settings: go.LabelSettings, repeats: int, **where: object) -> list:
    """``repeats`` runs into fresh folders; returns the summaries."""
    out = []
    for k in range(repeats):
        target = work / f"{where.get('tag', 'run')}-{k}"
        kwargs = {key: v for key, v in where.items() if key != "tag"}
        out.append(go.label(meshes, target, settings=settings, progress=False, format="jsonl", **kwargs))
    return out


@dataclass(frozen=True)
class ColdRun:
    """A run in a fresh interpreter: wall time from process start (imports included) to exit."""

    wall_time: float
    grasps: int
    failed: int
    stage_fractions: dict

    @property
    def grasps_per_second(self) -> float:
        return self.grasps / self.wall_time


COLD = ("import json, sys, graspopt as go; "
        "s = go.label(sys.argv[1], sys.argv[2], settings=json.loads(sys.argv[3]), progress=False, format='jsonl'); "
        "print(json.dumps([s.grasps, s.failed, s.stage_fractions]))")


def cold_runs(meshes: Path, work: Path, settings: go.LabelSettings, repeats: int) -> list:
    """``repeats`` runs of one fresh process each (what one ``graspopt label`` command costs)."""
    out = []
    path = os.pathsep.join(filter(None, [str(HERE.parent), os.environ.get("PYTHONPATH")]))
    env = dict(os.environ, PYTHONPATH=path, PYTHONWARNINGS="ignore")
    for k in range(repeats):
        t = time.perf_counter()
        r = subprocess.run([sys.executable, "-c", COLD, str(meshes), str(work / f"cold-{k}"),
                            json.dumps(settings.to_dict())], capture_output=True, text=True, check=True, env=env)
        wall = time.perf_counter() - t
        grasps, failed, fractions = json.loads(r.stdout.strip().splitlines()[-1])
        out.append(ColdRun(wall, grasps, failed, fractions))
    return out


def median_row(label: str, runs: list) -> str:
    wall = statistics.median(s.wall_time for s in runs)
    rate = statistics.median(s.grasps_per_second for s in runs)
    grasps = statistics.median(s.grasps for s in runs)
    stages = ("load", "sampling", "collision", "scoring", "synthesis_other", "write")
    frac = [statistics.median(s.stage_fractions.get(k, 0.0) for s in runs) for k in stages]
    cells = " | ".join(f"{100 * f:.0f}%" for f in frac)
    return (f"| {label} | {len(runs)} | {grasps:.0f} | {wall:.2f} | {rate:.1f} | {runs[0].failed} | {cells} |")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--meshes", default=DEFAULT_MESHES)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--top-k", type=int, default=5)
    ap.add_argument("--n-samples", type=int, default=300)
    ap.add_argument("--out", default=str(HERE / "results" / "bench_label.md"))
    args = ap.parse_args()
    settings = go.LabelSettings(top_k=args.top_k, n_samples=args.n_samples, mu=0.5)
    lines: list[str] = []
    with tempfile.TemporaryDirectory() as tmp:
        meshes, work = Path(tmp) / "meshes", Path(tmp) / "out"
        meshes.mkdir()
        work.mkdir()
        prepared = prepare(Path(args.meshes), meshes)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")      # repairs are listed in each status record
            go.label(meshes, work / "warm-up", settings=settings, progress=False, format="jsonl", limit=1)
            results = [("1 process (warm: this interpreter, caches kept between runs)",
                        timed_runs(meshes, work, settings, args.repeats, tag="serial")),
                       ("1 process, cold (a fresh interpreter per run, start-up included)",
                        cold_runs(meshes, work, settings, args.repeats)),
                       ("process pool, 2 workers", timed_runs(meshes, work, settings, args.repeats, tag="pool",
                                                              workers=2))]
            results += dask_runs(meshes, work, settings, args.repeats)
        per_mesh = per_mesh_table(results[0][1][0], prepared)
    lines += header(args, settings, len(prepared))
    lines += ["| executor | runs | grasps | median wall [s] | grasps/s | failed meshes | load | sampling | "
              "collision | scoring (conic) | other synthesis | write |", "|---" * 12 + "|"]
    lines += [median_row(label, runs) for label, runs in results]
    lines += ["", "Meshes (from the first 1-process run):", ""] + per_mesh
    text = "\n".join(lines) + "\n"
    print(text)
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    Path(args.out).write_text(text)
    print(f"wrote {args.out}", file=sys.stderr)


def dask_runs(meshes: Path, work: Path, settings: go.LabelSettings, repeats: int) -> list:
    try:
        import distributed
    except ImportError:
        print("skipping Dask: distributed is not installed", file=sys.stderr)
        return []
    t = time.perf_counter()
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster, distributed.Client(cluster) as client:
        start = time.perf_counter() - t
        runs = timed_runs(meshes, work, settings, repeats, tag="dask", scheduler=client)
    return [(f"Dask LocalCluster, 2 workers (cluster start {start:.1f} s, not counted)", runs)]


def header(args: argparse.Namespace, settings: go.LabelSettings, n: int) -> list[str]:
    return [
        "# graspopt label: grasps per second through the whole pipeline", "",
        f"{n} meshes of `{args.meshes}` (rescaled copies where the files are not in metres, see below); "
        f"parallel-jaw grasps, settings `top_k={settings.top_k}, n_samples={settings.n_samples}, "
        f"mu={settings.mu}, max_width={settings.max_width}` (the rest default), JSON-lines output; "
        f"{os.cpu_count()}-core machine shared with other jobs while this ran (load average "
        f"{os.getloadavg()[0]:.1f} at the end); medians over {args.repeats} "
        "runs, each into a fresh output folder. Command: `python benchmarks/bench_label.py`.", "",
        "Stage shares are of the meshes' summed compute time, timed inside the pipeline: load = reading and "
        "repairing the mesh; sampling = surface samples and ray casts; collision = the gripper's exact "
        "collision checks; scoring = the exact conic programs (force-closure margin and mu* of each "
        "collision-free candidate); other synthesis = ranking and suppression; write = the grasp file and "
        "status record. The pool's wall time includes starting its processes and their imports (once per run), "
        "and each pool or Dask process builds its own collision structures and solver caches. On a machine "
        "whose cores are busy with other work, the two-worker rows measure what two processes get from the "
        "cores left over, not the scaling on free cores.", ""]


def per_mesh_table(summary: go.LabelSummary, prepared: list[tuple[str, str, float, float]]) -> list[str]:
    out = ["| mesh | units / rescaling | scale | bbox diagonal after [m] | grasps | status |",
           "|---|---|---|---|---|---|"]
    failed = dict(summary.failures)
    for name, why, factor, size in prepared:
        path = Path(summary.out_dir) / f"{name}.grasps.jsonl"
        n = len(read_grasps(path)) if path.exists() else 0
        status = "ok" if name not in failed else f"failed: {failed[name][:60]}"
        out.append(f"| {name} | {why} | {factor:g} | {size:.3f} | {n} | {status} |")
    return out


if __name__ == "__main__":
    main()
