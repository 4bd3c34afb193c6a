"""Do graspopt's analytic scores predict a simulated lift test?  ROC AUC and top-10% success per score.

For every mesh in problems/meshes: antipodal grasps from graspopt.synthesize_antipodal plus
perturbed copies of them (a random translation and rotation in the gripper frame), each lift-tested
under the named contact settings of graspopt.sim, in MuJoCo (`--engine mujoco`, the default),
PyBullet (`--engine pybullet`) or both (`--engine both`: the report then adds how often the two
engines agree on the same poses).  Every trial is appended to
benchmarks/results/sim_trials.csv as it ends (a rerun resumes from it); the summary goes to
benchmarks/results/sim_agreement.md.

Contacts for the scores: a synthesized grasp has its own; for a perturbed pose they come from
`graspopt.close_jaws_batch` where graspopt has it (`--contacts jaws`, the default when available),
else from `contacts_by_rays`, a stand-in that casts one ray along the closing axis from each pad
centre (the first surface point each jaw would meet there, not the full pad closure).

    PYTHONPATH=. python benchmarks/bench_sim_agreement.py                 # 80 poses per object
    PYTHONPATH=. python benchmarks/bench_sim_agreement.py --poses 500     # MuJoCo, 3 000 poses
    PYTHONPATH=. python benchmarks/bench_sim_agreement.py --poses 500 --engine both \
        --out benchmarks/results/sim_trials_500.csv --report benchmarks/results/sim_agreement_500.md
"""

from __future__ import annotations

import argparse
import glob
import os
import sys
import time
import warnings
from typing import Any, Callable

import numpy as np
from scipy.spatial.transform import Rotation
from scipy.stats import rankdata

import graspopt as go
from graspopt.quality import epsilon
from graspopt.sim import ENGINES, lift_tests

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
MESHES = os.path.join(ROOT, "problems", "meshes")
RESULTS = os.path.join(HERE, "results")

#: extra scores ``name -> f(grasp, context) -> float`` (higher is better), e.g. a robust quality:
#: ``EXTRA_SCORES["robust"] = lambda grasp, ctx: robust_quality(grasp, ...).value``
EXTRA_SCORES: dict[str, Callable[[go.Grasp, dict[str, Any]], float]] = {}
#: score name -> what it is (higher is better for every score, so some are negated)
SCORE_NOTES = {"antipodal": "-(antipodal angle), radians", "width": "-(jaw opening), narrower is better",
               "margin": "soft-finger force-closure margin", "mu_star": "-(minimum friction mu*)",
               "epsilon": "Ferrari-Canny epsilon (L1, exact cones)",
               "com_offset": "-(distance of the contacts' midpoint from the centre of mass): a baseline",
               "robust_fc": "probability of force closure under gripper-pose (2 mm, 0.035 rad per axis), friction "
                            "(0.1) and centre-of-mass (2.5 mm) noise, the jaws closed again per sample "
                            "(graspopt.quality.robust_pose, 100 samples, its default sigmas, not fitted to the sim)",
               "robust_hold": "probability, under the same samples, that the pads hold the object's weight with "
                              "the sim's grip force per pad and density"}
ROBUST = ("robust_fc", "robust_hold")


def perturbed(pose: np.ndarray, rng: np.random.Generator, shift: float, turn: float) -> np.ndarray:
    """``pose`` moved by up to ``shift`` metres and turned by up to ``turn`` radians (gripper frame)."""
    d = np.eye(4)
    axis, direction = rng.standard_normal(3), rng.standard_normal(3)
    d[:3, :3] = Rotation.from_rotvec(axis / np.linalg.norm(axis) * rng.uniform(0, turn)).as_matrix()
    d[:3, 3] = direction / np.linalg.norm(direction) * rng.uniform(0, shift)
    return pose @ d


