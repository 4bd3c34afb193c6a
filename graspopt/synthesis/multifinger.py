"""Multi-finger grasp synthesis on a mesh: sampling, then dual-guided local search.

1. **Sampling.** Fingertip sets are drawn from evenly spread surface points,
   filtered by ``min_spacing``/``max_span`` and the edge clearance, and scored
   with the exact force-closure margin; the best ``n_starts`` seed the local
   search.
2. **Local search** (all starts in lockstep).  Each contact moves along the
   tangent-plane projection of ``d margin / d p_i``, which the conic duals
   give (:func:`graspopt.analysis.sensitivity.margin_gradient`), and is
   projected back onto the mesh (closest point, new face normal).  A move
   is accepted when it improves the objective, or with the Metropolis
   probability ``exp(delta / T)`` while the temperature ``T`` cools; the
   step grows by 1.3 after an accepted move and halves after a rejected one.
   With the margin objective and the ``batch`` extra installed, every
   iteration scores all the starts' moves, with the few forward differences
   their gradients need, in one call of :func:`graspopt.batch.force_closure`
   (:mod:`graspopt.synthesis._batch_search`); otherwise one exact program per move.
3. **Output.** Distinct grasps (Hausdorff distance between fingertip sets at
   least ``min_distance``), best first, re-scored with fresh exact programs
   (:func:`graspopt.force_closure`, :func:`graspopt.min_friction`) whichever path scored them.

**Sharp edges.**  A fingertip on an edge whose faces' normals differ by more
than ``sharp_angle`` has no single normal: the closest-point query gives the
normal of one arbitrary side, so the margin would depend on that choice.  No
fingertip is placed within ``edge_clearance`` of such an edge: surface samples
that close are rejected, and a local-search move that would bring a fingertip
that close (a move pushed across an edge is projected onto the edge itself)
leaves that fingertip where it was.  Every
returned fingertip is therefore at least ``edge_clearance`` from every sharp
edge, on a face whose normal is its own.

Objectives: ``"margin"`` (maximise the force-closure margin at ``mu``),
``"min_friction"`` (minimise ``mu*``; moves follow the margin gradient, acceptance uses ``mu*``) or
``"epsilon"`` (maximise the exact-cone Ferrari--Canny L1 epsilon, :func:`graspopt.quality.epsilon`
with ``rtol=1e-2`` and torques divided by half the object size; moves follow the margin gradient;
sets that are not force closure score their margin, <= 0).
"""

from __future__ import annotations

import time
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .._blas import pinned
from .._optional import available
from ..analysis.force_closure import force_closure
from ..analysis.min_friction import min_friction
from ..analysis.sensitivity import margin_gradient
from ..errors import GraspInputError, SolverError
from .._numbers import as_float, as_int
from ..grasp import Grasp
from ..mesh import ObjectMesh, as_object_mesh
from ..quality import epsilon
from .edges import SHARP_ANGLE, SharpEdges, sharp_edges
from ._batch_search import batch_margins, margins_and_gradients, tangent_gradients
from ._local_search import _local_search, start_gradients
from ._sampling import candidates, sample
from .results import SynthesisResult, SynthesizedGrasp, examined, nms_sets

OBJECTIVES = ("margin", "min_friction", "epsilon")
MODELS = ("point", "soft")
F = NDArray[np.float64]


@dataclass(frozen=True)
class _Settings:
    """The checked parameters of one run (lengths in metres)."""

    n_fingers: int
    mu: float
    model: str
    torsion: float
    objective: str
    top_k: int
    n_starts: int
    n_iters: int
    n_candidates: int
    min_spacing: float
    max_span: float
    min_distance: float
    edge_clearance: float
    sharp_angle: float
    seed: int
    local_search: bool
    size: float

    def parameters(self) -> dict[str, Any]:
        out = asdict(self)
        out.pop("size")
        out["max_span"] = None if not np.isfinite(self.max_span) else self.max_span
        return out


def _positive_length(value: Any, name: str, default: float) -> float:
    v = default if value is None else as_float(value, name)
    if not (np.isfinite(v) and v >= 0):
        raise GraspInputError(f"{name}: must be >= 0 and finite, got {v}")
    return v


