"""Contact wrench sets in the torque-scaled wrench space: support functions and sample points.

Let ``L`` be the torque scale (metres).  A wrench ``(f, tau)`` (SI, torque
about ``grasp.reference``) is measured as ``w = (f, tau / L)``; every metric in
:mod:`graspopt.quality` is taken in these coordinates with the Euclidean norm.

Contact ``i`` has local force coordinates ``x_i = (f_n, f_t)`` (see
:mod:`graspopt.cones`): ``f_t`` has ``k_i`` components -- 2 tangential forces
for a point contact, 2 forces and the torsional moment for a soft finger, 1
for a planar contact or a torsion-only soft finger, 0 for a frictionless
one.  With ``B_i`` the columns of the scaled wrench basis of contact ``i``,
its wrenches with unit normal force are::

    S_i = { B_i (1, s_i * z) : ||z|| <= 1 }      (exact cones)

with the weights ``s_i = (mu, mu)``, ``(mu, mu, torsion)``, ``(mu,)`` or
``(torsion,)``: ``||(f_t / mu, tau / torsion)|| <= f_n`` is ``f_t = s * z``.
The maximum of ``u . w`` over ``S_i`` is attained at ``z = s*g_t / ||s*g_t||``
with ``g = B_i' u = (g_n, g_t)``, so the support function is::

    h_i(u) = g_n + ||s_i * g_t||

(point: ``g_n + mu ||g_t||``; soft: ``g_n + ||(mu g_t, torsion g_tau)||``;
frictionless: ``g_n``).  Torque scaling: ``B_i`` maps local forces to
*scaled* wrenches -- the column of a force direction ``d`` is
``(d, (p_i - reference) x d / L)`` and that of the torsional moment (N m) is
``(0, -n_i / L)`` -- and the metric is Euclidean in scaled coordinates, so
``u`` is a unit vector there and ``h_i(u) = max over S_i of u . w`` needs no
further factor; e.g. ``g_tau = -u_tau . n_i / L`` and the soft term is
``torsion * g_tau``.  For the polyhedral cones ``("inner", k)`` / ``("outer", k)`` the
unit ball of ``z`` is replaced by the polygon/polytope of
:mod:`graspopt.cones` (its vertices ``V_i``) and ``h_i(u) = g_n + max_v (s*v) . g_t``.

The L1 grasp wrench space (total normal force at most 1) is
``conv({0} u S_1 u ... u S_m)`` with support ``max(0, max_i h_i)``; the
L-infinity one (every normal force at most 1) is the Minkowski sum of the
``conv({0} u S_i)`` with support ``sum_i max(0, h_i)``.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import cast

import numpy as np
from numpy.typing import NDArray

from ..cones import Layout, Role, build_layout, soft_polytope
from ..errors import GraspInputError
from .._numbers import as_float
from ..grasp import Grasp

NORMS = {"l1": "L1", "linf": "Linf", "l∞": "Linf", "linfinity": "Linf"}


def parse_norm(norm: object) -> str:
    """``"L1"`` or ``"Linf"`` (``"L∞"`` accepted), else GraspInputError."""
    key = norm.lower().replace("-", "").replace("_", "") if isinstance(norm, str) else None
    if key not in NORMS:
        raise GraspInputError(f"norm: unknown value {norm!r}; use 'L1' (total normal force <= 1) or "
                              "'Linf' (every normal force <= 1)")
    return NORMS[key]


def parse_torque_scale(torque_scale: object, grasp: Grasp) -> float:
    """A positive finite length in metres; ``None`` gives the default (see :func:`default_torque_scale`)."""
    if torque_scale is None:
        return default_torque_scale(grasp)
    L = as_float(torque_scale, "torque_scale")
    if not (np.isfinite(L) and L > 0):
        raise GraspInputError(f"torque_scale: must be a positive finite length in metres, got {torque_scale}")
    return L


def default_torque_scale(grasp: Grasp) -> float:
    """The largest distance of a contact from ``grasp.reference`` (metres; 1 if all contacts sit on it).

    This is also the conditioning length of :class:`graspopt.cones.Layout`.
    """
    r = grasp.points - grasp.reference
    big = float(np.abs(r).max())
    if not big > 0:
        return 1.0
    r = r / big   # the squares of tiny or huge lever arms would underflow or overflow
    L = big * float(np.sqrt((r * r).sum(axis=1).max()))
    # relative to the coordinates (not to 1 m): lever arms at rounding level mean the contacts sit on it
    if not L > 1e-12 * float(np.abs(grasp.points).max()):
        L = 1.0
    return L


def metric_layout(grasp: Grasp, spec: tuple[str, int], L: float) -> Layout:
    """The layout of ``grasp`` with its wrench basis in the metric scaling (torque rows divided by ``L``)."""
    lay = build_layout(grasp, spec)
    if lay.length == L:
        return lay
    basis = lay.basis.copy()
    half = 3 if basis.shape[0] == 6 else 2
    basis[half:] *= lay.length / L
    # a new basis: the cached SVD belongs to the old one
    return dataclasses.replace(lay, basis=basis, length=L, rank_info=None)


def _tangent_frame(z: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Two unit vectors orthogonal to each unit row of ``z`` (shape (p, 3))."""
    a = np.where(np.abs(z[:, :1]) < 0.9, np.array([[1.0, 0.0, 0.0]]), np.array([[0.0, 1.0, 0.0]]))
    e1 = a - (a * z).sum(axis=1, keepdims=True) * z
    e1 /= np.linalg.norm(e1, axis=1, keepdims=True)
    e2 = np.cross(z, e1)
    return e1, e2


