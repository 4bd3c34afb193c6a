"""Ferrari--Canny epsilon with exact friction cones and certified bounds.

``epsilon = min over unit u of h(u)``, the radius of the largest ball about
the origin inside the grasp wrench space (GWS), where ``h`` is the GWS's
support function (:mod:`graspopt.quality._model`).

Algorithm (expanding polytope, as in EPA, with a local accelerator)
---------------------------------------------------------------------
Keep a finite set ``P`` of points of the GWS -- sample points of the contact
wrench sets ``S_i`` (L1) or sums of one point of each ``conv({0} u S_i)``
(L-infinity).

* **Lower bound.**  ``conv(P)`` lies inside the GWS, so the smallest facet
  offset of ``conv(P)`` (qhull) is at most epsilon (0 while the origin is
  not inside ``conv(P)``).
* **Upper bound.**  ``h(u) >= epsilon`` for every unit ``u``, so the smallest
  support value found is an upper bound; ``h`` is evaluated in closed form,
  for many directions at once.
* **Refinement.**  Query ``h`` at the normals of the facets whose offset is
  below ``(1 - rtol) * upper`` (all at once, vectorised) and add the support
  points there -- the maximisers, on the boundary of the GWS -- of every
  contact that lies beyond the facet plane.  A new point is skipped when a
  point of the same contact lies within an angle whose arc sagitta is a
  quarter of the remaining gap (coarse far from the minimum, fine near it).
  Stop when ``lower >= (1 - rtol) * upper``.
* **Start.**  L1: 3 points on each contact's circle (the 6 octahedron
  vertices of a soft finger's ellipsoid, both ends of a planar or
  torsion-only contact, the normal wrench of a frictionless one);
  L-infinity: support points in the ``2 D`` axis directions and ``2 D``
  fixed random ones.
* **Accelerator.**  A local minimiser of ``h`` on the sphere is found with a
  few radial programs (largest wrench along ``c`` inside the GWS, one SOCP
  each through the graspopt backends): their duals give the normal ``u`` of
  the GWS where the ray along ``c`` leaves it, and ``c <- u`` is iterated
  (the radial value decreases monotonically).  The solver output is only
  used as a search direction: bounds come from numpy and qhull alone, so a
  failed or inaccurate solve cannot make an answer wrong.  If the local
  minimum is not the global one, the hull shows it (a low facet elsewhere)
  and the refinement continues there.  It is started from the best facet of
  the first hull and then from every facet within 5% of ``upper`` that is
  more than 0.2 rad from the minima already known (at most 8 per round);
  around each minimum found, the touching points of the active contacts and
  their neighbours at the angle ``3 sqrt(rtol)`` are added to ``P``.

Both bounds hold after any number of rounds (``converged=False`` results
are still brackets); every hull is checked in numpy before its offsets are
used (:mod:`graspopt.quality._hull`).  The polyhedral (pyramid) versions use
the same machinery with the pyramids' finite vertex sets (the method then
ends at the exact polytope value) or the classic full hull of all primitive
wrenches.

Cost.  A generic grasp with 3-4 point contacts needs 2 hull builds of
20-40 points and about 3 radial programs (a few milliseconds, see
``benchmarks/bench_quality.py``).  Grasps with many equally weak directions
need many more points, because each of them must be resolved to ``rtol``:
three fingers at 120 degrees (12 symmetric minima) take about 2 s at
``rtol=1e-3`` and 0.1 s at ``1e-2``; two antipodal soft fingers (a continuum
of minima, by rotational symmetry) several seconds at ``1e-3``.  The
L-infinity space, a Minkowski sum, also needs more points (0.1-1 s).
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any, Literal, Optional, cast, overload

import numpy as np
from numpy.typing import NDArray

from .._blas import pinned
from .. import backends
from ..analysis.common import resolve
from ..analysis.force_closure import force_closure
from ..cones import ConeSpec
from ..errors import GraspInputError, SolverError
from ..formulations.resistance import resistance_program
from ..formulations.task import linf_radial_program
from .._numbers import as_float
from ..grasp import Grasp
from ._hull import hull_facets
from ._model import WrenchModel, initial_z, parse_norm, parse_torque_scale, spread_z

METHODS = ("auto", "epa", "hull")
POLY_RTOL = 1e-8          # polyhedral EPA: converge to the polytope value
HULL_POINT_LIMIT = 100    # method="auto": full hull of the primitives up to this many points
SUM_POINT_LIMIT = 20000   # L-infinity full hull: at most this many Minkowski-sum points
_MAX_POINTS = 800         # refinement stops (converged=False) beyond this many hull points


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
        Hull builds.
    points : int
        Points in the last hull.
    socp_solves : int
        Radial programs solved by the accelerator.
    solve_time : float
        Seconds, end to end (including the force-closure check).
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
        Maximum number of hull builds.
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
    fc = force_closure(grasp, cones=spec, backend=name, tol=tol)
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
        lower, u, npts = _full_hull(model, nrm)
        upper, its, nsoc, conv, rt = lower, 1, 0, True, 0.0
    else:
        rt = rtol if spec[0] == "exact" else POLY_RTOL
        lower, upper, u, its, npts, nsoc, conv = _epa(model, nrm, rt, max_iter, name)
    return EpsilonResult(value=float(upper), lower=float(lower), upper=float(upper),
                         worst_wrench=_si_wrench(-u, L), direction=u, is_force_closure=True,
                         method="epa" if method != "hull" else "hull", rtol=rt if method != "hull" else 0.0,
                         converged=conv, iterations=its, points=npts, socp_solves=nsoc,
                         solve_time=time.perf_counter() - t0, **common)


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


def _full_hull(model: WrenchModel, norm: str) -> tuple[float, NDArray[np.float64], int]:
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
    normals, off, _, nv = hull_facets(P, shrink_first=False, what="polyhedral grasp wrench space")
    j = int(np.argmin(off))
    return max(float(off[j]), 0.0), normals[j].copy(), nv


# ============================================================================ expanding polytope
class _Points:
    """The point set of the expanding polytope.

    L1: rows ``(contact c, z)`` -> point ``B_c (1, s_c z)``; a new ``z`` within
    its angle tolerance of an existing ``z`` of the same contact (or of an
    earlier candidate) is dropped.  L-infinity: explicit points (sums),
    dropped when within the tolerance times their size of an existing point.
    """

    def __init__(self, model: WrenchModel, norm: str) -> None:
        self.model, self.norm = model, norm
        self.c = np.zeros(0, dtype=np.int64)
        self.Z = np.zeros((0, 3))
        self.P = np.zeros((0, model.D))

    def add_z(self, c: NDArray[np.int64], Z: NDArray[np.float64], tol: float | NDArray[np.float64]) -> int:
        if len(c) == 0:
            return 0
        model = self.model
        tol = np.broadcast_to(np.asarray(tol, dtype=float), (len(c),))
        if model.V is not None:  # snap to the pyramid's vertex of the closest direction
            tol = np.full(len(c), 1e-9)  # distinct vertices are never merged (finite sets)
            Vc = model.V[c]
            vals = np.einsum("pj,pvj->pv", Z, Vc) / np.maximum(np.linalg.norm(Vc, axis=2), 1e-300)
            vals = np.where(cast("NDArray[np.bool_]", model.Vmask)[c], vals, -np.inf)   # set with V
            Z = model.V[c, vals.argmax(axis=1)]
        ct = np.cos(tol)
        nz = np.linalg.norm(Z, axis=1)
        un = Z / np.maximum(nz, 1e-300)[:, None]
        zero = nz == 0
        def close(a_c: NDArray[np.int64], a_un: NDArray[np.float64],
                  a_zero: NDArray[np.bool_]) -> NDArray[np.float64]:
            cos = np.where(c[:, None] == a_c[None, :], un @ a_un.T, -2.0)
            return np.where(zero[:, None] & a_zero[None, :] & (c[:, None] == a_c[None, :]), 1.0, cos)
        if len(self.c):
            en_n = np.linalg.norm(self.Z, axis=1)
            new = (close(self.c, self.Z / np.maximum(en_n, 1e-300)[:, None], en_n == 0) < ct[:, None]).all(axis=1)
        else:
            new = np.ones(len(c), dtype=bool)
        earlier = np.tril(close(c, un, zero) >= ct[:, None], -1).any(axis=1)
        keep = new & ~earlier
        if not keep.any():
            return 0
        self.c = np.concatenate([self.c, c[keep]])
        self.Z = np.vstack([self.Z, Z[keep]])
        self.P = np.vstack([self.P, model.contact_points(c[keep], Z[keep])])
        return int(keep.sum())

    def add_points(self, P: NDArray[np.float64], dist: float | NDArray[np.float64] = 0.0) -> int:
        """Add the points that are not duplicates of existing ones and lie farther than their ``dist``
        (absolute, per candidate) from every earlier kept candidate."""
        if len(P) == 0:
            return 0
        size = np.maximum(np.linalg.norm(P, axis=1), 1e-300)
        if len(self.P):
            d = np.linalg.norm(P[:, None, :] - self.P[None, :, :], axis=2).min(axis=1)
            new = d > 1e-11 * size
        else:
            new = np.ones(len(P), dtype=bool)
        lim = np.maximum(np.broadcast_to(np.asarray(dist, dtype=float), (len(P),)), 1e-11 * size)
        dd = np.linalg.norm(P[:, None, :] - P[None, :, :], axis=2)
        earlier = np.tril(dd <= lim[:, None], -1).any(axis=1)
        keep = new & ~earlier
        self.P = np.vstack([self.P, P[keep]])
        return int(keep.sum())

    def add_support(self, U: NDArray[np.float64], hc: NDArray[np.float64], Z: NDArray[np.float64],
                    tol: float | NDArray[np.float64], dist: float | NDArray[np.float64] = 0.0) -> int:
        """The support points of directions ``U`` (``hc`` (q, m), ``Z`` (q, m, 3) from the model).

        L1: dropped within the angle ``tol`` of a point of the same contact; L-infinity: within ``dist``.
        """
        if self.norm == "L1":
            i = hc.argmax(axis=1)
            return self.add_z(i, Z[np.arange(len(i)), i], tol)
        return self.add_points(self.model.sum_points(Z, (hc > 0).astype(float)), dist)

    def add_local(self, u: NDArray[np.float64], delta: float, frac: float = 0.9,
                  x: NDArray[np.float64] | None = None, dist: float = 0.0) -> int:
        """Points around the touching points of the direction ``u``: every contact within ``frac`` of the
        maximum (L1) or every active contact (L-infinity), its maximiser and neighbours at angle ``delta``
        (for pyramids: the next-best vertices)."""
        model = self.model
        val, hc, Z = model.support(u[None], self.norm)
        hc, Z = hc[0], Z[0]
        if self.norm == "L1":
            act = np.flatnonzero(hc >= frac * hc.max())
        else:
            act = np.flatnonzero(hc > -0.05 * max(val[0], 1e-300))
        cands_c, cands_z = [act], [Z[act]]
        if x is not None:  # flat contacts: where the radial program's forces touch the cone
            lay = model.layout
            fn = x[lay.offset[act]]
            ft = np.zeros((len(act), 3))
            for j in range(3):
                has = model.k[act] > j
                ft[has, j] = x[lay.offset[act[has]] + 1 + j] / model.s[act[has], j]
            nt = np.linalg.norm(ft, axis=1)
            ok = (fn > 1e-9) & (nt > 1e-9 * np.maximum(fn, 1e-300)) & (model.k[act] >= 2)
            cands_c.append(act[ok])
            cands_z.append(ft[ok] / nt[ok, None])
        c0 = np.concatenate(cands_c)
        z0 = np.concatenate(cands_z)
        if model.V is None:  # neighbours of the touching points (not of the flat contacts' force points)
            row, zs = spread_z(cands_z[0], model.k[act], delta)
            cs, zz = np.concatenate([c0, act[row]]), np.vstack([z0, zs])
        else:  # pyramids: the 3 best vertices of every active contact
            g0 = u @ model.Bn.T
            gt = np.einsum("d,mjd->mj", u, model.Bt) * model.s
            vals = np.einsum("mj,mvj->mv", gt, model.V) + g0[:, None]
            vals = np.where(cast("NDArray[np.bool_]", model.Vmask), vals, -np.inf)   # set with V
            top = np.argsort(-vals[act], axis=1)[:, :3]
            ok = np.isfinite(np.take_along_axis(vals[act], top, axis=1))
            cs = np.repeat(act, top.shape[1])[ok.ravel()]
            zz = model.V[cs, top.ravel()[ok.ravel()]]
        if self.norm == "L1":
            return self.add_z(cs, zz, 0.3 * delta)
        # L-infinity: vary one contact at a time around the support configuration
        on = (hc > 0).astype(float)
        base = np.repeat(Z[None], len(cs), axis=0)
        base[np.arange(len(cs)), cs] = zz
        ons = np.repeat(on[None], len(cs), axis=0)
        ons[np.arange(len(cs)), cs] = 1.0
        P = [model.sum_points(base, ons)]
        near0 = np.flatnonzero(np.abs(hc) <= 0.05 * max(val[0], 1e-300))
        if len(near0):  # toggle contacts on the on/off boundary
            tog = np.repeat(on[None], len(near0), axis=0)
            tog[np.arange(len(near0)), near0] = 1.0 - tog[np.arange(len(near0)), near0]
            P.append(model.sum_points(np.repeat(Z[None], len(near0), axis=0), tog))
        return self.add_points(np.vstack(P), dist)


def _radial(model: WrenchModel, norm: str, c: NDArray[np.float64], backend: str, iters: int,
            rtol: float) -> list[tuple[float, NDArray[np.float64], NDArray[np.float64]]]:
    """Fixed-point iteration ``c <- u(c)`` on the radial programs; returns ``[(h(u), u, x), ...]``."""
    out = []
    best = np.inf
    lay = model.layout
    for _ in range(iters):
        prog = resistance_program(lay, -c) if norm == "L1" else linf_radial_program(lay, -c)
        try:
            sol = backends.solve(prog, backend)
        except Exception:  # the accelerator is optional: any solver trouble just ends it
            break
        if sol.status not in ("solved", "almost_solved"):
            break
        u = -np.asarray(sol.z[:model.D], dtype=float)
        nu = float(np.linalg.norm(u))
        if not (np.isfinite(nu) and nu > 0) or u @ c <= 0:
            break
        u = u / nu
        hu = float(model.support(u[None], norm)[0][0])
        out.append((hu, u, np.asarray(sol.x[:lay.n], dtype=float)))
        if hu > best * (1.0 - 0.1 * rtol):
            break
        best, c = hu, u
    return out


def _epa(model: WrenchModel, norm: str, rtol: float, max_iter: int, backend: str,
         k0: int = 3, spread: float | None = None, coarse: float = 0.3, tau: float = 0.05, max_query: int = 400,
         max_new: int | None = None, max_starts: int = 8,
         tau_start: float = 0.05) -> tuple[float, float, NDArray[np.float64], int, int, int, bool]:
    """The expanding-polytope method of the module docstring.

    Refinement tolerance (L1): the support point of a facet with normal ``n``
    is added unless a point of the same contact lies within the angle
    ``sqrt(max(rtol U, h(n) - U) / (2 R))`` (``U`` the upper bound, ``R`` the
    contact's tangential support ``||s g_t||``): the sagitta ``R angle^2 / 2``
    of an arc of that angle, a quarter of the allowed gap, is what the hull
    may lose there.  At most ``max(max_new, points / 2)`` new points per round
    (default ``max_new = 8 m``), lowest facets first.

    Returns ``(lower, upper, u, hull builds, points, radial solves, converged)``.
    """
    D = model.D
    base_new = 8 * model.m if max_new is None else max_new
    spread = float(np.clip(3.0 * np.sqrt(rtol), 0.05, 0.3)) if spread is None else spread
    pts = _Points(model, norm)
    if norm == "L1":
        c, Z = initial_z(model, k0)
        pts.add_z(c, Z, 1e-9)
    else:
        rng = np.random.default_rng(1)
        U0 = rng.normal(size=(2 * D, D))
        U0 = np.vstack([np.eye(D), -np.eye(D), U0 / np.linalg.norm(U0, axis=1, keepdims=True)])
        _, hc, Z = model.support(U0, norm)
        pts.add_support(U0, hc, Z, 0.0)
    upper, u_best = np.inf, None
    known: list[NDArray[np.float64]] = []
    nsoc = builds = 0
    lower = 0.0
    converged = False
    for it in range(max_iter):
        normals, off, shrink, nv = hull_facets(pts.P)
        builds += 1
        lower = max(float(off.min()), 0.0)
        # a hull of shrunk points cannot certify better than the shrink
        if np.isfinite(upper) and lower >= (1.0 - max(rtol, 20.0 * shrink)) * upper:
            converged = True
            break
        if len(pts.P) > _MAX_POINTS:
            break
        sel = np.argsort(off)[:max_query]
        if np.isfinite(upper):
            sel = sel[off[sel] < (1.0 - rtol) * upper]
        N = normals[sel]
        val, hc, Z = model.support(N, norm)
        j = int(np.argmin(val))
        if val[j] < upper:
            upper, u_best = float(val[j]), N[j].copy()
        # accelerator: local minima of h from the critical facets not near a known minimum
        crit = np.flatnonzero(val <= (1.0 + tau_start) * upper)
        crit = crit[np.argsort(val[crit], kind="stable")]
        starts = 0
        for k in crit:
            if starts >= max_starts:
                break
            if known and max(float(N[k] @ v) for v in known) > np.cos(0.2):
                continue
            starts += 1
            rad = _radial(model, norm, N[k], backend, 4, rtol)
            nsoc += len(rad)
            for hu, uu, _ in rad:
                if hu < upper:
                    upper, u_best = hu, uu.copy()
            known.append(rad[-1][1] if rad else N[k])
            pts.add_local(known[-1], spread, x=rad[-1][2] if rad else None)
        keep = off[sel] < (1.0 - rtol) * upper
        if it == 0:  # first round: the coarse hull's far facets get their support point, coarsely
            far = keep & (val > (1.0 + tau) * upper)
            pts.add_support(N[far], hc[far], Z[far], coarse, dist=0.5 * (val[far] - off[sel][far]))
            continue
        if not keep.any():
            continue
        Nk, hk, Zk, vk, ok_ = N[keep], hc[keep], Z[keep], val[keep], off[sel][keep]
        before = len(pts.P)
        max_new = max(base_new, before // 2)   # grow geometrically when many facets are low
        if norm == "L1":
            # every contact whose support point lies beyond the facet plane, lowest facets first
            f, c = np.nonzero(hk > ok_[:, None] + 1e-12 * upper)
            order = np.lexsort((-hk[f, c], ok_[f]))[:max_new * 4]
            f, c = f[order], c[order]
            R = hk[f, c] - np.einsum("qd,qd->q", Nk[f], model.Bn[c])
            R = np.maximum(R, 1e-12 * max(upper, 1e-300))
            tol = np.clip(np.sqrt(0.5 * np.maximum(rtol * upper, hk[f, c] - upper) / R), 1e-3, coarse)
            pts.add_z(c, Zk[f, c], tol)
            extra = len(pts.P) - before - max_new
            if extra > 0:   # keep the lowest facets' points only
                pts.c, pts.Z, pts.P = pts.c[:-extra], pts.Z[:-extra], pts.P[:-extra]
            if len(pts.P) == before:  # never stall: the lowest facets' support points, undeduplicated
                pts.add_z(c[:4], Zk[f[:4], c[:4]], 1e-9)
        else:
            # candidates closer than half their facet's gap to an earlier one would cut that facet too
            P_new = model.sum_points(Zk[:max_new], (hk[:max_new] > 0).astype(float))
            pts.add_points(P_new, 0.5 * (vk[:max_new] - ok_[:max_new]))
            if len(pts.P) == before:
                pts.add_points(P_new[:4])
    if u_best is None:  # only when max_iter rounds produced no query (cannot happen for max_iter >= 1)
        raise SolverError("epsilon: no support direction was evaluated", status="internal", backend="qhull")
    return lower, upper, u_best, builds, len(pts.P), nsoc, converged