def _settings(obj: ObjectMesh, n_fingers: Any, mu: Any, model: Any, torsion: Any, objective: Any, top_k: Any,
              n_starts: Any, n_iters: Any, n_candidates: Any, min_spacing: Any, max_span: Any,
              min_distance: Any, edge_clearance: Any, sharp_angle: Any, seed: Any,
              local_search: Any) -> _Settings:
    """Every argument checked (GraspInputError naming the bad one), defaults filled in."""
    m = as_int(n_fingers, "n_fingers", 2, 12)
    mu = _positive_length(mu, "mu", 0.0)
    if model not in MODELS:
        raise GraspInputError(f"model: use one of {MODELS}, got {model!r}")
    if objective not in OBJECTIVES:
        raise GraspInputError(f"objective: use one of {OBJECTIVES}, got {objective!r}")
    top_k, n_starts = as_int(top_k, "top_k", 1), as_int(n_starts, "n_starts", 1)
    n_iters = as_int(n_iters, "n_iters", 0)
    n_candidates = 8 * n_starts if n_candidates is None else as_int(n_candidates, "n_candidates", 1)
    size = obj.size
    min_spacing = 0.1 * size if min_spacing is None else as_float(min_spacing, "min_spacing")
    max_span = np.inf if max_span is None else as_float(max_span, "max_span")
    if min_spacing < 0 or max_span <= min_spacing:
        raise GraspInputError("max_span: must exceed min_spacing")
    min_distance = 0.05 * size if min_distance is None else as_float(min_distance, "min_distance")
    edge_clearance = _positive_length(edge_clearance, "edge_clearance", 0.02 * size)
    sharp_angle = as_float(sharp_angle, "sharp_angle")
    if not (0 < sharp_angle < np.pi):
        raise GraspInputError(f"sharp_angle: must be in (0, pi) radians, got {sharp_angle}")
    torsion = _positive_length(torsion, "torsion", 0.01 * size if model == "soft" else 0.0)
    return _Settings(n_fingers=m, mu=mu, model=model, torsion=torsion, objective=objective, top_k=top_k,
                     n_starts=n_starts, n_iters=n_iters, n_candidates=int(n_candidates), min_spacing=min_spacing,
                     max_span=max_span, min_distance=min_distance, edge_clearance=edge_clearance,
                     sharp_angle=sharp_angle, seed=seed, local_search=bool(local_search), size=size)


class _Evaluator:
    """Objective values with a budget counter (every fingertip set scored is one exact evaluation).

    ``batched``: the margin objective with the ``batch`` extra installed, where whole arrays of sets are
    scored by :func:`graspopt.batch.force_closure` (``rows`` counts the grasps those calls solved,
    the local search's forward-difference neighbours included).
    """

    def __init__(self, s: _Settings, reference: F) -> None:
        self.s, self.reference = s, reference
        self.torque_scale = 0.5 * s.size  # objective "epsilon": one fixed length for every candidate
        self.calls = 0
        self.rows = 0
        self.batched = s.objective == "margin" and available("numba")

    def grasp(self, p: F, n: F) -> Grasp:
        return Grasp.from_arrays(p, n, mu=self.s.mu, model=self.s.model, torsion=self.s.torsion,
                                 reference=self.reference)

    def __call__(self, p: F, n: F) -> tuple[float, F | None]:
        """(value to maximise, margin gradient or None); ``-inf`` for an unusable set."""
        self.calls += 1
        try:
            g = self.grasp(p, n)
            mg = margin_gradient(g)
            if self.s.objective == "margin" or (self.s.objective == "epsilon" and not mg.is_force_closure):
                return mg.margin, mg.gradient
            if self.s.objective == "epsilon":
                return epsilon(g, norm="L1", rtol=1e-2, torque_scale=self.torque_scale).value, mg.gradient
            value = -min_friction(g).mu if mg.margin > -np.inf else -np.inf
            return value, mg.gradient
        except (GraspInputError, SolverError):
            return -np.inf, None

    def batch_margins(self, P: F, N: F) -> F | None:
        """Margins of the sets (K, m, 3) in one batch call (None: not batched, or refused as a whole)."""
        v = batch_margins(self.s, P, N) if self.batched else None
        if v is not None:
            self.calls += len(P)
            self.rows += len(P)
        return v

    def batch_moves(self, P: F, N: F, near: F) -> tuple[F, list[F | None]] | None:
        """Margins and margin gradients of the sets (K, m, 3) in one batch call (None as
        :meth:`batch_margins`), the sets whose ``near`` value (K,) is not force closure by tangential
        differences; a gradient may be None (:meth:`batch_gradients`).  Every set counts as one
        evaluation, as a call of the evaluator does."""
        out = margins_and_gradients(self.s, P, N, ~(near > 0)) if self.batched else None
        if out is None:
            return None
        v, g, rows = out
        self.calls += len(P)
        self.rows += rows
        return v, g

    def batch_gradients(self, P: F, N: F) -> list[F | None] | None:
        """Tangential margin gradients of the sets (K, m, 3) by forward differences in one batch call
        (None as :meth:`batch_margins`)."""
        g = tangent_gradients(self.s, P, N) if self.batched else None
        if g is not None:
            self.rows += len(P) * (2 * self.s.n_fingers + 1)
        return g

    def scores(self, p: F, n: F) -> dict[str, float | bool]:
        """Fresh exact scores of one set (SolverError when a program fails)."""
        g = self.grasp(p, n)
        fc = force_closure(g)
        out: dict[str, float | bool] = {"margin": float(fc.margin), "mu_star": float(min_friction(g).mu),
                                        "force_closure": bool(fc.is_force_closure)}
        if self.s.objective == "epsilon":
            out["epsilon"] = float(epsilon(g, norm="L1", rtol=1e-2, torque_scale=self.torque_scale).value)
        return out


