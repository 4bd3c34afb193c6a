"""Antipodal parallel-jaw grasp synthesis on a mesh.

Pipeline (each stage vectorised over all candidates):

1. sample surface points ``p1`` evenly by area (outward normals ``n1``);
2. cast rays from ``p1`` into the object, along ``-n1`` and tilted inside the
   friction cone; the opposite contact ``p2`` is where each ray leaves the
   object (then projected exactly onto the surface);
3. keep pairs whose width fits the gripper and that pass the exact
   antipodal test: with ``d = (p2 - p1)/|p2 - p1|``, ``angle(-n1, d) <= atan mu``
   and ``angle(-n2, -d) <= atan mu`` (both normals outward: the second finger
   pushes along ``-n2``, towards contact 1; a test of ``angle(n2, -d)`` would
   reject every genuine antipodal pair);
4. try ``n_approach`` approach directions about each axis; the jaw and palm
   boxes are tested against the mesh exactly (python-fcl); among the
   collision-free approaches keep the one with the most room between palm
   and object (``clearance``);
5. score with the exact programs on soft fingers (torsion from the pad):
   force-closure margin at ``mu`` and minimum friction ``mu*``;
6. non-maximum suppression over poses, keep the top ``top_k``.
"""

from __future__ import annotations

import time

import numpy as np
from numpy.typing import NDArray

from ..analysis.force_closure import force_closure
from ..analysis.min_friction import min_friction
from ..errors import GraspInputError
from ..grasp import Grasp
from ..mesh import ObjectMesh
from .gripper import Collider, ParallelJawGripper, approach_directions, poses
from .results import SynthesisResult, SynthesizedGrasp, nms_parallel

RANKINGS = ("margin", "min_friction", "clearance")


def _unit(v: NDArray) -> NDArray:
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def _cone_directions(n: NDArray, half_angle: float, count: int, rng: np.random.Generator) -> NDArray:
    """(N, count, 3) inward directions: ``-n`` first, the rest uniform in the cone of ``half_angle``."""
    N = len(n)
    helper = np.where(np.abs(n[:, 2:3]) < 0.9, [[0.0, 0.0, 1.0]], [[1.0, 0.0, 0.0]])
    u = _unit(np.cross(n, helper))
    v = np.cross(n, u)
    cos_t = 1.0 - rng.uniform(0, 1, size=(N, count)) * (1.0 - np.cos(half_angle))
    cos_t[:, 0] = 1.0
    sin_t = np.sqrt(np.maximum(0.0, 1.0 - cos_t ** 2))
    phi = rng.uniform(0, 2 * np.pi, size=(N, count))
    return (-cos_t[..., None] * n[:, None] + sin_t[..., None] * (np.cos(phi)[..., None] * u[:, None]
                                                                   + np.sin(phi)[..., None] * v[:, None]))


def antipodal_angles(p1: NDArray, n1: NDArray, p2: NDArray, n2: NDArray) -> tuple[NDArray, NDArray]:
    """``(angle(-n1, d), angle(-n2, -d))`` with ``d`` from contact 1 to contact 2 (outward normals)."""
    d = _unit(p2 - p1)
    a1 = np.arccos(np.clip((-n1 * d).sum(axis=1), -1.0, 1.0))
    a2 = np.arccos(np.clip((n2 * d).sum(axis=1), -1.0, 1.0))
    return a1, a2