@dataclass(frozen=True, eq=False)
class WrenchModel:
    """The contact wrench sets of one grasp in the metric scaling (see module docstring).

    Attributes
    ----------
    layout : Layout
        Metric layout (basis torque rows divided by ``L``).
    L : float
        Torque scale, metres.
    D, m : int
        Wrench dimension and number of contacts.
    k : ndarray (m,)
        Number of tangential coordinates per contact (0..3).
    s : ndarray (m, 3)
        Weights ``s_i`` (zero-padded).
    Bn : ndarray (m, D)
        Wrench of unit normal force per contact.
    Bt : ndarray (m, 3, D)
        Wrench of each unit tangential coordinate (zero-padded).
    V : ndarray (m, nv, 3) or None
        Polyhedral cones: vertices of the unit-normal-force cross-section in
        ``z`` coordinates (``Vmask`` marks the valid ones); None for exact cones.
    """

    layout: Layout
    L: float
    D: int
    m: int
    k: NDArray[np.int64]
    s: NDArray[np.float64]
    Bn: NDArray[np.float64]
    Bt: NDArray[np.float64]
    V: NDArray[np.float64] | None
    Vmask: NDArray[np.bool_] | None
    spec: tuple[str, int]

    @classmethod
    def build(cls, grasp: Grasp, spec: tuple[str, int], L: float) -> "WrenchModel":
        lay = metric_layout(grasp, spec, L)
        B = lay.basis
        D = B.shape[0]
        m = lay.m
        k = lay.nvar - 1
        s = np.zeros((m, 3))
        Bt = np.zeros((m, 3, D))
        for j in range(3):
            has = k > j
            idx = np.flatnonzero(has)
            col = lay.offset[idx] + 1 + j
            role = lay.role[col]
            s[idx, j] = np.where(role == Role.TORSION, lay.gamma[idx], lay.mu[idx])
            Bt[idx, j] = B[:, col].T
        Bn = B[:, lay.normal_idx].T.copy()
        V = Vmask = None
        if spec[0] != "exact":
            V, Vmask = _vertices(k, spec)
        return cls(layout=lay, L=L, D=D, m=m, k=k, s=s, Bn=Bn, Bt=Bt, V=V, Vmask=Vmask, spec=spec)

    # ---------------------------------------------------------------- support
    def contact_support(self, U: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Per-contact support values ``h_i(u)`` (q, m) and maximisers ``z`` (q, m, 3) for unit rows of ``U``."""
        g0 = U @ self.Bn.T                                  # (q, m)
        gt = np.einsum("qd,mjd->qmj", U, self.Bt) * self.s  # (q, m, 3): s * g_t
        if self.V is None:
            T = np.sqrt((gt * gt).sum(axis=2))
            with np.errstate(invalid="ignore", divide="ignore"):
                Z = np.where(T[..., None] > 0, gt / T[..., None], 0.0)
            return g0 + T, Z
        vals = np.einsum("qmj,mvj->qmv", gt, self.V)
        vals = np.where(cast("NDArray[np.bool_]", self.Vmask)[None], vals, -np.inf)   # set with V
        j = vals.argmax(axis=2)
        Z = self.V[np.arange(self.m)[None, :], j]
        return g0 + np.take_along_axis(vals, j[..., None], axis=2)[..., 0], Z

    def support(self, U: NDArray[np.float64],
                norm: str) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
        """Support values (q,), per-contact values (q, m) and maximisers (q, m, 3) of the norm's GWS."""
        hc, Z = self.contact_support(U)
        if norm == "L1":
            val = np.maximum(hc.max(axis=1), 0.0)
        else:
            val = np.maximum(hc, 0.0).sum(axis=1)
        return val, hc, Z

    # ---------------------------------------------------------------- points
    def contact_points(self, c: NDArray[np.int64], Z: NDArray[np.float64]) -> NDArray[np.float64]:
        """Wrenches ``B_c (1, s_c * z)`` for contact indices ``c`` (p,) and ``Z`` (p, 3)."""
        out: NDArray[np.float64] = self.Bn[c] + np.einsum("pj,pjd->pd", self.s[c] * Z, self.Bt[c])
        return out

    def sum_points(self, Z: NDArray[np.float64], on: NDArray[np.float64]) -> NDArray[np.float64]:
        """Sums over contacts of ``on_i B_i (1, s_i z_i)`` for ``Z`` (p, m, 3) and ``on`` (p, m)."""
        out: NDArray[np.float64] = on @ self.Bn + np.einsum("pmj,mjd->pd", on[..., None] * self.s[None] * Z, self.Bt)
        return out

    def primitives(self) -> tuple[NDArray[np.int64], NDArray[np.float64]]:
        """Polyhedral cones: all (contact, vertex) pairs as ``(c, Z)``."""
        c, j = np.nonzero(cast("NDArray[np.bool_]", self.Vmask))
        return c, cast("NDArray[np.float64]", self.V)[c, j]


def _vertices(k: NDArray[np.int64], spec: tuple[str, int]) -> tuple[NDArray[np.float64], NDArray[np.bool_]]:
    """Cross-section vertices per contact for polyhedral cones, matching :mod:`graspopt.cones`.

    One template per number of tangential coordinates (0: the normal force
    alone; 1: both ends; 2: the k-gon; 3: the soft polytope), padded and
    indexed by ``k`` -- no loop over contacts.
    """
    name, kk = spec
    th = 2 * np.pi * np.arange(kk) / kk
    rad = 1.0 if name == "inner" else 1.0 / np.cos(np.pi / kk)
    templates = [np.zeros((1, 3)), np.array([[1.0, 0, 0], [-1.0, 0, 0]]),
                 np.stack([rad * np.cos(th), rad * np.sin(th), np.zeros(kk)], axis=1)]
    if (k == 3).any():
        _, r_in, verts = soft_polytope(kk)
        templates.append(verts * (r_in if name == "inner" else 1.0))
    else:
        templates.append(np.zeros((1, 3)))
    nv = max(len(t) for t in templates)
    T = np.zeros((4, nv, 3))
    Tm = np.zeros((4, nv), dtype=bool)
    for i, t in enumerate(templates):   # 4 templates, not contacts
        T[i, :len(t)] = t
        Tm[i, :len(t)] = True
    used = Tm[:, :][np.unique(k)].any(axis=0)
    return T[k][:, used], Tm[k][:, used]


def initial_z(model: WrenchModel, k0: int) -> tuple[NDArray[np.int64], NDArray[np.float64]]:
    """Coarse samples of every exact contact set: ``(c, Z)``.

    ``k = 0``: the normal wrench; ``k = 1``: both ends (exact); ``k = 2``:
    ``k0`` points on the circle; ``k = 3``: the 6 octahedron vertices.
    """
    cs, zs = [], []
    th = 2 * np.pi * np.arange(k0) / k0
    ring = np.stack([np.cos(th), np.sin(th), np.zeros(k0)], axis=1)
    per = {0: np.zeros((1, 3)), 1: np.array([[1.0, 0, 0], [-1.0, 0, 0]]), 2: ring,
           3: np.vstack([np.eye(3), -np.eye(3)])}
    for ki in range(4):
        idx = np.flatnonzero(model.k == ki)
        if len(idx):
            z = per[ki]
            cs.append(np.repeat(idx, len(z)))
            zs.append(np.tile(z, (len(idx), 1)))
    return np.concatenate(cs), np.concatenate(zs)


def spread_z(z: NDArray[np.float64], k: NDArray[np.int64], delta: float) -> tuple[NDArray[np.int64], NDArray[np.float64]]:
    """Neighbours at angle ``delta`` of unit ``z`` (p, 3) on their circle (k = 2) or sphere (k = 3).

    Returns ``(row, Z)``: indices into ``z`` and the neighbours.
    """
    rows, out = [], []
    i2 = np.flatnonzero(k == 2)
    if len(i2):
        th = np.arctan2(z[i2, 1], z[i2, 0])
        for sgn in (1.0, -1.0):
            t = th + sgn * delta
            rows.append(i2)
            out.append(np.stack([np.cos(t), np.sin(t), np.zeros(len(i2))], axis=1))
    i3 = np.flatnonzero(k == 3)
    if len(i3):
        zz = z[i3] / np.linalg.norm(z[i3], axis=1, keepdims=True)
        e1, e2 = _tangent_frame(zz)
        for e in (e1, -e1, e2, -e2):
            rows.append(i3)
            out.append(np.cos(delta) * zz + np.sin(delta) * e)
    if not rows:
        return np.zeros(0, dtype=np.int64), np.zeros((0, 3))
    return np.concatenate(rows), np.concatenate(out)
