"""Antipodal parallel-jaw grasp synthesis on a mesh.

Pipeline (each stage vectorised over all candidates):

1. sample surface points ``p1`` evenly by area (outward normals ``n1``);
2. cast rays from ``p1`` into the object, along ``-n1`` and tilted inside the
   friction cone; the opposite contact ``p2`` is where each ray leaves the
   object (then projected exactly onto the surface);
3. keep pairs whose width fits the gripper and that pass the antipodal test
   for outward normals: with ``d = (p2 - p1)/|p2 - p1|`` (from contact 1 to 2),
   ``angle(-n1, d) <= atan mu`` and ``angle(-n2, -d) <= atan mu``.  Both say that
   the line between the contacts lies inside both friction cones; a test of
   ``angle(n2, -d)`` instead rejects every good pair;
4. try ``n_approach`` approach directions about each axis (only those inside
   ``approach_cone``, plus the one closest to its axis); drop poses whose jaws
   or palm reach below ``support_plane``; test the jaw and palm boxes against the
   mesh exactly (python-fcl); among the collision-free approaches keep the one
   with the most room between palm and object (``clearance``);
5. score with the exact programs on soft fingers (torsion from the pad):
   force-closure margin at ``mu`` and minimum friction ``mu*``;
6. non-maximum suppression over poses, keep the top ``top_k``.

When fewer than ``top_k`` distinct grasps survive, stages 1-5 run again on fresh
samples until ``top_k`` are found or ``max_samples`` surface samples are spent;
``result.reason`` says which.  ``result.stats`` counts, per stage, how many
candidates it rejected (``stats["rejected"]``).
"""

from __future__ import annotations

import time
import warnings
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .._blas import pinned
from ..analysis.force_closure import force_closure
from ..analysis.min_friction import min_friction
from ..errors import GraspInputError
from .._numbers import as_float, as_int
from ..grasp import Grasp
from ..mesh import MeshUnitsWarning, ObjectMesh, as_object_mesh
from .constraints import ApproachCone, SupportPlane
from .diagnostics import SATURATION, STAGES as STAGES, reason as _reason, units_note as _units_note
from .collision import Collider, collider as mesh_collider
from .gripper import ParallelJawGripper, approach_directions, poses
from .results import SynthesisResult, SynthesizedGrasp, examined, nms_parallel

F = NDArray[np.float64]
Stats = dict[str, Any]
Candidates = tuple[F, ...]          # (p1, p2, n1, n2, width, axis, centre, antipodal angle), one row each

RANKINGS = ("margin", "min_friction", "clearance")

def _unit(v: F) -> F:
    out: F = v / np.linalg.norm(v, axis=-1, keepdims=True)
    return out


def _cone_directions(n: F, half_angle: float, count: int, rng: np.random.Generator) -> F:
    """(N, count, 3) inward directions: ``-n`` first, the rest uniform in the cone of ``half_angle``."""
    N = len(n)
    helper = np.where(np.abs(n[:, 2:3]) < 0.9, [[0.0, 0.0, 1.0]], [[1.0, 0.0, 0.0]])
    u = _unit(np.cross(n, helper))
    v = np.cross(n, u)
    cos_t = 1.0 - rng.uniform(0, 1, size=(N, count)) * (1.0 - np.cos(half_angle))
    cos_t[:, 0] = 1.0
    sin_t = np.sqrt(np.maximum(0.0, 1.0 - cos_t ** 2))
    phi = rng.uniform(0, 2 * np.pi, size=(N, count))
    out: F = (-cos_t[..., None] * n[:, None] + sin_t[..., None] * (np.cos(phi)[..., None] * u[:, None]
                                                                     + np.sin(phi)[..., None] * v[:, None]))
    return out


def antipodal_angles(p1: F, n1: F, p2: F, n2: F) -> tuple[F, F]:
    """``(angle(-n1, d), angle(-n2, -d))`` with ``d`` from contact 1 to contact 2 (outward normals)."""
    d = _unit(p2 - p1)
    a1 = np.arccos(np.clip((-n1 * d).sum(axis=1), -1.0, 1.0))
    a2 = np.arccos(np.clip((n2 * d).sum(axis=1), -1.0, 1.0))
    return a1, a2


@dataclass
class _Pool:
    """Collision-free candidates gathered over the sampling rounds (one row each)."""

    rows: list[tuple[Any, ...]] = field(default_factory=list)   # (p1, p2, n1, n2, width, axis, centre, angle, pose, clearance)

    def __len__(self) -> int:
        return len(self.rows)

    def column(self, k: int) -> F:
        return np.asarray([r[k] for r in self.rows], dtype=float)


