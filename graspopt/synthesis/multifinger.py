"""Multi-finger grasp synthesis on a mesh: sampling, then dual-guided local search.

1. **Sampling.** Fingertip sets are drawn from evenly spread surface points,
   filtered by ``min_spacing``/``max_span``, and scored with the exact
   force-closure margin; the best ``n_starts`` seed the local search.
2. **Local search** (all starts in lockstep).  Each contact moves along the
   tangent-plane projection of ``d margin / d p_i``, which the conic duals
   give (:func:`graspopt.analysis.sensitivity.margin_gradient`), and is
   projected back onto the mesh (closest point, new face normal).  A move
   is accepted when it improves the objective, or with the Metropolis
   probability ``exp(delta / T)`` while the temperature ``T`` cools; the
   step grows by 1.3 after an accepted move and halves after a rejected one.
3. **Output.** Distinct grasps (Hausdorff distance between fingertip sets at
   least ``min_distance``), best first, re-scored with fresh exact programs.

Objectives: ``"margin"`` (maximise the force-closure margin at ``mu``),
``"min_friction"`` (minimise ``mu*``; moves follow the margin gradient, acceptance uses ``mu*``) or
``"epsilon"`` (maximise the exact-cone Ferrari--Canny L1 epsilon, :func:`graspopt.quality.epsilon`
with ``rtol=1e-2`` and torques divided by half the object size; moves follow the margin gradient;
sets that are not force closure score their margin, <= 0).
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .._blas import pinned
from ..analysis.force_closure import force_closure
from ..analysis.min_friction import min_friction
from ..analysis.sensitivity import margin_gradient
from ..errors import GraspInputError, SolverError
from .._numbers import as_float, as_int
from ..grasp import Grasp
from ..mesh import ObjectMesh, as_object_mesh
from ..quality import epsilon
from .results import SynthesisResult, SynthesizedGrasp, examined, nms_sets

OBJECTIVES = ("margin", "min_friction", "epsilon")
MODELS = ("point", "soft")


def _pairwise_ok(points: NDArray[np.float64], min_spacing: float, max_span: float) -> NDArray[np.bool_]:
    """(k,) whether every pair of contacts in each set (k, m, 3) is within [min_spacing, max_span]."""
    d = np.linalg.norm(points[:, :, None, :] - points[:, None, :, :], axis=3)
    iu = np.triu_indices(points.shape[1], 1)
    pair = d[:, iu[0], iu[1]]
    ok: NDArray[np.bool_] = (pair.min(axis=1) >= min_spacing) & (pair.max(axis=1) <= max_span)
    return ok


class _Evaluator:
    """Objective values with a budget counter (every call is one exact evaluation)."""

    def __init__(self, mu: float, model: str, torsion: float, reference: NDArray[np.float64], objective: str,
                 torque_scale: float | None = None) -> None:
        self.mu, self.model, self.torsion, self.reference, self.objective = mu, model, torsion, reference, objective
        self.torque_scale = torque_scale  # objective "epsilon": one fixed length for every candidate
        self.calls = 0

    def grasp(self, p: NDArray[np.float64], n: NDArray[np.float64]) -> Grasp:
        return Grasp.from_arrays(p, n, mu=self.mu, model=self.model, torsion=self.torsion, reference=self.reference)

    def __call__(self, p: NDArray[np.float64], n: NDArray[np.float64],
                 with_gradient: bool = False) -> tuple[float, NDArray[np.float64] | None]:
        """(value to maximise, margin gradient or None); ``-inf`` for an unusable set."""
        self.calls += 1
        try:
            g = self.grasp(p, n)
            mg = margin_gradient(g)
            if self.objective == "margin":
                return mg.margin, mg.gradient
            if self.objective == "epsilon":
                if not mg.is_force_closure:
                    return mg.margin, mg.gradient
                return epsilon(g, norm="L1", rtol=1e-2, torque_scale=self.torque_scale).value, mg.gradient
            value = -min_friction(g).mu if mg.margin > -np.inf else -np.inf
            return value, mg.gradient
        except (GraspInputError, SolverError):
            return -np.inf, None


@pinned(0)
def synthesize_multifinger(obj: ObjectMesh | Any, n_fingers: int = 3, *, mu: float = 0.5, model: str = "point",
                           torsion: float | None = None, objective: str = "margin", top_k: int = 5,
                           n_starts: int = 24, n_iters: int = 25, n_candidates: int | None = None,
                           min_spacing: float | None = None, max_span: float | None = None,
                           min_distance: float | None = None, seed: int = 0, local_search: bool = True,
                           progress: bool = False) -> SynthesisResult:
    """Multi-finger grasps on ``obj`` by sampling plus local search (see module docstring).

    Conventions: outward normals, metres, torques about the object's centre
    of mass (uniform density).

    Parameters
    ----------
    obj : ObjectMesh, trimesh.Trimesh or str
        The object; a trimesh mesh is repaired as :meth:`ObjectMesh.from_trimesh` does,
        a path is loaded with :meth:`ObjectMesh.load`.
    n_fingers : int
        3 to 5 (any m >= 2 works).
    mu : float
    model : {"point", "soft"}
    torsion : float, optional
        Soft-finger torsional length (default 1% of the object size).
    objective : {"margin", "min_friction", "epsilon"}
    top_k : int
    n_starts, n_iters : int
        Local-search starts and iterations; the evaluation budget is about
        ``n_candidates + n_starts * n_iters``.
    n_candidates : int, optional
        Random fingertip sets scored in the sampling phase (default ``8 * n_starts``).
    min_spacing, max_span : float, optional
        Bounds on the distance between any two fingertips (default 10% of
        the object size; no bound).
    min_distance : float, optional
        Minimum Hausdorff distance between returned grasps (default 5% of the size).
    seed : int
    local_search : bool
        False gives pure sampling with the same budget (for comparisons).
    progress : bool

    Returns
    -------
    SynthesisResult
        Best first; ``stats["rejected"]`` counts fingertip sets dropped by the spacing bounds
        (``spacing``), sets whose program was unusable (``unusable``), duplicates of better sets
        (``suppressed``) and distinct sets ranked below ``top_k`` (``below_top_k``); ``reason``
        says why fewer than ``top_k`` were found.
    """
    obj = as_object_mesh(obj)
    n_fingers = as_int(n_fingers, "n_fingers", 2, 12)
    mu = as_float(mu, "mu")
    if not (np.isfinite(mu) and mu >= 0):
        raise GraspInputError(f"mu: must be >= 0 and finite, got {mu}")
    if model not in MODELS:
        raise GraspInputError(f"model: use one of {MODELS}, got {model!r}")
    if objective not in OBJECTIVES:
        raise GraspInputError(f"objective: use one of {OBJECTIVES}, got {objective!r}")
    top_k, n_starts = as_int(top_k, "top_k", 1), as_int(n_starts, "n_starts", 1)
    n_iters = as_int(n_iters, "n_iters", 0)
    n_candidates = None if n_candidates is None else as_int(n_candidates, "n_candidates", 1)
    size = obj.size
    min_spacing = 0.1 * size if min_spacing is None else as_float(min_spacing, "min_spacing")
    max_span = np.inf if max_span is None else as_float(max_span, "max_span")
    if min_spacing < 0 or max_span <= min_spacing:
        raise GraspInputError("max_span: must exceed min_spacing")
    min_distance = 0.05 * size if min_distance is None else as_float(min_distance, "min_distance")
    if torsion is not None:
        torsion = as_float(torsion, "torsion")
        if not (np.isfinite(torsion) and torsion >= 0):
            raise GraspInputError(f"torsion: must be >= 0 and finite, got {torsion}")
    torsion = 0.01 * size if (torsion is None and model == "soft") else (torsion or 0.0)
    n_candidates = int(n_candidates or 8 * n_starts)
    m = int(n_fingers)
    params = dict(n_fingers=m, mu=mu, model=model, torsion=torsion, objective=objective, top_k=top_k,
                  n_starts=n_starts, n_iters=n_iters, n_candidates=n_candidates, min_spacing=min_spacing,
                  max_span=None if not np.isfinite(max_span) else max_span, min_distance=min_distance, seed=seed,
                  local_search=local_search)
    stats: dict[str, Any] = {"rejected": {"spacing": 0, "unusable": 0, "suppressed": 0, "below_top_k": 0}}
    rng = np.random.default_rng(seed)
    ev = _Evaluator(mu, model, torsion, obj.center_mass, objective, torque_scale=0.5 * size)

    def done(grasps: list[SynthesizedGrasp], reason: str = "") -> SynthesisResult:
        stats["evaluations"] = ev.calls
        stats["returned"] = len(grasps)
        return SynthesisResult(grasps=tuple(grasps), reason=reason, stats=stats, parameters=params,
                               mesh_source=obj.source, mesh_sha256=obj.sha256, pipeline="multifinger",
                               mesh_scale=obj.scale, mesh_notes=obj.notes, object_mesh=obj)

    t0 = time.perf_counter()
    budget = n_candidates + n_starts * n_iters  # same evaluation budget with or without local search
    pool_p, pool_n, _ = obj.sample_surface(max(400, 40 * m), seed=seed)
    draws = rng.integers(0, len(pool_p), size=(8 * budget, m))
    ok = _pairwise_ok(pool_p[draws], min_spacing, max_span)
    srt = np.sort(draws, axis=1)
    ok &= (srt[:, 1:] != srt[:, :-1]).all(axis=1)           # m distinct surface points
    want = budget if not local_search else n_candidates
    stats["candidates"] = int(min(len(draws), np.searchsorted(np.cumsum(ok), want) + 1))
    stats["rejected"]["spacing"] = stats["candidates"] - int(min(ok.sum(), want))
    draws = draws[ok][:want]
    if len(draws) == 0:
        return done([], "no fingertip set satisfies min_spacing/max_span on this mesh")
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=len(draws) + (n_iters if local_search else 0), desc="multi-finger", leave=False)
    try:   # the bar is closed (its line cleared) whatever happens, Ctrl-C included
        vals = np.empty(len(draws))
        grads: list[NDArray[np.float64] | None] = [None] * len(draws)
        for k, d in enumerate(draws):  # one exact SOCP per candidate set
            vals[k], grads[k] = ev(pool_p[d], pool_n[d])
            if bar is not None:
                bar.update(1)
        stats["sampled"] = len(draws)
        stats["time_sampling"] = time.perf_counter() - t0
        archive_p = [pool_p[d] for d in draws]
        archive_n = [pool_n[d] for d in draws]
        archive_v: list[float] = list(vals)

        if local_search:
            t1 = time.perf_counter()
            start = np.argsort(-vals, kind="stable")[:n_starts]
            cur_p = pool_p[draws[start]].copy()
            cur_n = pool_n[draws[start]].copy()
            cur_v = vals[start].copy()
            cur_g = [grads[i] for i in start]
            step = np.full(len(start), 0.05 * size)
            temp0 = 0.05 * max(1e-3, float(np.nanstd(vals[np.isfinite(vals)])) if np.isfinite(vals).any() else 1.0)
            accepted = 0
            for it in range(n_iters):
                temp = temp0 * (1.0 - it / max(1, n_iters))
                move = np.empty_like(cur_p)
                for s in range(len(start)):  # per start: one gradient (already computed) -> one move
                    g = cur_g[s]
                    if g is None or not np.all(np.isfinite(g)):
                        g = rng.normal(size=cur_p[s].shape)
                    gt = g - (g * cur_n[s]).sum(axis=1, keepdims=True) * cur_n[s]
                    scale = np.linalg.norm(gt, axis=1).max()
                    jitter = 0.3 * rng.normal(size=gt.shape) * (scale if scale > 0 else 1.0)
                    gt = gt + jitter - (jitter * cur_n[s]).sum(axis=1, keepdims=True) * cur_n[s]
                    move[s] = step[s] * gt / max(np.linalg.norm(gt, axis=1).max(), 1e-300)
                new_p, new_n, _, _ = obj.project((cur_p + move).reshape(-1, 3))   # one vectorised projection
                new_p = new_p.reshape(cur_p.shape)
                new_n = new_n.reshape(cur_n.shape)
                feasible = _pairwise_ok(new_p, min_spacing, max_span)
                for s in range(len(start)):
                    if not feasible[s]:
                        step[s] *= 0.5
                        continue
                    v, g = ev(new_p[s], new_n[s])
                    delta = v - cur_v[s]
                    if delta > 0 or (np.isfinite(delta) and temp > 0 and rng.uniform() < np.exp(delta / temp)):
                        cur_p[s], cur_n[s], cur_v[s], cur_g[s] = new_p[s], new_n[s], v, g
                        step[s] = min(step[s] * 1.3, 0.2 * size)
                        accepted += 1
                        archive_p.append(new_p[s].copy())
                        archive_n.append(new_n[s].copy())
                        archive_v.append(v)
                    else:
                        step[s] *= 0.5
                if bar is not None:
                    bar.update(1)
            stats["accepted_moves"] = accepted
            stats["time_local_search"] = time.perf_counter() - t1
    finally:
        if bar is not None:
            bar.close()

    av = np.asarray(archive_v)
    good = np.flatnonzero(np.isfinite(av))
    stats["rejected"]["unusable"] = int(len(av) - len(good))
    if len(good) == 0:
        return done([], "no sampled fingertip set gives a usable grasp program")
    order = good[np.argsort(-av[good], kind="stable")]
    P = np.stack(archive_p)
    keep = nms_sets(P, order, min_distance, limit=top_k)
    seen = examined(order, keep, top_k)
    stats["rejected"]["suppressed"] = seen - len(keep)          # duplicates of better sets
    stats["rejected"]["below_top_k"] = len(order) - seen        # ranked below the top_k-th distinct set
    out = []
    for i in keep:
        g = ev.grasp(archive_p[i], archive_n[i])
        fc = force_closure(g)
        mf = min_friction(g)
        scores = {"margin": float(fc.margin), "mu_star": float(mf.mu), "force_closure": bool(fc.is_force_closure)}
        if objective == "epsilon":
            scores["epsilon"] = float(epsilon(g, norm="L1", rtol=1e-2, torque_scale=0.5 * size).value)
        out.append(SynthesizedGrasp(grasp=g, points=archive_p[i].copy(), normals=archive_n[i].copy(),
                                    scores=scores))
    stats["time_total"] = time.perf_counter() - t0
    reasons = []
    if len(out) < top_k:
        reasons.append(f"found {len(out)} of top_k={top_k} distinct fingertip sets "
                       f"({stats['rejected']['suppressed']} duplicates of better ones)")
    if not any(o.scores["force_closure"] for o in out):
        reasons.append(f"no force-closure grasp found at mu={mu}")
    return done(out, "; ".join(reasons))