def contacts_by_rays(obj: go.ObjectMesh, poses: np.ndarray, gripper: go.ParallelJawGripper
                     ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Stand-in contacts: from each pad centre (jaws open) a ray along the closing axis; first hits.

    Returns ``points (P, 2, 3)``, ``normals (P, 2, 3)`` (outward), ``ok (P,)``: both rays hit
    within the opening, from outside the object, and the contacts are at least ``min_width`` apart.
    """
    P = len(poses)
    x = poses[:, :3, 0]
    half = gripper.max_width / 2
    origins = np.concatenate([poses[:, :3, 3] - half * x, poses[:, :3, 3] + half * x])
    directions = np.concatenate([x, -x])
    hit, points, faces = obj.first_hits(origins, directions, max_distance=gripper.max_width)
    normals = np.where(hit[:, None], obj.face_normals[np.maximum(faces, 0)], np.nan)
    outside = ~obj.contains(origins)
    ok = (hit & outside).reshape(2, P).all(axis=0)
    pts = np.stack([points[:P], points[P:]], axis=1)
    nrm = np.stack([normals[:P], normals[P:]], axis=1)
    width = np.einsum("pi,pi->p", np.nan_to_num(pts[:, 1] - pts[:, 0]), x)
    ok &= width >= gripper.min_width
    return pts, nrm, ok


def contacts_by_jaws(obj: go.ObjectMesh, poses: np.ndarray, gripper: go.ParallelJawGripper
                     ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Contacts from graspopt.close_jaws_batch (pad patches closed on the mesh, collision-checked)."""
    closed = go.close_jaws_batch(obj, poses, gripper)  # type: ignore[attr-defined]
    return np.asarray(closed.points), np.asarray(closed.normals), np.asarray(closed.status == "ok")


CONTACTS = {"rays": contacts_by_rays, "jaws": contacts_by_jaws}
CONTACT_NOTES = {"rays": "stand-in contacts (`--contacts rays`: one ray per pad centre along the closing axis)",
                 "jaws": "the contacts of graspopt.close_jaws_batch (`--contacts jaws`)"}


def scores(obj: go.ObjectMesh, gripper: go.ParallelJawGripper, mu: float, points: np.ndarray | None,
           normals: np.ndarray | None) -> dict[str, float]:
    """Every score of one two-contact grasp (NaN for all when there are no contacts)."""
    names = [n for n in SCORE_NOTES if n not in ROBUST] + list(EXTRA_SCORES)
    if points is None or normals is None or not np.all(np.isfinite(points)):
        return dict.fromkeys(names, float("nan"))
    d = points[1] - points[0]
    width = float(np.linalg.norm(d))
    d = d / width
    angle = max(np.arccos(np.clip(-normals[0] @ d, -1, 1)), np.arccos(np.clip(normals[1] @ d, -1, 1)))
    grasp = go.Grasp.from_arrays(points, normals, mu=mu, model="soft", torsion=gripper.torsion(mu),
                                 reference=obj.center_mass)
    out = {"antipodal": -float(angle), "width": -width, "margin": float(go.force_closure(grasp).margin),
           "mu_star": -float(go.min_friction(grasp).mu), "epsilon": float(epsilon(grasp).value),
           "com_offset": -float(np.linalg.norm(points.mean(axis=0) - obj.center_mass))}
    ctx = {"obj": obj, "gripper": gripper, "mu": mu, "points": points, "normals": normals}
    out.update({name: float(f(grasp, ctx)) for name, f in EXTRA_SCORES.items()})
    return out


def robust_scores(obj: go.ObjectMesh, gripper: go.ParallelJawGripper, mu: float, pose: np.ndarray,
                  force: float, density: float, seed: int) -> dict[str, float]:
    """Pose-level robust scores of one gripper pose (graspopt.quality.robust_pose, default sigmas)."""
    r = go.quality.robust_pose(obj, pose, gripper, mu, max_force=force, density=density, samples=100, seed=seed)
    return {"robust_fc": r.p_force_closure, "robust_hold": r.p_hold}


def _prefixed(values: dict[str, float]) -> dict[str, float]:
    return {f"score_{k}": v for k, v in values.items()}


def sample(obj: go.ObjectMesh, gripper: go.ParallelJawGripper, mu: float, n: int, seed: int, shift: float,
           turn: float, contacts: str, force: float, density: float) -> tuple[np.ndarray, list[dict[str, Any]]]:
    """``n`` poses (up to a quarter antipodal, the rest perturbed copies) and their tags (kind and scores)."""
    found = go.synthesize_antipodal(obj, gripper, mu=mu, top_k=max(1, n // 4), seed=seed,
                                    max_samples=4800)
    rng = np.random.default_rng(seed)
    poses = [g.pose for g in found]
    tags: list[dict[str, Any]] = [dict(kind="antipodal", **_prefixed(scores(obj, gripper, mu, g.points, g.normals)))
                                  for g in found]
    extra = np.stack([perturbed(found[i % len(found)].pose, rng, shift, turn) for i in range(n - len(found))])
    pts, nrm, ok = CONTACTS[contacts](obj, extra, gripper)
    for T, p, q, good in zip(extra, pts, nrm, ok):
        poses.append(T)
        tags.append(dict(kind="perturbed", **_prefixed(scores(obj, gripper, mu, p if good else None,
                                                              q if good else None))))
    for k, (T, tag) in enumerate(zip(poses, tags)):
        tag.update(_prefixed(robust_scores(obj, gripper, mu, T, force, density, seed + k)))
    return np.stack(poses), tags


def auc(score: np.ndarray, label: np.ndarray) -> float:
    """ROC AUC of ``score`` for ``label`` (ties count half; NaN scores rank lowest)."""
    s = np.where(np.isnan(score), -np.inf, score)
    pos, neg = int(label.sum()), int((~label).sum())
    if pos == 0 or neg == 0:
        return float("nan")
    r = rankdata(s)
    return float((r[label].sum() - pos * (pos + 1) / 2) / (pos * neg))


def bootstrap_auc(score: np.ndarray, label: np.ndarray, rng: np.random.Generator, n: int = 1000
                  ) -> tuple[float, float]:
    """95% percentile interval of the AUC over ``n`` resamples of the trials."""
    idx = rng.integers(0, len(score), size=(n, len(score)))
    values = np.array([auc(score[i], label[i]) for i in idx])
    values = values[np.isfinite(values)]
    return float(np.percentile(values, 2.5)), float(np.percentile(values, 97.5))


def top_rate(score: np.ndarray, label: np.ndarray, fraction: float = 0.1) -> float:
    """Success rate of the best ``fraction`` by score (ties at the cut count fractionally)."""
    s = np.where(np.isnan(score), -np.inf, score)
    k = max(1, int(np.ceil(fraction * len(s))))
    cut = np.sort(s)[::-1][k - 1]
    above, tied = s > cut, s == cut
    weight = above + tied * (k - above.sum()) / tied.sum()
    return float((weight * label).sum() / k)


ENGINE_NAMES = {"mujoco": "MuJoCo", "pybullet": "PyBullet"}


def report(rows: list[dict[str, Any]], settings: list[str], n_poses: int, elapsed: float, args: Any) -> str:
    names = list(SCORE_NOTES) + list(EXTRA_SCORES)
    rng = np.random.default_rng(0)
    engines = _engines(args.engine)
    title = " and ".join(ENGINE_NAMES[e] for e in engines)
    out = [f"# Analytic scores against a {title} lift test (graspopt.sim)\n",
           f"Command: `PYTHONPATH=. python benchmarks/bench_sim_agreement.py --poses {n_poses} "
           f"--workers {args.workers} --contacts {args.contacts} --engine {args.engine}`; {elapsed:.0f} s wall time for this run "
           f"(trials already in the CSV are read back), {sum(r['wall_time'] for r in rows):.0f} s summed over "
           f"the {len(rows)} trials.  "
           f"mu = {args.mu}, grip force "
           f"{args.force:g} N, default density ({go.sim.DENSITY:g} kg/m^3), default gripper, shake on.  "
           f"Poses per object: the antipodal grasps of graspopt.synthesize_antipodal (top_k a quarter of the "
           f"poses; fewer survive its non-maximum suppression on small objects), the rest perturbed copies "
           f"(up to {args.shift * 100:g} cm, {np.degrees(args.turn):.0f} deg); perturbed poses are scored on "
           f"{CONTACT_NOTES[args.contacts]}.  Trials whose open gripper "
           f"starts in collision are left out (no score models them); NaN scores (no two contacts) rank lowest.\n",
           "Scores (higher is better): " + "; ".join(f"`{k}` {v}" for k, v in SCORE_NOTES.items()) + ".\n"]
    if len(engines) > 1:
        out.append(_auc_summary(rows, settings, names))
        out.append(_engine_agreement(rows, settings))
    for s in settings:
        rs = [r for r in rows if r["setting"] == s and r["reason"] != "start-in-collision"]
        out.append(_auc_table(f"Setting `{s}` ({ENGINE_NAMES[_engine_of(s)]}): {{n}} trials, base success rate {{base:.3f}}", rs, names, rng))
        scored = [r for r in rs if np.isfinite(float(r["score_margin"]))]
        out.append(_auc_table(f"Setting `{s}`, only the trials with two contacts to score: {{n}} trials, base "
                              f"success rate {{base:.3f}}", scored, names, rng))
    for e in engines:
        out.append(_within_objects(rows, [s for s in settings if _engine_of(s) == e][0], names))
    out.append(_per_object(rows, settings))
    for e in engines:
        out.append(_sensitivity(rows, [s for s in settings if _engine_of(s) == e]))
    return "\n".join(out) + "\n"


def _engines(choice: str) -> list[str]:
    return sorted(ENGINES) if choice == "both" else [choice]


def _engine_of(setting: str) -> str:
    return next(e for e, named in ENGINES.items() if setting in named)


def _paired(rows: list[dict[str, Any]], a: str, b: str) -> list[tuple[dict[str, Any], dict[str, Any]]]:
    """The trials of the same pose (object and index) under settings ``a`` and ``b``."""
    key = {(r["object"], r["index"]): r for r in rows if r["setting"] == b}
    return [(r, key[(r["object"], r["index"])]) for r in rows
            if r["setting"] == a and (r["object"], r["index"]) in key]


def _auc_summary(rows: list[dict[str, Any]], settings: list[str], names: list[str]) -> str:
    """ROC AUC of every score under every setting (start collisions left out), side by side."""
    rng = np.random.default_rng(1)
    lines = ["\n## ROC AUC per score under each engine and setting (95% bootstrap interval)\n",
             "| score | " + " | ".join(f"{ENGINE_NAMES[_engine_of(s)]} `{s}`" for s in settings) + " |",
             "|---|" + "---|" * len(settings)]
    table: dict[str, list[str]] = {n: [] for n in names}
    bases = []
    for s in settings:
        rs = [r for r in rows if r["setting"] == s and r["reason"] != "start-in-collision"]
        label = np.array([r["success"] for r in rs], dtype=bool)
        bases.append(f"{label.mean():.3f} ({len(rs)})")
        for n in names:
            sc = np.array([r[f"score_{n}"] for r in rs], dtype=float)
            lo, hi = bootstrap_auc(sc, label, rng, n=500)
            table[n].append(f"{auc(sc, label):.3f} [{lo:.3f}, {hi:.3f}]")
    lines += [f"| {n} | " + " | ".join(cells) + " |" for n, cells in table.items()]
    lines.append("| base rate (trials) | " + " | ".join(bases) + " |")
    return "\n".join(lines)


def _engine_agreement(rows: list[dict[str, Any]], settings: list[str]) -> str:
    """How often two settings (of the same or different engines) give the same verdict on the same pose."""
    lines = ["\n## Agreement between engines and settings: same verdict on the same poses "
             "(start collisions in either left out)\n",
             "| | " + " | ".join(f"`{s}`" for s in settings) + " |", "|---|" + "---|" * len(settings)]
    for a in settings:
        cells = []
        for b in settings:
            pairs = [(x, y) for x, y in _paired(rows, a, b)
                     if "start-in-collision" not in (x["reason"], y["reason"])]
            cells.append(f"{np.mean([x['success'] == y['success'] for x, y in pairs]):.3f}" if pairs else "")
        lines.append(f"| `{a}` | " + " | ".join(cells) + " |")
    lines.append("\nHeld under the row's setting but not the column's, on the same poses:\n")
    lines += ["| | " + " | ".join(f"`{s}`" for s in settings) + " |", "|---|" + "---|" * len(settings)]
    for a in settings:
        cells = [str(sum(x["success"] and not y["success"] for x, y in _paired(rows, a, b))) for b in settings]
        lines.append(f"| `{a}` | " + " | ".join(cells) + " |")
    starts = {s: sum(r["reason"] == "start-in-collision" for r in rows if r["setting"] == s) for s in settings}
    lines.append("\nStart collisions per setting: " + ", ".join(f"`{s}` {n}" for s, n in starts.items()) + ".")
    return "\n".join(lines)


def _auc_table(title: str, rs: list[dict[str, Any]], names: list[str], rng: np.random.Generator) -> str:
    label = np.array([r["success"] for r in rs], dtype=bool)
    lines = [f"\n## {title.format(n=len(rs), base=label.mean())}\n",
             "| score | ROC AUC | 95% CI (bootstrap) | top 10% success | base rate |", "|---|---|---|---|---|"]
    for name in names:
        sc = np.array([r[f"score_{name}"] for r in rs], dtype=float)
        lo, hi = bootstrap_auc(sc, label, rng)
        lines.append(f"| {name} | {auc(sc, label):.3f} | [{lo:.3f}, {hi:.3f}] | {top_rate(sc, label):.3f} | "
                     f"{label.mean():.3f} |")
    return "\n".join(lines)


def _within_objects(rows: list[dict[str, Any]], setting: str, names: list[str]) -> str:
    """ROC AUC of each score within each object (the pooled AUC also ranks objects against each other)."""
    rs = [r for r in rows if r["setting"] == setting and r["reason"] != "start-in-collision"]
    objects = sorted({r["object"] for r in rs})
    lines = [f"\n## ROC AUC within each object, setting `{setting}` (start collisions left out)\n",
             "| object | trials | base rate | " + " | ".join(names) + " |", "|---|---|---|" + "---|" * len(names)]
    for o in objects:
        sel = [r for r in rs if r["object"] == o]
        label = np.array([r["success"] for r in sel], dtype=bool)
        cells = " | ".join(f"{auc(np.array([r[f'score_{n}'] for r in sel], dtype=float), label):.2f}"
                           for n in names)
        lines.append(f"| {o} | {len(sel)} | {label.mean():.2f} | {cells} |")
    return "\n".join(lines)


def _per_object(rows: list[dict[str, Any]], settings: list[str]) -> str:
    objects = sorted({r["object"] for r in rows})
    lines = ["\n## Success rate per object and kind (all trials; start collisions counted as failures)\n",
             "| object | kind | trials | " + " | ".join(settings) + " | start collisions |",
             "|---|---|---|" + "---|" * len(settings) + "---|"]
    for o in objects:
        for kind in ("antipodal", "perturbed"):
            sel = {s: [r for r in rows if r["object"] == o and r["kind"] == kind and r["setting"] == s]
                   for s in settings}
            n = len(sel[settings[0]])
            rates = " | ".join(f"{np.mean([r['success'] for r in sel[s]]):.2f}" for s in settings)
            coll = sum(r["reason"] == "start-in-collision" for r in sel[settings[0]])
            lines.append(f"| {o} | {kind} | {n} | {rates} | {coll} |")
    return "\n".join(lines)


def _sensitivity(rows: list[dict[str, Any]], settings: list[str]) -> str:
    if len(settings) < 2:
        return ""
    a, b = settings[:2]
    pairs = _paired(rows, a, b)
    agree = np.mean([x["success"] == y["success"] for x, y in pairs])
    only_a = sum(x["success"] and not y["success"] for x, y in pairs)
    only_b = sum(y["success"] and not x["success"] for x, y in pairs)
    rows = [r for r in rows if r["setting"] in settings]
    reasons = sorted({r["reason"] for r in rows})
    table = ["| reason | " + " | ".join(settings) + " |", "|---|" + "---|" * len(settings)]
    for reason in reasons:
        table.append(f"| {reason} | " + " | ".join(str(sum(r["reason"] == reason for r in rows if r["setting"] == s))
                                                  for s in settings) + " |")
    wall = " / ".join(f"{np.median([r['wall_time'] for r in rows if r['setting'] == s]):.3f}" for s in settings)
    return (f"\n## {ENGINE_NAMES[_engine_of(a)]}'s own sensitivity: `{a}` against `{b}` on the same {len(pairs)} poses\n\n"
            f"Same verdict on {agree:.3f} of the poses; held only under `{a}`: {only_a}, only under `{b}`: "
            f"{only_b}.  Median wall time per trial ({' / '.join(settings)}): {wall} s.\n\n" + "\n".join(table))


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--poses", type=int, default=80, help="poses per object (default 80)")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--mu", type=float, default=0.5)
    ap.add_argument("--force", type=float, default=go.sim.MAX_FORCE, help="grip force (N)")
    ap.add_argument("--shift", type=float, default=0.02, help="largest perturbation (m)")
    ap.add_argument("--turn", type=float, default=0.5, help="largest perturbation (rad)")
    ap.add_argument("--engine", choices=["mujoco", "pybullet", "both"], default="mujoco")
    ap.add_argument("--settings", nargs="+", default=None, help="default: every named setting of the engine(s)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--contacts", choices=sorted(CONTACTS),
                    default="jaws" if hasattr(go, "close_jaws_batch") else "rays",
                    help="contacts of the perturbed poses (default: jaws when graspopt.close_jaws_batch exists)")
    ap.add_argument("--meshes", default=MESHES)
    ap.add_argument("--out", default=os.path.join(RESULTS, "sim_trials.csv"))
    ap.add_argument("--report", default=os.path.join(RESULTS, "sim_agreement.md"))
    ap.add_argument("--from-csv", action="store_true",
                    help="report the trials already in --out (objects with every setting done), simulate nothing")
    ap.add_argument("--cache-dir", default=os.path.join(RESULTS, ".sim_cache"),
                    help="convex decompositions kept between runs")
    args = ap.parse_args(argv)
    if args.settings is None:
        args.settings = [s for e in _engines(args.engine) for s in sorted(ENGINES[e])]
    warnings.simplefilter("ignore", go.mesh.MeshRepairWarning)
    os.makedirs(os.path.dirname(os.path.abspath(args.out)), exist_ok=True)
    gripper = go.ParallelJawGripper()
    t0 = time.perf_counter()
    rows = _read_back(args) if args.from_csv else _simulate(args, gripper)
    text = report(rows, args.settings, args.poses, time.perf_counter() - t0, args)
    with open(args.report, "w") as fh:
        fh.write(text)
    print(text)
    return 0


def _read_back(args: Any) -> list[dict[str, Any]]:
    """The trials of ``--poses`` poses per object under ``--settings`` already in ``--out`` (no simulation),
    for every object that has them all."""
    import csv

    with open(args.out, newline="") as fh:
        raw = [r for r in csv.DictReader(fh) if r["poses_per_object"] == str(args.poses)
               and r["setting"] in args.settings]
    rows = []
    for r in raw:
        row: dict[str, Any] = dict(r, index=int(r["index"]), success=r["success"] == "True",
                                   wall_time=float(r["wall_time"]))
        row.update({k: float(v) if v != "" else float("nan") for k, v in r.items() if k.startswith("score_")})
        rows.append(row)
    complete = {o for o in {r["object"] for r in rows}
                if {r["setting"] for r in rows if r["object"] == o} == set(args.settings)}
    return [r for r in rows if r["object"] in complete]


def _simulate(args: Any, gripper: go.ParallelJawGripper) -> list[dict[str, Any]]:
    rows: list[dict[str, Any]] = []
    for path in sorted(glob.glob(os.path.join(args.meshes, "*.obj"))):
        name = os.path.splitext(os.path.basename(path))[0]
        obj = go.ObjectMesh.load(path)
        poses, tags = sample(obj, gripper, args.mu, args.poses, args.seed, args.shift, args.turn, args.contacts,
                             args.force, go.sim.DENSITY)
        tags = [dict(t, object=name, poses_per_object=args.poses) for t in tags]
        for setting in args.settings:
            print(f"{name}: {len(poses)} poses, {setting}", file=sys.stderr)
            results = lift_tests(obj, poses, gripper, args.mu, setting=setting, max_force=args.force,
                                 seed=args.seed, workers=args.workers, out=args.out, tags=tags, progress=True,
                                 cache_dir=args.cache_dir, engine=_engine_of(setting))
            rows += [dict(t, index=i, **vars(r)) for i, (t, r) in enumerate(zip(tags, results))]
    return rows


if __name__ == "__main__":
    sys.exit(main())
