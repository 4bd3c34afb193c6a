"""Ferrari--Canny epsilon with exact friction cones and certified bounds.

``epsilon = min over unit u of h(u)``, the radius of the largest ball about
the origin inside the grasp wrench space (GWS), where ``h`` is the GWS's
support function (:mod:`graspopt.quality._model`).

Exact cones: the expanding polytope of :mod:`graspopt.quality._epa`.  Point
sets of the GWS -- sample points of the contact wrench sets ``S_i`` (L1) or
sums of one point of each ``conv({0} u S_i)`` (L-infinity) -- give a
certified lower bound (the smallest facet offset of their hull); the closed-form ``h`` at the facet normals gives the upper bound;
support points are added where the gap is, until ``lower >= (1 - rtol)
upper``.  Both bounds hold after any number of rounds (``converged=False``
results are still brackets).  The polyhedral (pyramid) versions use the same
machinery with the pyramids' finite vertex sets (the method then ends at the
exact polytope value) or the classic full hull of all primitive wrenches.

Cost.  A generic grasp with 3-4 point contacts needs 2 hull builds of
20-40 points and about 3 radial programs (a few milliseconds, see
``benchmarks/bench_quality.py``).  Grasps with many equally weak directions
need many more points, because each of them must be resolved to ``rtol``;
one hull of sample points of ``m`` contact sets has about the product of the
samples per contact as facets, so (L1, exact cones) the lower bound then
switches to one coarse global hull and one small hull per weak direction
(:mod:`graspopt.quality._regions`); when the contact wrench sets are
symmetric (a rigid motion about the reference permutes them, checked in
numpy), the weak directions that are images of each other share one hull
(:mod:`graspopt.quality._symmetry`): three to six fingers evenly on a circle
take about 0.1-0.3 s at ``rtol=1e-3``.  The L-infinity space, a Minkowski sum, also needs more
points (0.1-1 s).  ``facets`` in the result counts the work.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any, Literal, Optional, cast, overload

import numpy as np
from numpy.typing import NDArray

from .._blas import pinned
from ..analysis.common import resolve
from ..analysis.force_closure import force_closure
from ..cones import ConeSpec
from ..errors import GraspInputError
from .._numbers import as_float
from ..grasp import Grasp
from ._epa import expanding_polytope
from ._hull import hull_facets
from ._model import WrenchModel, parse_norm, parse_torque_scale

METHODS = ("auto", "epa", "hull")
POLY_RTOL = 1e-8          # polyhedral EPA: converge to the polytope value
HULL_POINT_LIMIT = 100    # method="auto": full hull of the primitives up to this many points
SUM_POINT_LIMIT = 20000   # L-infinity full hull: at most this many Minkowski-sum points


@dataclass(frozen=True)
class EpsilonResult:
    """Ferrari--Canny epsilon of a grasp (:func:`epsilon`).

    Conventions: outward normals, SI units, torques about ``grasp.reference``;
    before any metric is taken torques are divided by ``torque_scale`` (a
    length), so a wrench ``(f, tau)`` is measured as ``||(f, tau / L)||``.
    The grasp wrench space is that of unit force: total normal force at most
    1 (``"L1"``) or every normal force at most 1 (``"Linf"``), so epsilon is
    in newtons per newton (dimensionless).

    Attributes
    ----------
    value : float
        Epsilon.  For exact cones the certified upper end ``upper`` (within
        ``rtol`` of the true value); for the full-hull polyhedral method the
        exact polytope value.  0 exactly when the grasp is not force closure
        (as :func:`graspopt.force_closure` decides).
    lower, upper : float
        Certified bounds: the ball of radius ``lower`` lies inside the grasp
        wrench space; the grasp resists at most ``upper`` (per unit force) in
        the direction ``worst_wrench``.  ``upper - lower <= rtol * upper``
        when ``converged``.
    worst_wrench : ndarray (D,)
        Unit external wrench (force, torque about the reference, SI) that the
        grasp resists least: the external wrench ``-upper * direction`` (in
        scaled coordinates) needs the whole force budget.  When the grasp is
        not force closure: the certificate of :func:`graspopt.force_closure`,
        a wrench that cannot be resisted at all.
    direction : ndarray (D,) or None
        The unit direction ``u`` (scaled coordinates, torque part per unit of
        ``torque_scale``) with ``h(u) = upper``; None when not force closure.
    is_force_closure : bool
    norm : str
        ``"L1"`` or ``"Linf"``.
    cones : tuple
        ``("exact", 0)``, ``("inner", k)`` or ``("outer", k)``.
    torque_scale : float
        The length ``L`` (metres) torques were divided by.
    method : str
        ``"epa"`` (expanding polytope), ``"hull"`` (full hull of the
        primitive wrenches) or ``"none"`` (not force closure).
    rtol : float
        Relative tolerance requested (``POLY_RTOL`` for polyhedral EPA).
    converged : bool
        False when ``max_iter`` rounds (or the point limit) were reached
        first; the bounds are still valid.
    iterations : int
        Hull builds (one per refinement round, or per part of a regional round).
    points : int
        Points in the last hull.
    socp_solves : int
        Radial programs solved by the accelerator.
    solve_time : float
        Seconds, end to end (including the force-closure check).
    hull_builds : int
        Hulls built (qhull calls that passed the check).
    facets : int
        Facets of all those hulls together (the work the lower bound took).
    """

    value: float
    lower: float
    upper: float
    worst_wrench: NDArray[np.float64]
    direction: Optional[NDArray[np.float64]]
    is_force_closure: bool
    norm: str
    cones: tuple[str, int]
    torque_scale: float
    method: str
    rtol: float
    converged: bool
    iterations: int
    points: int
    socp_solves: int
    solve_time: float
    hull_builds: int = 0
    facets: int = 0


@overload
def _check_positive(value: object, field: str, upper: float | None = None,
                    integer: Literal[False] = False) -> float: ...
@overload
def _check_positive(value: object, field: str, upper: float | None = None, *, integer: Literal[True]) -> int: ...
def _check_positive(value: object, field: str, upper: float | None = None, integer: bool = False) -> float:
    v = as_float(value, field)
    if not np.isfinite(v) or v <= 0 or (upper is not None and v >= upper) or (integer and v != int(v)):
        rng = f"in (0, {upper})" if upper is not None else "positive"
        raise GraspInputError(f"{field}: must be {'an integer ' if integer else ''}{rng}, got {value!r}")
    return int(v) if integer else v


@pinned(0)
def epsilon(grasp: Grasp, *, norm: str = "L1", cones: ConeSpec = "exact", torque_scale: float | None = None,
            rtol: float = 1e-3, method: str = "auto", max_iter: int = 60, backend: str | None = None,
            tol: float | None = None) -> EpsilonResult:
    """Ferrari--Canny epsilon: the largest ball about the origin in the grasp wrench space.

    Parameters
    ----------
    grasp : Grasp
        Outward normals, SI; torques about ``grasp.reference``.
    norm : {"L1", "Linf"}
        ``"L1"``: GWS = ``conv(union of the contact wrench sets)``, total
        normal force at most 1.  ``"Linf"``: their Minkowski sum, every
        normal force at most 1.
    cones : str or tuple, default "exact"
        ``"exact"``, ``("inner", k)`` or ``("outer", k)``.  Exact cones (certified bounds by the expanding-polytope method, see
        the module docstring), or the k-edge pyramids of
        :func:`graspopt.force_closure` (primitive wrenches: the pyramid edges
        with unit normal force; outer edges are ``1/cos(pi/k)`` longer).  For
        a given ``k``: ``inner <= exact <= outer``.
    torque_scale : float, optional
        Length ``L`` in metres; torques are divided by ``L`` first.  Default:
        the largest distance of a contact from ``grasp.reference``.  Epsilon
        is invariant under rotations of the grasp.  With the default ``L`` it
        is also invariant under scaling of the grasp; with a fixed ``L``,
        scaling the grasp by ``s`` multiplies its torque rows by ``s``.
    rtol : float
        Exact cones: stop when ``upper - lower <= rtol * upper`` (default 1e-3).
    method : {"auto", "epa", "hull"}
        ``"hull"`` (polyhedral cones only): qhull of all primitive wrenches
        (L1: ``m k`` points; L-infinity: all ``(k+1)^m`` sums of one
        primitive or 0 per contact -- exponential in ``m``, refused above
        20000 points).  ``"epa"``: the expanding-polytope method (for
        polyhedral cones it ends at the exact polytope value, to 1e-8).
        ``"auto"``: ``"epa"`` for exact cones; for pyramids ``"hull"`` when it
        needs at most 100 points, else ``"epa"``.
    max_iter : int
        Maximum number of refinement rounds (one hull build each; with the
        regional lower bound, one per part not yet certified).
    backend : str, optional
        Backend for the force-closure check and the accelerator's radial programs.
    tol : float, optional
        Force-closure tolerance (see :func:`graspopt.force_closure`).

    Returns
    -------
    EpsilonResult

    Raises
    ------
    GraspInputError
        Bad arguments.
    SolverError
        qhull failed on every attempt (see :mod:`graspopt.quality._hull`), or
        the force-closure check failed.
    """
    t0 = time.perf_counter()
    name, spec, tol = resolve(grasp, backend, cones, tol)
    nrm = parse_norm(norm)
    L = parse_torque_scale(torque_scale, grasp)
    rtol = _check_positive(rtol, "rtol", upper=1.0)
    max_iter = _check_positive(max_iter, "max_iter", integer=True)
    if method not in METHODS:
        raise GraspInputError(f"method: unknown value {method!r}; use one of {METHODS}")
    if method == "hull" and spec[0] == "exact":
        raise GraspInputError("method: 'hull' needs polyhedral cones, e.g. cones=('inner', 8); "
                              "exact cones use 'epa'")
    fc = force_closure(grasp, cones=spec, backend=backend, tol=tol)   # as force_closure(grasp, backend=backend)
    common: dict[str, Any] = dict(norm=nrm, cones=spec, torque_scale=L)
    if not fc.is_force_closure:
        # not force closure: force_closure's certificate is set
        return EpsilonResult(value=0.0, lower=0.0, upper=0.0, worst_wrench=cast("NDArray[np.float64]", fc.certificate),
                             direction=None,
                             is_force_closure=False, method="none", rtol=rtol, converged=True, iterations=0,
                             points=0, socp_solves=0, solve_time=time.perf_counter() - t0, **common)
    model = WrenchModel.build(grasp, spec, L)
    if method == "auto" and spec[0] != "exact":
        method = "hull" if _hull_size(model, nrm) <= HULL_POINT_LIMIT else "epa"
    if method == "hull":
        lower, u, npts, facets = _full_hull(model, nrm)
        upper, its, nsoc, conv, rt, builds = lower, 1, 0, True, 0.0, 1
    else:
        rt = rtol if spec[0] == "exact" else POLY_RTOL
        run = expanding_polytope(model, nrm, rt, max_iter, name)
        lower, upper, u, its, npts, nsoc, conv = (run.lower, run.upper, run.direction, run.rounds, run.points,
                                                  run.socp_solves, run.converged)
        builds, facets = run.hull_builds, run.facets
    return EpsilonResult(value=float(upper), lower=float(lower), upper=float(upper),
                         worst_wrench=_si_wrench(-u, L), direction=u, is_force_closure=True,
                         method="epa" if method != "hull" else "hull", rtol=rt if method != "hull" else 0.0,
                         converged=conv, iterations=its, points=npts, socp_solves=nsoc,
                         solve_time=time.perf_counter() - t0, hull_builds=builds, facets=facets, **common)


def _si_wrench(w_scaled: NDArray[np.float64], L: float) -> NDArray[np.float64]:
    """A wrench in scaled coordinates as a unit SI wrench (torque part times ``L``)."""
    out = np.array(w_scaled, dtype=float)
    half = 3 if len(out) == 6 else 2
    out[half:] *= L
    unit: NDArray[np.float64] = out / np.linalg.norm(out)
    return unit


# ============================================================================ full hull (polyhedral)
def _hull_size(model: WrenchModel, norm: str) -> int:
    per = cast("NDArray[np.bool_]", model.Vmask).sum(axis=1)   # polyhedral cones: Vmask is set
    if norm == "L1":
        return int(per.sum())
    return int(np.prod(per + 1.0))


def _full_hull(model: WrenchModel, norm: str) -> tuple[float, NDArray[np.float64], int, int]:
    """Classic polyhedral epsilon: qhull of all primitive wrenches (L1) or all their sums (L-infinity)."""
    c, Z = model.primitives()
    if norm == "L1":
        P = model.contact_points(c, Z)
    else:
        size = _hull_size(model, norm)
        if size > SUM_POINT_LIMIT:
            raise GraspInputError(f"method: the L-infinity full hull needs {size} Minkowski-sum points "
                                  f"(> {SUM_POINT_LIMIT}); use method='epa' or fewer edges")
        # each contact: its primitive wrenches or 0; all combinations
        per = [np.vstack([np.zeros((1, model.D)), model.contact_points(c[c == i], Z[c == i])])
               for i in range(model.m)]
        P = per[0]
        for Q in per[1:]:
            P = (P[:, None, :] + Q[None, :, :]).reshape(-1, model.D)
    f = hull_facets(P, shrink_first=False, what="polyhedral grasp wrench space")
    j = int(np.argmin(f.offsets))
    return max(float(f.offsets[j]), 0.0), f.normals[j].copy(), f.vertices, len(f.offsets)