@dataclass(frozen=True)
class _Settings:
    obj: ObjectMesh
    gripper: ParallelJawGripper
    mu: float
    n_samples: int
    rays_per_sample: int
    n_approach: int
    n_score: int
    nms_distance: float
    nms_angle: float
    min_normal_angle: float | None
    cone: ApproachCone | None
    plane: SupportPlane | None


def _count(stats: Stats, key: str, n: int) -> None:
    stats[key] = stats.get(key, 0) + int(n)


def _reject(stats: Stats, stage: str, n: int) -> None:
    stats["rejected"][stage] += int(n)


def _antipodal_pairs(s: _Settings, seed: int, rng: np.random.Generator, stats: Stats) -> Candidates | None:
    """Stages 1-3: candidate contact pairs that fit the opening and pass the antipodal test."""
    obj, gripper, phi = s.obj, s.gripper, float(np.arctan(s.mu))
    p1, n1, _ = obj.sample_surface(s.n_samples, seed=seed)
    dirs = _cone_directions(n1, 0.9 * phi, s.rays_per_sample, rng).reshape(-1, 3)   # (N k, 3)
    origins = np.repeat(p1, s.rays_per_sample, axis=0)
    eps = 1e-6 * obj.size
    hit, p2, _ = obj.first_hits(origins + eps * dirs, dirs, max_distance=gripper.max_width * 1.5)
    _count(stats, "samples", len(p1))
    _count(stats, "rays", len(dirs))
    _count(stats, "ray_hits", int(hit.sum()))
    _reject(stats, "no_exit", len(dirs) - int(hit.sum()))
    if not hit.any():
        return None
    a, q2 = origins[hit], p2[hit]
    na = np.repeat(n1, s.rays_per_sample, axis=0)[hit]
    q2, nb, _, _ = obj.project(q2)                                      # exact surface points
    width = np.linalg.norm(q2 - a, axis=1)
    ok = (width >= max(gripper.min_width, 1e-9 * obj.size)) & (width <= gripper.max_width)
    _count(stats, "width_ok", int(ok.sum()))
    _reject(stats, "width", len(ok) - int(ok.sum()))
    a, q2, na, nb, width = a[ok], q2[ok], na[ok], nb[ok], width[ok]
    a1, a2 = antipodal_angles(a, na, q2, nb)
    ok = (a1 <= phi) & (a2 <= phi)
    if s.min_normal_angle is not None:
        ok &= np.arccos(np.clip((na * nb).sum(axis=1), -1, 1)) >= s.min_normal_angle
    _count(stats, "antipodal", int(ok.sum()))
    _reject(stats, "antipodal", len(ok) - int(ok.sum()))
    if not ok.any():
        return None
    a, q2, na, nb, width = a[ok], q2[ok], na[ok], nb[ok], width[ok]
    geo = np.maximum(a1[ok], a2[ok])
    axis = _unit(q2 - a)
    center = 0.5 * (a + q2)
    # preselect distinct candidates by the geometric score before the collision check
    order = np.argsort(geo, kind="stable")
    distinct = nms_parallel(center, axis, order, 0.5 * s.nms_distance, 0.5 * s.nms_angle, limit=len(order))
    pre = distinct[:4 * s.n_score]
    _reject(stats, "duplicate", len(geo) - len(distinct))
    _reject(stats, "not_checked", len(distinct) - len(pre))
    return tuple(v[pre] for v in (a, q2, na, nb, width, axis, center, geo))


def _approaches(s: _Settings, axis: F, rng: np.random.Generator) -> tuple[F, NDArray[np.bool_]]:
    """Stage 4a: approach directions (C, A, 3) per closing axis and which are allowed (C, A)."""
    appr = approach_directions(axis, s.n_approach, offset=rng.uniform(0, 2 * np.pi))   # (C, A, 3)
    if s.cone is None:
        return appr, np.ones(appr.shape[:2], dtype=bool)
    best = s.cone.nearest(axis)[:, None, :]                                        # (C, 1, 3)
    appr = np.concatenate([appr, np.where(np.isnan(best), appr[:, :1], best)], axis=1)
    allowed = s.cone.allows(appr)
    allowed[:, -1] &= ~np.isnan(best[:, 0, 0])
    return appr, allowed