def synthesize_antipodal(obj: ObjectMesh, gripper: ParallelJawGripper | None = None, *, mu: float = 0.5,
                         top_k: int = 10, seed: int = 0, n_samples: int = 600, rays_per_sample: int = 3,
                         n_approach: int = 12, n_score: int | None = None, rank_by: str = "margin",
                         nms_distance: float | None = None, nms_angle: float = 0.35,
                         min_normal_angle: float | None = None, progress: bool = False) -> SynthesisResult:
    """Find verified antipodal parallel-jaw grasps on ``obj`` (see module docstring).

    Conventions: outward normals, metres, torques about the object's centre
    of mass (uniform density).  Contacts are soft fingers with torsional
    length ``gripper.torsion(mu)``.

    Parameters
    ----------
    obj : ObjectMesh
    gripper : ParallelJawGripper, optional
    mu : float
        Friction coefficient between pads and object.
    top_k : int
    seed : int
        Same seed, same grasps.
    n_samples, rays_per_sample : int
        Surface samples and inward rays per sample.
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
        Optional extra filter: the angle between ``n1`` and ``n2`` must be at
        least this.  The antipodal test already implies an angle of at least
        ``pi - 2 atan mu``; neither it nor force closure requires more, so the
        filter is off by default.
    progress : bool
        Show a progress bar over the stages.

    Returns
    -------
    SynthesisResult
        Best first; empty with ``reason`` when nothing is feasible.
    """
    gripper = gripper or ParallelJawGripper()
    if not isinstance(obj, ObjectMesh):
        raise GraspInputError(f"obj: expected an ObjectMesh, got {type(obj).__name__}")
    if not (np.isfinite(mu) and mu > 0):
        raise GraspInputError(f"mu: must be positive and finite, got {mu}")
    for name, val, lo in (("top_k", top_k, 1), ("n_samples", n_samples, 1), ("rays_per_sample", rays_per_sample, 1),
                          ("n_approach", n_approach, 1)):
        if int(val) != val or val < lo:
            raise GraspInputError(f"{name}: must be an integer >= {lo}, got {val}")
    if rank_by not in RANKINGS:
        raise GraspInputError(f"rank_by: unknown {rank_by!r}; use one of {RANKINGS}")
    n_score = int(n_score or 8 * top_k)
    nms_distance = 0.1 * obj.size if nms_distance is None else float(nms_distance)
    phi = float(np.arctan(mu))
    rng = np.random.default_rng(seed)
    stats: dict = {}
    params = dict(mu=mu, top_k=top_k, seed=seed, n_samples=n_samples, rays_per_sample=rays_per_sample,
                  n_approach=n_approach, n_score=n_score, rank_by=rank_by, nms_distance=nms_distance,
                  nms_angle=nms_angle, min_normal_angle=min_normal_angle, gripper=gripper.__dict__.copy())

    def done(grasps, reason=""):
        return SynthesisResult(tuple(grasps), reason, stats, params, obj.source, obj.sha256, "antipodal",
                               obj.scale, obj.notes)

    bar = _Stages(progress, total=5)
    t = time.perf_counter()
    p1, n1, _ = obj.sample_surface(n_samples, seed=seed)
    dirs = _cone_directions(n1, 0.9 * phi, rays_per_sample, rng)          # (N, k, 3)
    origins = np.repeat(p1, rays_per_sample, axis=0)
    dirs = dirs.reshape(-1, 3)
    eps = 1e-6 * obj.size
    hit, p2, _ = obj.first_hits(origins + eps * dirs, dirs, max_distance=gripper.max_width * 1.5)
    stats["samples"], stats["rays"], stats["ray_hits"] = len(p1), len(dirs), int(hit.sum())
    stats["time_rays"] = time.perf_counter() - t
    bar.step("rays")
    if not hit.any():
        return done([], "no ray leaves the object within 1.5 x max_width")
    a, q2 = origins[hit], p2[hit]
    na = np.repeat(n1, rays_per_sample, axis=0)[hit]
    q2, nb, _, _ = obj.project(q2)                                      # exact surface points
    width = np.linalg.norm(q2 - a, axis=1)
    ok = (width >= max(gripper.min_width, 1e-9 * obj.size)) & (width <= gripper.max_width)
    stats["width_ok"] = int(ok.sum())
    if not ok.any():
        return done([], f"no contact pair fits the gripper opening [{gripper.min_width}, {gripper.max_width}] m")
    a, q2, na, nb, width = a[ok], q2[ok], na[ok], nb[ok], width[ok]
    a1, a2 = antipodal_angles(a, na, q2, nb)
    ok = (a1 <= phi) & (a2 <= phi)
    if min_normal_angle is not None:
        ok &= np.arccos(np.clip((na * nb).sum(axis=1), -1, 1)) >= min_normal_angle
    stats["antipodal"] = int(ok.sum())
    if not ok.any():
        return done([], f"no sampled pair within the gripper opening [{gripper.min_width}, {gripper.max_width}] m "
                        f"is antipodal for mu={mu} ({stats['width_ok']} pairs fit the opening)")
    a, q2, na, nb, width = a[ok], q2[ok], na[ok], nb[ok], width[ok]
    geo = np.maximum(a1[ok], a2[ok])
    axis = _unit(q2 - a)
    center = 0.5 * (a + q2)
    # preselect distinct candidates by the geometric score before the collision check
    order = np.argsort(geo, kind="stable")
    pre = nms_parallel(center, axis, order, 0.5 * nms_distance, 0.5 * nms_angle, limit=4 * n_score)
    a, q2, na, nb, width, axis, center, geo = (v[pre] for v in (a, q2, na, nb, width, axis, center, geo))
    bar.step("antipodal test")

    t = time.perf_counter()
    appr = approach_directions(axis, n_approach, offset=rng.uniform(0, 2 * np.pi))   # (C, A, 3)
    C = len(axis)
    T = poses(np.repeat(center, n_approach, axis=0), np.repeat(axis, n_approach, axis=0),
              appr.reshape(-1, 3)).reshape(C, n_approach, 4, 4)
    collider = Collider(obj)
    order = np.argsort(geo, kind="stable")
    chosen, chosen_pose, chosen_clear = [], [], []
    for s0 in range(0, C, max(8, n_score // 4)):  # candidates best-first, in blocks, until n_score are free
        blk = order[s0:s0 + max(8, n_score // 4)]
        Tb = T[blk].reshape(-1, 4, 4)
        wb = np.repeat(width[blk], n_approach)
        free = ~collider.collides(gripper, Tb, wb)
        if free.any():
            clear = np.full(len(Tb), -np.inf)
            clear[free] = collider.palm_clearance(gripper, Tb[free], wb[free])
            clear = clear.reshape(len(blk), n_approach)
            best = clear.argmax(axis=1)
            for j, c in enumerate(blk):
                if np.isfinite(clear[j, best[j]]):
                    chosen.append(c)
                    chosen_pose.append(T[c, best[j]])
                    chosen_clear.append(clear[j, best[j]])
        if len(chosen) >= n_score:
            break
    stats["collision_checked"] = int(min(C, s0 + len(blk))) if C else 0
    stats["poses_checked"] = stats["collision_checked"] * n_approach
    stats["collision_free"] = len(chosen)
    stats["time_collision"] = time.perf_counter() - t
    bar.step("collision")
    if not chosen:
        return done([], "every antipodal candidate collides with the object for all approach directions")
    idx = np.asarray(chosen[:n_score])
    T = np.asarray(chosen_pose[:n_score])
    clear_best = np.asarray(chosen_clear[:n_score])

    t = time.perf_counter()
    torsion = gripper.torsion(mu)
    ref = obj.center_mass
    grasps, margins, mus = [], np.empty(len(idx)), np.empty(len(idx))
    for j, i in enumerate(idx):  # one exact SOCP pair per candidate (the programs are tiny)
        g = Grasp.from_arrays(np.stack([a[i], q2[i]]), np.stack([na[i], nb[i]]), mu=mu, model="soft",
                              torsion=torsion, reference=ref)
        margins[j] = force_closure(g).margin
        mus[j] = min_friction(g).mu
        grasps.append(g)
    stats["scored"] = len(idx)
    stats["time_scoring"] = time.perf_counter() - t
    bar.step("scoring")

    cl = clear_best
    keys = {"margin": (-cl, mus, -margins), "min_friction": (-cl, -margins, mus),
            "clearance": (mus, -margins, -cl)}[rank_by]
    order = np.lexsort(keys)
    keep = nms_parallel(center[idx], axis[idx], order, nms_distance, nms_angle, limit=top_k)
    out = []
    for j in keep:
        i = idx[j]
        out.append(SynthesizedGrasp(
            grasp=grasps[j], points=np.stack([a[i], q2[i]]), normals=np.stack([na[i], nb[i]]),
            scores={"margin": float(margins[j]), "mu_star": float(mus[j]), "clearance": float(cl[j]),
                    "antipodal_angle": float(geo[i])},
            center=center[i].copy(), axis=axis[i].copy(), approach=T[j, :3, 2].copy(), width=float(width[i]),
            pose=T[j].copy()))
    bar.step("ranking")
    bar.close()
    return done(out)


class _Stages:
    """A tqdm bar over pipeline stages (a no-op when disabled)."""

    def __init__(self, enabled: bool, total: int) -> None:
        self.bar = None
        if enabled:
            from tqdm import tqdm

            self.bar = tqdm(total=total, desc="antipodal", leave=False)

    def step(self, name: str) -> None:
        if self.bar is not None:
            self.bar.set_postfix_str(name)
            self.bar.update(1)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()
