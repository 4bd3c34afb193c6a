"""Time of graspopt.quality.robust_contacts: 100 samples of one two-contact parallel-jaw grasp.

Grasps (soft fingers, torsion of the default ParallelJawGripper's pads at mu = 0.5, default
perturbations with ``position_correlation=0.5``, weight test with ``max_force=10`` N):

* a pinch across the 6 cm faces of a 6 x 4 x 10 cm box (12 triangles);
* the best grasp of ``synthesize_antipodal`` on the bundled ``tm_fuze.obj`` scan.

Per grasp: the median over ``--reps`` calls of the whole call and of its parts (``timings``:
drawing the samples, the surface projection, the input checks, the batched force-closure verdicts,
the weight test), after one warm-up call; the same without numba's batch (``use_batch=False``) over
fewer calls; how the weight test settled the samples.  Then ``rank_by="robust"`` against
``rank_by="margin"`` in ``synthesize_antipodal`` (scoring stage, median of 3).  The kernels' compile
time is measured once, in a subprocess with an empty numba cache.

    PYTHONPATH=. python benchmarks/bench_robust.py --reps 50

The markdown goes to ``benchmarks/results/bench_robust.md``.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
PARTS = ("sampling", "projection", "checks", "force_closure", "weight")
SETTINGS = dict(samples=100, seed=0, max_force=10.0, position_correlation=0.5)


def compile_seconds() -> float:
    """Seconds of the first robust_contacts call in a fresh process with an empty numba cache."""
    code = ("import time, numpy as np, graspopt as go\n"
            "from graspopt.mesh import primitive\n"
            "obj = primitive('box', extents=(0.06, 0.04, 0.1))\n"
            "P, N = [[-0.03, 0, 0], [0.03, 0, 0]], [[-1, 0, 0], [1, 0, 0]]\n"
            "t = time.perf_counter()\n"
            "go.quality.robust_contacts(obj, P, N, 0.5, torsion=0.0033, max_force=10.0, samples=10)\n"
            "print(time.perf_counter() - t)\n")
    with tempfile.TemporaryDirectory() as tmp:
        env = dict(os.environ, NUMBA_CACHE_DIR=tmp, PYTHONPATH=str(HERE.parent))
        out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True)
    return float(out.stdout.strip().splitlines()[-1])


def grasps(go):
    from graspopt.mesh import primitive

    box = primitive("box", extents=(0.06, 0.04, 0.1))
    fuze = go.ObjectMesh.load(HERE.parent / "graspopt" / "data" / "meshes" / "tm_fuze.obj")
    best = go.synthesize_antipodal(fuze, mu=0.5, top_k=1, seed=0)[0]
    return [("box pinch (12 faces)", box, np.array([[-0.03, 0, 0], [0.03, 0, 0]]), np.array([[-1.0, 0, 0], [1, 0, 0]])),
            (f"tm_fuze best grasp ({len(fuze.mesh.faces)} faces)", fuze, best.points, best.normals)]


def timed_calls(call, reps: int, names) -> tuple[float, float, dict[str, float], object]:
    """Median and fastest wall time of ``reps`` calls (after a warm-up), the median of each ``timings`` part,
    and the last result."""
    call()
    totals, parts, r = [], {k: [] for k in names}, None
    for _ in range(reps):
        t = time.perf_counter()
        r = call()
        totals.append(time.perf_counter() - t)
        for k in names:
            parts[k].append(r.timings.get(k, 0.0))
    return float(np.median(totals)), float(np.min(totals)), {k: float(np.median(v)) for k, v in parts.items()}, r


def measure(go, obj, P, N, reps: int, use_batch: bool | None) -> tuple[float, float, dict[str, float], object]:
    torsion = go.ParallelJawGripper().torsion(0.5)
    return timed_calls(lambda: go.quality.robust_contacts(obj, P, N, 0.5, torsion=torsion, use_batch=use_batch,
                                                          **SETTINGS), reps, PARTS)


POSE_PARTS = ("sampling", "closing", "closing_rays", "closing_collision", "checks", "force_closure", "weight")


def cpu_per_call(call, reps: int) -> float:
    """Median CPU time of this thread per call (the shared machine's load inflates the wall time)."""
    out = []
    for _ in range(reps):
        c = time.thread_time()
        call()
        out.append(time.thread_time() - c)
    return float(np.median(out))


def pose_rows(go, reps: int) -> list[str]:
    """graspopt.quality.robust_pose (100 samples, max_force 20 N) on the best antipodal pose of two meshes."""
    out = []
    for name in ("tm_fuze", "ycb_003_cracker_box"):
        path = HERE.parent / "problems" / "meshes" / f"{name}.obj"
        obj = go.ObjectMesh.load(path)
        pose = go.synthesize_antipodal(obj, mu=0.5, top_k=1, seed=0)[0].pose
        def call():
            return go.quality.robust_pose(obj, pose, None, 0.5, max_force=20.0, samples=100, seed=0)

        total, fastest, parts, r = timed_calls(call, reps, POSE_PARTS)
        cpu = cpu_per_call(call, reps)
        split = " | ".join(f"{1e3 * parts[k]:.2f}" for k in POSE_PARTS)
        out.append(f"| {name} ({len(obj.mesh.faces)} faces) | {1e3 * total:.2f} | {1e3 * fastest:.2f} | "
                   f"{1e3 * cpu:.2f} | {split} | {r.valid} | {r.p_force_closure:.2f} | {r.p_hold:.2f} |")
        print(out[-1], flush=True)
    return out


def synthesis_rows(go) -> list[str]:
    fuze = go.ObjectMesh.load(HERE.parent / "graspopt" / "data" / "meshes" / "tm_fuze.obj")
    out = []
    for rank_by in ("margin", "robust"):
        go.synthesize_antipodal(fuze, mu=0.5, top_k=5, seed=0, rank_by=rank_by)
        runs = [go.synthesize_antipodal(fuze, mu=0.5, top_k=5, seed=0, rank_by=rank_by) for _ in range(3)]
        total = np.median([r.stats["time_total"] for r in runs])
        scoring = np.median([r.stats["time_scoring"] for r in runs])
        out.append(f"| {rank_by} | {runs[0].stats['scored']} | {1e3 * scoring:.0f} | {1e3 * total:.0f} |")
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--reps", type=int, default=50)
    ap.add_argument("--single-reps", type=int, default=5)
    ap.add_argument("--out", default=str(HERE / "results" / "bench_robust.md"))
    args = ap.parse_args()
    import numba

    import graspopt as go

    compile_s = compile_seconds()
    rows = []
    for name, obj, P, N in grasps(go):
        total, fastest, parts, r = measure(go, obj, P, N, args.reps, None)
        single, _, _, _ = measure(go, obj, P, N, args.single_reps, False)
        split = " | ".join(f"{1e3 * parts[k]:.2f}" for k in PARTS)
        w = r.weight
        rows.append(f"| {name} | {1e3 * total:.2f} | {1e3 * fastest:.2f} | {split} | {1e3 * single:.0f} | "
                    f"{r.p_force_closure:.2f} | {r.p_hold:.2f} | {w.dual_bound} / {w.no_forces} / {w.least_total} / "
                    f"{w.single_held + w.single_failed} |")
    synth = synthesis_rows(go)
    poses = pose_rows(go, args.reps)
    load = os.getloadavg()[0]
    text = "\n".join([
        "# bench_robust: graspopt.quality.robust_contacts, 100 samples of one parallel-jaw grasp", "",
        f"`python benchmarks/bench_robust.py --reps {args.reps}`; numba threads: {numba.get_num_threads()}, cores: "
        f"{os.cpu_count()}, load average at the end: {load:.2f} (the machine is shared).", "",
        "Soft fingers (pad torsion at mu = 0.5), default perturbations with `position_correlation=0.5`, weight "
        "test with `max_force=10` N.  Milliseconds, medians over the calls (after one warm-up call); the parts "
        "are the call's own `timings` (the total also holds the mesh check and the result).", "",
        "| grasp | total | fastest call | sampling | projection | checks | force closure | weight test | without batch "
        "(`use_batch=False`) | P(fc) | P(hold) | weight: dual bound / no forces / least-total witness / single |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|", *rows, "",
        f"Compile time of the batched kernels (first call in a fresh environment, empty numba cache, then cached "
        f"on disk; not in the figures above): {compile_s:.0f} s.", "",
        "`synthesize_antipodal(tm_fuze, mu=0.5, top_k=5, seed=0)`, milliseconds (median of 3; `robust_samples=32`, "
        "all candidates' samples in one projection and one batched call):", "",
        "| rank_by | candidates scored | scoring stage | whole call |", "|---|---|---|---|", *synth, "",
        "`graspopt.quality.robust_pose` on the best antipodal pose (`synthesize_antipodal(mu=0.5, top_k=1, "
        "seed=0)`), 100 samples, default sigmas, `max_force=20` N; milliseconds, medians (closing: "
        "the jaws closed on the 100 perturbed poses, its parts the pad rays with the contacts and the swept-box "
        "collision test; CPU: this thread's CPU time per call, which the other jobs' load inflates less than the "
        "wall time):", "",
        "| mesh | total | fastest call | CPU | " + " | ".join(POSE_PARTS) + " | valid samples | P(fc) | P(hold) |",
        "|---|---|---|---|" + "---|" * len(POSE_PARTS) + "---|---|---|", *poses, "",
        "A same-run A/B of robust_pose against an earlier tree (both loaded in one process, calls alternating, "
        "so the shared machine's load hits both alike): `benchmarks/bench_robust_pose_ab.py`, results in "
        "`benchmarks/results/bench_robust_pose_ab.md`.", ""])
    Path(args.out).write_text(text)
    print(text)


if __name__ == "__main__":
    main()
