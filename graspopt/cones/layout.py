"""The :class:`Layout` of a grasp: local variables, wrench basis and cone rows (see :mod:`graspopt.cones`)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from .._caches import BoundedCache
from .models import MODELS, Kind, Role
from .spec import ConeSpec, parse_cones
from .structure import Block, Structure, get_structure

if TYPE_CHECKING:
    from ..analysis.common import RankInfo
    from ..grasp import Grasp

_ONES: BoundedCache[NDArray[np.float64]] = BoundedCache("unit torsion vectors", 256)


@dataclass(eq=False, slots=True)
class Layout:
    """Local variables, wrench basis and cone rows of one grasp (see :mod:`graspopt.cones`).

    Attributes
    ----------
    key : tuple
        Structure key: equal keys give identical sparsity patterns.
    kinds, offset, nvar : ndarray (m,)
        Effective contact kind (:class:`~graspopt.cones.Kind`), first variable index and variable count.
    normal_idx : ndarray (m,)
        Index of each contact's normal force ``f_n`` in ``x``.
    contact_of, role : ndarray (n,)
        Contact index and role (:class:`~graspopt.cones.Role`) per variable.
    basis : ndarray (D, n)
        Wrench basis, torque rows divided by ``length``.
    length : float
        Torque scale (metres): the largest contact distance from the reference.
    directions : ndarray (n, d)
        World force of one unit of each variable (zero for torsion).
    axis_scale : ndarray (n,) or None
        Force (N) per unit of each variable: ``mu2 / mu`` for the second
        tangent of an elliptic contact (its variable is ``f_t2 * mu / mu2``,
        which makes its cone the point cone of ``mu``), 1 otherwise; ``None``
        when every variable is the force itself.
    m_rows, m_cols, m_const, m_nu : ndarray
        COO entries of ``M(nu)``: value ``m_const + nu_i * m_nu``.
    n_rows : int
        Number of cone rows.
    cones : tuple of (str, int)
        Cone of each block of rows, in row order: all "nonneg" blocks first.
    blocks : tuple of (kind, contacts, row0, rows, cone)
        Row blocks grouped by kind, for vectorised per-contact checks.
    h : ndarray (n_rows,)
        ``M @ a`` -- the shift of every row per unit margin.
    nu : ndarray (m,)
        ``1/mu`` per contact used for ``M`` (``0`` means infinite friction).
    mu : ndarray (m,)
        Friction coefficient per contact used (``inf`` where ``nu == 0``); the
        first-axis coefficient ``mu_1`` for elliptic contacts.
    gamma : ndarray (m,)
        Torsional length per contact (1 where unused).
    cone_spec : tuple
        The parsed ``cones=`` value.
    """

    key: tuple[int, tuple[int, ...], tuple[str, int]]
    m: int
    dim: int
    structure: Structure
    basis: NDArray[np.float64]
    length: float
    directions: NDArray[np.float64]
    m_const: NDArray[np.float64]
    nu: NDArray[np.float64]
    mu: NDArray[np.float64]
    gamma: NDArray[np.float64]
    cone_spec: tuple[str, int]
    axis_scale: NDArray[np.float64] | None = None
    rank_info: RankInfo | None = None   # cache of graspopt.analysis.common.rank_info(self)
    own_values: NDArray[np.float64] | None = None  # cache of cone_values() for the grasp's own friction

    # the structural part (shared by every grasp with the same key)
    @property
    def kinds(self) -> NDArray[np.int64]:
        return self.structure.kinds
    @property
    def offset(self) -> NDArray[np.int64]:
        return self.structure.offset
    @property
    def normal_idx(self) -> NDArray[np.int64]:
        return self.structure.offset
    @property
    def nvar(self) -> NDArray[np.int64]:
        return self.structure.nvar
    @property
    def n(self) -> int:
        return self.structure.n
    @property
    def contact_of(self) -> NDArray[np.int64]:
        return self.structure.contact_of
    @property
    def role(self) -> NDArray[np.int64]:
        return self.structure.role
    @property
    def m_rows(self) -> NDArray[np.int64]:
        return self.structure.m_rows
    @property
    def m_cols(self) -> NDArray[np.int64]:
        return self.structure.m_cols
    @property
    def m_nu(self) -> NDArray[np.float64]:
        return self.structure.m_nu
    @property
    def m_nu_contact(self) -> NDArray[np.int64]:
        return self.structure.m_contact
    @property
    def n_rows(self) -> int:
        return self.structure.n_rows
    @property
    def row_contact(self) -> NDArray[np.int64]:
        return self.structure.row_contact
    @property
    def cones(self) -> tuple[tuple[str, int], ...]:
        return self.structure.cones
    @property
    def blocks(self) -> tuple[Block, ...]:
        return self.structure.blocks
    @property
    def h(self) -> NDArray[np.float64]:
        return self.structure.h
    @property
    def has_torsion(self) -> bool:
        """Whether some contact has a torsional moment variable (a soft finger)."""
        return self.structure.has_torsion

    def cone_values(self, nu: NDArray[np.float64] | float | None = None) -> NDArray[np.float64]:
        """COO values of ``M`` for per-contact ``nu`` (default: the grasp's own, computed once; read-only).

        A float ``nu`` applies to every frictional contact (frictionless rows have no ``nu`` part).
        """
        if nu is None:
            own = self.own_values
            if own is None:
                own = self.own_values = self.m_const + self.nu[self.m_nu_contact] * self.m_nu
                own.setflags(write=False)
            return own
        if isinstance(nu, float):   # one common nu (the friction search): m_nu is 0 on frictionless rows
            return self.m_const + nu * self.m_nu
        return self.m_const + nu[self.m_nu_contact] * self.m_nu

    def cone_matrix(self, nu: NDArray[np.float64] | float | None = None) -> NDArray[np.float64]:
        """Dense ``M`` (n_rows, n)."""
        out = np.zeros((self.n_rows, self.n))
        np.add.at(out, (self.m_rows, self.m_cols), self.cone_values(nu))
        return out

    def world_forces(self, x: NDArray[np.float64]) -> NDArray[np.float64]:
        """World-frame contact forces (m, d) from local variables ``x``."""
        if self.structure.plain:
            d = self.dim
            forces: NDArray[np.float64] = (self.directions * x[:, None]).reshape(self.m, d, d).sum(axis=1)
            return forces
        out = np.zeros((self.m, self.dim))
        np.add.at(out, self.contact_of, self.directions * x[:, None])
        return out

    def torsion_moments(self, x: NDArray[np.float64]) -> NDArray[np.float64]:
        """Torsional moments about the inward normal (m,), zero for contacts without torsion."""
        out = np.zeros(self.m)
        sel = self.structure.torsion_var
        out[self.contact_of[sel]] = x[sel]
        return out

    def scale_wrench(self, w: NDArray[np.float64]) -> NDArray[np.float64]:
        """An SI wrench in the scaled basis (torque part divided by ``length``)."""
        half = 3 if self.basis.shape[0] == 6 else 2
        out = np.array(w, dtype=float)
        out[half:] /= self.length
        return out

    def unscale_wrench(self, c: NDArray[np.float64]) -> NDArray[np.float64]:
        """Map a dual wrench direction from the scaled basis to SI units, unit norm."""
        d = self.basis.shape[0]
        half = 3 if d == 6 else 2
        out = np.array(c, dtype=float)
        out[half:] /= self.length
        unit: NDArray[np.float64] = out / np.sqrt(out @ out)
        return unit


def build_layout(grasp: Grasp, cones: ConeSpec = "exact", *, common_friction: bool = False) -> Layout:
    """Build the :class:`Layout` of ``grasp`` (cached on the grasp, which is immutable).

    Parameters
    ----------
    grasp : Grasp
    cones : "exact", ("inner", k) or ("outer", k)
    common_friction : bool
        For friction searches: every frictional contact keeps its tangential
        variables (even with ``mu = 0``), so ``nu`` can be varied.

    Two threads building the same layout at once both build it and one
    result stays cached: equal values, so harmless.
    """
    spec = parse_cones(cones)
    cache = grasp.layout_cache
    lay = cache.get((spec, common_friction))
    if lay is None:
        other = cache.get((spec, not common_friction))
        if other is not None and other.key[1] == contact_kinds(grasp, common_friction):
            lay = other   # every frictional contact has mu > 0: both layouts are the same
        else:
            lay = _build_layout(grasp, spec, common_friction)
        cache[(spec, common_friction)] = lay
    return lay


def contact_kinds(grasp: Grasp, common_friction: bool) -> tuple[int, ...]:
    """The effective :class:`~graspopt.cones.Kind` of every contact."""
    d, mu = grasp.dim, grasp.mu
    if grasp.uniform_model is not None and (common_friction or np.minimum.reduce(mu) > 0):  # the common case
        return (MODELS[grasp.uniform_model].kind(d, True),) * grasp.m
    return tuple(MODELS[model].kind(d, common_friction or u > 0) for model, u in zip(grasp.models, mu))


def _levi_civita() -> NDArray[np.float64]:
    """``E`` (3, 9) with ``(r @ E).reshape(3, 3)`` the skew matrix ``[r]x`` (``[r]x v = r x v``)."""
    eps = np.zeros((3, 3, 3))
    for i, j, k in ((0, 1, 2), (1, 2, 0), (2, 0, 1)):
        eps[i, j, k], eps[i, k, j] = 1.0, -1.0
    return np.ascontiguousarray(eps.transpose(1, 0, 2)).reshape(3, 9)


_LEVI_CIVITA = _levi_civita()


def _torque_length(grasp: Grasp, r: NDArray[np.float64]) -> float:
    length = float(np.sqrt(np.maximum.reduce(np.add.reduce(r * r, axis=1))))
    return length if length > 1e-12 * max(1.0, grasp.extent) else 1.0


def _frame_columns(grasp: Grasp, r: NDArray[np.float64], length: float) -> NDArray[np.float64]:
    """``(D, m*d)``: column ``c*d + j`` is the scaled wrench of a unit force along frame column ``j`` of contact ``c``."""
    m, d = r.shape
    frames = grasp.frames()  # (m, d, d) columns: inward normal, tangents
    rl = r / length
    if d == 3:
        # rows 3..5: (r_i / L) x R_i[:, j], as the skew matrix of r_i / L times R_i
        top = np.concatenate([frames, (rl @ _LEVI_CIVITA).reshape(m, 3, 3) @ frames], axis=1)
    else:
        top = np.empty((m, 3, 2))
        top[:, :2] = frames
        top[:, 2] = rl[:, 0, None] * frames[:, 1] - rl[:, 1, None] * frames[:, 0]
    cols: NDArray[np.float64] = top.transpose(1, 0, 2).reshape(3 * (d - 1), m * d)
    return cols


def _basis(grasp: Grasp, st: Structure, length: float, r: NDArray[np.float64]) -> tuple[
        NDArray[np.float64], NDArray[np.float64], NDArray[np.float64] | None]:
    """Wrench basis (D, n), world directions (n, d) and axis scales (n,) or None."""
    d = grasp.dim
    cols = _frame_columns(grasp, r, length)
    if st.plain:
        basis = np.ascontiguousarray(cols)
    else:
        fv = st.force_var
        basis = np.zeros((cols.shape[0], st.n))
        basis[:, fv] = cols[:, st.dir_rows[fv]]
        tv = st.torsion_var
        if tv.any():
            basis[3:, tv] = -grasp.normals[st.contact_of[tv]].T / length
    axis_scale = None
    ratio = None if grasp.mu2 is grasp.mu else grasp.tangent_ratio   # the first test is the usual case
    if ratio is not None:   # elliptic contacts: variable f_t2 * mu / mu2, so its column is (mu2 / mu) t2
        t2 = st.gather[:, Role.TANGENT2]
        has = t2 < st.n
        if has.any():
            axis_scale = np.ones(st.n)
            axis_scale[t2[has]] = ratio[has]
            basis *= axis_scale   # in place: the columns were built for this layout
    return basis, (basis[:d].T if st.plain else np.ascontiguousarray(basis[:d].T)), axis_scale


def _friction(grasp: Grasp, st: Structure) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """``(nu, mu)`` per contact as used by the cone rows."""
    mu = grasp.mu
    if st.all_frictional and np.minimum.reduce(mu) > 0:
        return 1.0 / mu, mu
    nu = np.zeros(grasp.m)
    fr = st.frictional
    mu_f = mu[fr]
    with np.errstate(divide="ignore"):  # common-friction layouts keep mu = 0 contacts: nu = inf until overridden
        nu[fr] = np.where(mu_f > 0, 1.0 / np.where(mu_f > 0, mu_f, 1.0), np.inf)
    mu_used = np.full(grasp.m, np.inf)
    mu_used[fr] = mu_f
    return nu, mu_used


def _build_layout(grasp: Grasp, spec: tuple[str, int], common_friction: bool) -> Layout:
    m, d = grasp.m, grasp.dim
    kinds_t = contact_kinds(grasp, common_friction)
    st = get_structure(d, kinds_t, spec)
    r = grasp.points - grasp.reference
    length = _torque_length(grasp, r)
    basis, directions, axis_scale = _basis(grasp, st, length, r)
    nu, mu_used = _friction(grasp, st)
    if st.has_gamma:
        gamma = np.where(grasp.torsion > 0, grasp.torsion, 1.0)
        m_const = st.const_base + st.gamma_coef / gamma[st.m_contact]
    else:
        gamma = _ONES.get_or_build(m, lambda: np.ones(m))
        m_const = st.const_base
    return Layout(key=(d, kinds_t, spec), m=m, dim=d, structure=st, basis=basis, length=length,
                  directions=directions, m_const=m_const, nu=nu, mu=mu_used, gamma=gamma, cone_spec=spec,
                  axis_scale=axis_scale)


__all__ = ["Kind", "Layout", "build_layout", "contact_kinds"]