@dataclass
class _Archive:
    """Every fingertip set scored (sampled or accepted by the local search) with its value."""

    p: list[F] = field(default_factory=list)
    n: list[F] = field(default_factory=list)
    v: list[float] = field(default_factory=list)

    def add(self, p: F, n: F, v: float) -> None:
        self.p.append(p.copy())
        self.n.append(n.copy())
        self.v.append(float(v))


def _search(s: _Settings, obj: ObjectMesh, edges: SharpEdges, ev: _Evaluator, rng: np.random.Generator,
            stats: dict[str, Any], progress: bool) -> tuple[_Archive, str]:
    """Phases 1 and 2: every set scored, in an archive; the reason when nothing could be drawn."""
    t0 = time.perf_counter()
    archive = _Archive()
    pool_p, pool_n, draws = candidates(s, obj, edges, rng, stats)
    if len(draws) == 0:
        where = f" at least edge_clearance={s.edge_clearance:.3g} m from the sharp edges" if stats["rejected"][
            "edge"] else ""
        return archive, f"no fingertip set satisfies min_spacing/max_span{where} on this mesh"
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=len(draws) + (s.n_iters if s.local_search else 0), desc="multi-finger", leave=False)
    try:   # the bar is closed (its line cleared) whatever happens, Ctrl-C included
        vals, grads = sample(ev, pool_p, pool_n, draws, bar, archive)
        stats["sampled"] = len(draws)
        stats["time_sampling"] = time.perf_counter() - t0
        if s.local_search:
            t1 = time.perf_counter()
            first = np.argsort(-vals, kind="stable")[:s.n_starts]
            finite = vals[np.isfinite(vals)]
            temp0 = 0.05 * max(1e-3, float(np.nanstd(finite)) if len(finite) else 1.0)
            sp, sn = pool_p[draws[first]].copy(), pool_n[draws[first]].copy()
            start = (sp, sn, vals[first].copy(), start_gradients(ev, sp, sn, vals[first], [grads[i] for i in first]))
            stats["accepted_moves"] = _local_search(s, obj, edges, ev, rng, start, archive, bar, temp0)
            stats["time_local_search"] = time.perf_counter() - t1
    finally:
        if bar is not None:
            bar.close()
    return archive, ""