def _free_poses(s: _Settings, cand: Candidates, collider: Collider, rng: np.random.Generator, pool: _Pool,
                stats: Stats) -> None:
    """Stage 4: best-first, the collision-free pose with the most palm clearance, until ``n_score``."""
    a, q2, na, nb, width, axis, center, geo = cand
    appr, allowed = _approaches(s, axis, rng)
    C, A = allowed.shape
    T = poses(np.repeat(center, A, axis=0), np.repeat(axis, A, axis=0), appr.reshape(-1, 3)).reshape(C, A, 4, 4)
    no_dir = ~allowed.any(axis=1)
    _reject(stats, "approach", int(no_dir.sum()))
    if s.plane is not None:
        boxes = s.gripper.boxes(np.repeat(width, A))
        above = s.plane.clear(boxes, T.reshape(-1, 4, 4)).reshape(C, A)
        below = ~no_dir & ~(allowed & above).any(axis=1)
        _reject(stats, "support_plane", int(below.sum()))
        allowed &= above
    order = np.argsort(geo, kind="stable")
    order = order[allowed[order].any(axis=1)]
    block = max(8, s.n_score // 4)
    checked = 0
    for s0 in range(0, len(order), block):  # candidates best-first, in blocks, until n_score are free
        if len(pool) >= s.n_score:
            break
        blk = order[s0:s0 + block]
        checked += len(blk)
        cand_idx, appr_idx = np.nonzero(allowed[blk])
        Tb = T[blk[cand_idx], appr_idx]
        wb = width[blk[cand_idx]]
        free = ~collider.collides(s.gripper, Tb, wb)
        clear = np.full((len(blk), A), -np.inf)
        if free.any():
            clear[cand_idx[free], appr_idx[free]] = collider.palm_clearance(s.gripper, Tb[free], wb[free])
        _count(stats, "poses_checked", len(Tb))
        for j, c in enumerate(blk):
            k = int(np.argmax(clear[j]))
            if np.isfinite(clear[j, k]):
                pool.rows.append((a[c], q2[c], na[c], nb[c], width[c], axis[c], center[c], geo[c], T[c, k],
                                  clear[j, k]))
            else:
                _reject(stats, "collision", 1)
            if len(pool) >= s.n_score:
                checked -= len(blk) - j - 1     # their collision results are not used
                break
    _reject(stats, "not_checked", len(order) - checked)
    _count(stats, "collision_checked", checked)


def _score(s: _Settings, pool: _Pool, start: int, scores: list[tuple[Grasp, float, float]]) -> None:
    """Stage 5: exact soft-finger margin and mu* of pool rows ``start:`` (appended to ``scores``)."""
    torsion = s.gripper.torsion(s.mu)
    ref = s.obj.center_mass
    for row in pool.rows[start:]:  # one exact SOCP pair per candidate (the programs are tiny)
        g = Grasp.from_arrays(np.stack([row[0], row[1]]), np.stack([row[2], row[3]]), mu=s.mu, model="soft",
                              torsion=torsion, reference=ref)
        scores.append((g, force_closure(g).margin, min_friction(g).mu))


def _ranking(pool: _Pool, scores: list[tuple[Grasp, float, float]], rank_by: str) -> NDArray[np.int64]:
    """Pool rows best first by ``rank_by`` (ties broken by the other scores)."""
    margins = np.array([sc[1] for sc in scores])
    mus = np.array([sc[2] for sc in scores])
    cl = pool.column(9)
    keys = {"margin": (-cl, mus, -margins), "min_friction": (-cl, -margins, mus),
            "clearance": (mus, -margins, -cl)}[rank_by]
    return np.lexsort(keys)


def _ranked(s: _Settings, pool: _Pool, scores: list[tuple[Grasp, float, float]], rank_by: str,
            top_k: int) -> list[int]:
    """Stage 6: pool rows best first after non-maximum suppression."""
    order = _ranking(pool, scores, rank_by)
    return nms_parallel(pool.column(6), pool.column(5), order, s.nms_distance, s.nms_angle, limit=top_k)


def _validate(obj: Any, gripper: Any, mu: Any, top_k: Any, n_samples: Any, rays_per_sample: Any,
              n_approach: Any, max_samples: Any, rank_by: Any) -> tuple[ObjectMesh, ParallelJawGripper, float]:
    obj = as_object_mesh(obj)
    gripper = ParallelJawGripper() if gripper is None else gripper
    if not isinstance(gripper, ParallelJawGripper):
        raise GraspInputError(f"gripper: expected a ParallelJawGripper, got {type(gripper).__name__}")
    mu = as_float(mu, "mu")
    if not (np.isfinite(mu) and mu > 0):
        raise GraspInputError(f"mu: must be a positive finite number, got {mu!r}")
    for name, val in (("top_k", top_k), ("n_samples", n_samples), ("rays_per_sample", rays_per_sample),
                      ("n_approach", n_approach), ("max_samples", max_samples)):
        as_int(val, name, 1)
    if rank_by not in RANKINGS:
        raise GraspInputError(f"rank_by: unknown {rank_by!r}; use one of {RANKINGS}")
    return obj, gripper, mu


@pinned(0)
def synthesize_antipodal(obj: ObjectMesh | Any, gripper: ParallelJawGripper | None = None, *, mu: float = 0.5,
                         top_k: int = 10, seed: int = 0, n_samples: int = 600, rays_per_sample: int = 3,
                         n_approach: int = 12, n_score: int | None = None, rank_by: str = "margin",
                         nms_distance: float | None = None, nms_angle: float = 0.35,
                         min_normal_angle: float | None = None, approach_cone: Any = None,
                         support_plane: Any = None, max_samples: int | None = None,
                         progress: bool = False) -> SynthesisResult:
    """Find verified antipodal parallel-jaw grasps on ``obj`` (see the module docstring).

    Conventions: outward normals, metres, torques about the object's centre
    of mass (uniform density).  Contacts are soft fingers with torsional
    length ``gripper.torsion(mu)``.  Poses map the gripper frame (origin at
    the grasp centre, ``x`` the closing axis from contact 1 to 2, ``z`` the
    approach from palm to object) to the object frame.

    Parameters
    ----------
    obj : ObjectMesh, trimesh.Trimesh or str
        The object; a trimesh mesh is repaired as :meth:`ObjectMesh.from_trimesh` does,
        a path is loaded with :meth:`ObjectMesh.load`.
    gripper : ParallelJawGripper, optional
    mu : float
        Friction coefficient between pads and object.
    top_k : int
        Distinct grasps wanted.
    seed : int
        Same seed, same grasps.
    n_samples, rays_per_sample : int
        Surface samples per round and inward rays per sample.
    n_approach : int
        Approach directions tried about each grasp axis.
    n_score : int, optional
        How many collision-free candidates are scored exactly (default ``8 * top_k``).
    rank_by : {"margin", "min_friction", "clearance"}
        Final order: largest soft-finger force-closure margin, smallest
        ``mu*``, or largest clearance (ties broken by the others).
    nms_distance, nms_angle : float
        Non-maximum suppression: grasps closer than ``nms_distance`` (default
        10% of the object size) with axes within ``nms_angle`` are duplicates.
    min_normal_angle : float, optional
        Extra filter, off by default: the angle between ``n1`` and ``n2``
        must be at least this (radians).  The antipodal test already implies
        an angle of at least ``pi - 2 atan mu``; neither it nor force closure
        requires more.
    approach_cone : (axis, angle) or ApproachCone, optional
        Allowed approach directions (palm towards object) within ``angle``
        radians of ``axis``; ``((0, 0, -1), 1.0)`` allows top-down grasps up
        to 57 degrees off vertical.
    support_plane : (point, normal), SupportPlane or "below", optional
        A table the gripper may not reach below (``normal`` points up, away
        from it); ``"below"`` is a horizontal table touching the object's
        lowest point.
    max_samples : int, optional
        Budget of surface samples over all rounds (default ``8 * n_samples``).
    progress : bool
        Show a progress bar over the rounds.

    Returns
    -------
    SynthesisResult
        Best first; ``reason`` says why fewer than ``top_k`` were found, and
        ``stats["rejected"]`` counts the candidates each stage rejected.

    Raises
    ------
    GraspInputError
        A bad argument (named in the message).
    MissingDependency
        python-fcl is not installed (``pip install "graspopt[synthesis]"``).
    """
    max_samples = 8 * n_samples if max_samples is None else max_samples
    obj, gripper, mu = _validate(obj, gripper, mu, top_k, n_samples, rays_per_sample, n_approach, max_samples,
                                 rank_by)
    n_score = 8 * top_k if n_score is None else as_int(n_score, "n_score", 1)
    s = _Settings(obj=obj, gripper=gripper, mu=float(mu), n_samples=int(n_samples),
                  rays_per_sample=int(rays_per_sample), n_approach=int(n_approach), n_score=n_score,
                  nms_distance=0.1 * obj.size if nms_distance is None else as_float(nms_distance, "nms_distance"),
                  nms_angle=as_float(nms_angle, "nms_angle"),
                  min_normal_angle=None if min_normal_angle is None else as_float(min_normal_angle, "min_normal_angle"),
                  cone=None if approach_cone is None else ApproachCone.parse(approach_cone),
                  plane=None if support_plane is None else SupportPlane.parse(support_plane, obj))
    collider = mesh_collider(obj)     # needs python-fcl: fail before any work
    units = _units_note(obj.size, gripper.max_width)
    if units:
        warnings.warn(units, MeshUnitsWarning, stacklevel=3)
    params = dict(mu=mu, top_k=top_k, seed=seed, n_samples=n_samples, rays_per_sample=rays_per_sample,
                  n_approach=n_approach, n_score=n_score, rank_by=rank_by, nms_distance=s.nms_distance,
                  nms_angle=nms_angle, min_normal_angle=min_normal_angle, max_samples=max_samples,
                  approach_cone=None if s.cone is None else [list(s.cone.axis), s.cone.angle],
                  support_plane=None if s.plane is None else [list(s.plane.point), list(s.plane.normal)],
                  gripper=gripper.__dict__.copy())
    stats: Stats = {"rejected": dict.fromkeys(STAGES, 0), "samples": 0, "rounds": 0, "n_samples": s.n_samples}
    rng = np.random.default_rng(seed)
    pool, keep, found = _Pool(), [], []
    scores: list[tuple[Grasp, float, float]] = []
    t_all = time.perf_counter()
    bar = _progress(progress, max_samples)
    try:   # the bar is closed (its line cleared) whatever happens, Ctrl-C included
        while s.n_samples * stats["rounds"] < max_samples:   # the budget counts samples asked for
            round_seed = seed + 7919 * stats["rounds"]
            stats["rounds"] += 1
            t = time.perf_counter()
            cand = _antipodal_pairs(s, round_seed, rng, stats)
            stats["time_rays"] = stats.get("time_rays", 0.0) + time.perf_counter() - t
            if cand is not None:
                t = time.perf_counter()
                start = len(pool)
                _free_poses(s, cand, collider, rng, pool, stats)
                stats["time_collision"] = stats.get("time_collision", 0.0) + time.perf_counter() - t
                t = time.perf_counter()
                _score(s, pool, start, scores)
                stats["time_scoring"] = stats.get("time_scoring", 0.0) + time.perf_counter() - t
                keep = _ranked(s, pool, scores, rank_by, top_k) if scores else []
            if bar is not None:
                bar.update(s.n_samples)
            found.append(len(keep))
            if len(keep) >= top_k or len(pool) >= s.n_score:
                break
            if len(found) > SATURATION and found[-1] == found[-1 - SATURATION]:
                stats["saturated"] = True     # the object offers no more distinct grasps to this sampler
                break
    finally:
        if bar is not None:
            bar.close()
    stats["collision_free"] = len(pool)
    stats["scored"] = len(scores)
    seen = examined(_ranking(pool, scores, rank_by), keep, top_k) if scores else 0
    stats["rejected"]["suppressed"] = seen - len(keep)          # duplicates of better grasps
    stats["rejected"]["below_top_k"] = len(scores) - seen       # ranked below the top_k-th distinct grasp
    stats["returned"] = len(keep)
    stats["top_k_reached"] = len(keep) >= top_k
    stats["time_total"] = time.perf_counter() - t_all
    out = []
    for j in keep:
        p1, p2, n1, n2, width, axis, center, geo, T, clear = pool.rows[j]
        g, margin, mu_star = scores[j]
        out.append(SynthesizedGrasp(
            grasp=g, points=np.stack([p1, p2]), normals=np.stack([n1, n2]),
            scores={"margin": float(margin), "mu_star": float(mu_star), "clearance": float(clear),
                    "antipodal_angle": float(geo)},
            center=center.copy(), axis=axis.copy(), approach=T[:3, 2].copy(), width=float(width), pose=T.copy()))
    reason = _reason(stats, len(out), top_k, max_samples, units)
    return SynthesisResult(grasps=tuple(out), reason=reason, stats=stats, parameters=params,
                           mesh_source=obj.source, mesh_sha256=obj.sha256, pipeline="antipodal",
                           mesh_scale=obj.scale, mesh_notes=obj.notes, object_mesh=obj)


def _progress(enabled: bool, total: int) -> Any:
    if not enabled:
        return None
    from tqdm import tqdm

    return tqdm(total=total, desc="antipodal (surface samples)", unit="sample", leave=False)