def _select(s: _Settings, ev: _Evaluator, archive: _Archive, stats: dict[str, Any]) -> tuple[list[SynthesizedGrasp], str]:
    """Phase 3: distinct sets best first, re-scored exactly; sets whose re-scoring fails are dropped."""
    av = np.asarray(archive.v)
    good = np.flatnonzero(np.isfinite(av))
    stats["rejected"]["unusable"] = int(len(av) - len(good))
    if len(good) == 0:
        return [], "no sampled fingertip set gives a usable grasp program"
    order = good[np.argsort(-av[good], kind="stable")]
    keep = nms_sets(np.stack(archive.p), order, s.min_distance, limit=s.top_k)
    seen = examined(order, keep, s.top_k)
    stats["rejected"]["suppressed"] = seen - len(keep)          # duplicates of better sets
    stats["rejected"]["below_top_k"] = len(order) - seen        # ranked below the top_k-th distinct set
    out, failures = [], []
    for i in keep:   # top_k sets: fresh programs each
        try:
            scores = ev.scores(archive.p[i], archive.n[i])
        except (GraspInputError, SolverError) as exc:
            failures.append(str(exc).splitlines()[0][:160])
            continue
        out.append(SynthesizedGrasp(grasp=ev.grasp(archive.p[i], archive.n[i]), points=archive.p[i].copy(),
                                    normals=archive.n[i].copy(), scores=scores))
    stats["rejected"]["unusable"] += len(failures)
    if failures and not out:
        return [], f"the exact re-scoring failed for every selected fingertip set ({failures[0]})"
    return out, ""


def _reason(s: _Settings, out: list[SynthesizedGrasp], stats: dict[str, Any]) -> str:
    reasons = []
    if len(out) < s.top_k:
        reasons.append(f"found {len(out)} of top_k={s.top_k} distinct fingertip sets "
                       f"({stats['rejected']['suppressed']} duplicates of better ones)")
    if not any(o.scores["force_closure"] for o in out):
        reasons.append(f"no force-closure grasp found at mu={s.mu}")
    return "; ".join(reasons)


@pinned(0)
def synthesize_multifinger(obj: ObjectMesh | Any, n_fingers: int = 3, *, mu: float = 0.5, model: str = "point",
                           torsion: float | None = None, objective: str = "margin", top_k: int = 5,
                           n_starts: int = 24, n_iters: int = 25, n_candidates: int | None = None,
                           min_spacing: float | None = None, max_span: float | None = None,
                           min_distance: float | None = None, edge_clearance: float | None = None,
                           sharp_angle: float = SHARP_ANGLE, seed: int = 0, local_search: bool = True,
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
    edge_clearance : float, optional
        Smallest distance (metres) of a fingertip from a sharp edge (default
        2% of the object size; 0 allows fingertips on edges).
    sharp_angle : float
        An edge is sharp when its two faces' normals differ by more than this (radians, default 30 deg).
    seed : int
    local_search : bool
        False gives pure sampling with the same budget (for comparisons).
    progress : bool

    Returns
    -------
    SynthesisResult
        Best first; ``stats["rejected"]`` counts surface samples too close to a sharp edge (``edge``),
        fingertip sets dropped by the spacing bounds (``spacing``), sets whose program was unusable
        (``unusable``, re-scoring failures included), duplicates of better sets (``suppressed``) and
        distinct sets ranked below ``top_k`` (``below_top_k``); ``reason`` says why fewer than
        ``top_k`` were found.  ``stats["evaluations"]`` counts the fingertip sets scored,
        ``stats["batch_rows"]`` the grasps :mod:`graspopt.batch` solved for them (the local search's
        shifted copies included; 0 without numba).  A solver failure on a degenerate object gives an
        empty result with its reason, not an exception.
    """
    obj = as_object_mesh(obj)
    s = _settings(obj, n_fingers, mu, model, torsion, objective, top_k, n_starts, n_iters, n_candidates,
                  min_spacing, max_span, min_distance, edge_clearance, sharp_angle, seed, local_search)
    stats: dict[str, Any] = {"rejected": {"edge": 0, "spacing": 0, "unusable": 0, "suppressed": 0,
                                          "below_top_k": 0}}
    ev = _Evaluator(s, obj.center_mass)
    edges = sharp_edges(obj, s.sharp_angle)
    t0 = time.perf_counter()
    archive, reason = _search(s, obj, edges, ev, np.random.default_rng(seed), stats, progress)
    out: list[SynthesizedGrasp] = []
    if not reason:
        out, reason = _select(s, ev, archive, stats)
        reason = reason or _reason(s, out, stats)
    stats["time_total"] = time.perf_counter() - t0
    stats["evaluations"] = ev.calls
    stats["batch_rows"] = ev.rows
    stats["returned"] = len(out)
    return SynthesisResult(grasps=tuple(out), reason=reason, stats=stats, parameters=s.parameters(),
                           mesh_source=obj.source, mesh_sha256=obj.sha256, pipeline="multifinger",
                           mesh_scale=obj.scale, mesh_notes=obj.notes, object_mesh=obj)
