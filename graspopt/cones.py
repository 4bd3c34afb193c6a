"""Contact force variables, their cones (exact or polyhedral) and the wrench basis.

Every analysis works on the *local* force coordinates of the contacts,
stacked contact by contact: ``f_n`` (normal, pushing), then ``f_t1, f_t2``
(tangential, in the frame of :meth:`graspopt.Grasp.frames`) for frictional
contacts, then ``tau_n`` (torsional moment about the inward normal) for soft
fingers.  :class:`Layout` holds

* ``basis``: the wrench basis ``W`` with ``W @ x`` the object wrench
  (torque rows about ``grasp.reference``, divided by ``length`` for
  conditioning -- see :attr:`Layout.length`);
* the cone rows ``M(nu) = M0 + nu * M1`` with ``nu = 1/mu``: the contact
  forces are admissible iff ``M x`` lies in the product cone ``cones``.
  ``M`` is built so that ``M @ a = h`` where ``a`` picks the normal
  components; ``M (x - s a) in K`` then reads "every contact force is at
  least ``s`` inside its cone" (:func:`cone_margins`).

Exact cones are second-order cones (``("soc", 3)`` point, ``("soc", 4)``
soft).  Planar friction cones are exactly two half-planes.  The polyhedral
pyramids with ``k`` edges:

* ``("inner", k)``: the edges lie on the exact cone surface (the k-gon is
  inscribed in the friction circle) -- a subset of the exact cone, so it
  misses some force-closure grasps;
* ``("outer", k)``: the k-gon circumscribes the friction circle -- a
  superset, so it accepts some grasps that are not force closure.

For soft fingers the polyhedral cross-section of the unit ball in
``(f_t/mu, tau/torsion)`` space has ``k`` facets with Fibonacci-sphere
normals (``k >= 6``), scaled to be inscribed (inner) or circumscribed
(outer).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Hashable, Tuple, Union, cast

import numpy as np
from numpy.typing import NDArray
from scipy.linalg.lapack import dgesdd as _dgesdd

from ._caches import BoundedCache, lru
from .errors import GraspInputError
from .grasp import Grasp

if TYPE_CHECKING:
    from .analysis.common import RankInfo

ConeSpec = Union[str, Tuple[str, int]]
# a row block of a layout: (contact kind, contacts, first row, rows per contact, cone kind)
Block = Tuple[int, NDArray[np.int64], int, int, str]
_Entry = Tuple[int, int, float, int]   # one template entry: (row, column, coefficient, scale)

# effective contact kinds
FRICTIONLESS, TORSION_ONLY, PLANAR_POINT, POINT, SOFT = range(5)
_ROLES = {FRICTIONLESS: (0,), TORSION_ONLY: (0, 3), PLANAR_POINT: (0, 1), POINT: (0, 1, 2), SOFT: (0, 1, 2, 3)}
# scale of a template entry: 0 constant, 1 times nu (= 1/mu), 2 times 1/torsion
_CONST, _NU, _GAMMA = 0, 1, 2


def parse_cones(cones: ConeSpec) -> tuple[str, int]:
    """Validate ``cones=`` ("exact", ("inner", k) or ("outer", k))."""
    if cones == ("exact", 0):
        return ("exact", 0)
    if isinstance(cones, str):
        if cones != "exact":
            raise GraspInputError(f"cones: unknown value {cones!r}; use 'exact', ('inner', k) or ('outer', k)")
        return ("exact", 0)
    try:
        kind, k = cones
        k_int = int(k)
    except (TypeError, ValueError):
        raise GraspInputError(f"cones: expected 'exact' or (kind, k), got {cones!r}") from None
    if kind not in ("inner", "outer") or k_int != k or k_int < 3:
        raise GraspInputError(f"cones: expected ('inner'|'outer', k >= 3), got {cones!r}")
    return (str(kind), k_int)


def _fibonacci(k: int) -> NDArray[np.float64]:
    i = np.arange(k) + 0.5
    z = 1.0 - 2.0 * i / k
    r = np.sqrt(1.0 - z * z)
    phi = np.pi * (3.0 - np.sqrt(5.0)) * i
    return np.stack([r * np.cos(phi), r * np.sin(phi), z], axis=1)


@lru("soft-finger polytopes", 64)
def _soft_polytope(k: int) -> tuple[NDArray[np.float64], float, NDArray[np.float64]]:
    """Facet normals, inscribed offset and unit-offset vertices of the soft polytope."""
    from scipy.spatial import HalfspaceIntersection

    if k < 6:
        raise GraspInputError(f"cones: soft contacts need k >= 6 facets, got {k}")
    normals = _fibonacci(k)
    hs = np.hstack([normals, -np.ones((k, 1))])
    verts = HalfspaceIntersection(hs, np.zeros(3)).intersections
    radius = float(np.linalg.norm(verts, axis=1).max())
    return normals, 1.0 / radius, verts


@lru("cone templates", 64)
def _template(kind: int, cone: tuple[str, int]) -> tuple[str, int, NDArray[np.int64], NDArray[np.int64],
                                                          NDArray[np.float64], NDArray[np.int64]]:
    """(cone kind, rows, row, col, coeff, scale) of one contact's cone block."""
    name, k = cone
    if kind == FRICTIONLESS:
        ent = [(0, 0, 1.0, _CONST)]
        return ("nonneg", 1, *_arrays(ent))
    if kind in (TORSION_ONLY, PLANAR_POINT):
        sc = _GAMMA if kind == TORSION_ONLY else _NU
        ent = [(0, 0, 1.0, _CONST), (0, 1, -1.0, sc), (1, 0, 1.0, _CONST), (1, 1, 1.0, sc)]
        return ("nonneg", 2, *_arrays(ent))
    if name == "exact":
        ent = [(0, 0, 1.0, _CONST), (1, 1, 1.0, _NU), (2, 2, 1.0, _NU)]
        if kind == SOFT:
            ent.append((3, 3, 1.0, _GAMMA))
        return ("soc", len(_ROLES[kind]), *_arrays(ent))
    if kind == POINT:
        theta = 2 * np.pi * (np.arange(k) + 0.5) / k
        c = np.cos(np.pi / k) if name == "inner" else 1.0
        ent = []
        for j, t in enumerate(theta):
            ent += [(j, 0, c, _CONST), (j, 1, -np.cos(t), _NU), (j, 2, -np.sin(t), _NU)]
        return ("nonneg", k, *_arrays(ent))
    normals, r_in, _ = _soft_polytope(k)
    c = r_in if name == "inner" else 1.0
    ent = []
    for j, u in enumerate(normals):
        ent += [(j, 0, c, _CONST), (j, 1, -u[0], _NU), (j, 2, -u[1], _NU), (j, 3, -u[2], _GAMMA)]
    return ("nonneg", k, *_arrays(ent))


def _arrays(ent: list[_Entry]) -> tuple[NDArray[np.int64], NDArray[np.int64], NDArray[np.float64], NDArray[np.int64]]:
    r, c, v, s = zip(*ent)
    return (np.array(r), np.array(c), np.array(v, dtype=float), np.array(s))


@dataclass(eq=False, slots=True)
class Layout:
    """Local variables, wrench basis and cone rows of one grasp (see module docstring).

    Attributes
    ----------
    key : tuple
        Structure key: equal keys give identical sparsity patterns.
    kinds, offset, nvar : ndarray (m,)
        Effective contact kind, first variable index and variable count.
    normal_idx : ndarray (m,)
        Index of each contact's normal force ``f_n`` in ``x``.
    contact_of, role : ndarray (n,)
        Contact index and role (0 normal, 1/2 tangent, 3 torsion) per variable.
    basis : ndarray (D, n)
        Wrench basis, torque rows divided by ``length``.
    length : float
        Torque scale (metres): the largest contact distance from the reference.
    directions : ndarray (n, d)
        World force direction of each variable (zero for torsion).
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
        Friction coefficient per contact used (``inf`` where ``nu == 0``).
    gamma : ndarray (m,)
        Torsional length per contact (1 where unused).
    cone_spec : tuple
        The parsed ``cones=`` value.
    """

    key: tuple[int, tuple[int, ...], tuple[str, int]]
    m: int
    dim: int
    structure: "_Structure"
    basis: NDArray[np.float64]
    length: float
    directions: NDArray[np.float64]
    m_const: NDArray[np.float64]
    nu: NDArray[np.float64]
    mu: NDArray[np.float64]
    gamma: NDArray[np.float64]
    cone_spec: tuple[str, int]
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
        """Torsional moments about the inward normal (m,), zero for non-soft contacts."""
        out = np.zeros(self.m)
        sel = self.role == 3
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


@dataclass(frozen=True, eq=False)
class _Structure:
    """The part of a layout that depends only on (dim, kinds, cones): cached."""

    kinds: NDArray[np.int64]
    nvar: NDArray[np.int64]
    offset: NDArray[np.int64]
    n: int
    contact_of: NDArray[np.int64]
    role: NDArray[np.int64]
    force_var: NDArray[np.bool_]
    torsion_var: NDArray[np.bool_]
    m_rows: NDArray[np.int64]
    m_cols: NDArray[np.int64]
    m_val: NDArray[np.float64]
    m_scale: NDArray[np.int64]
    m_contact: NDArray[np.int64]
    m_nu: NDArray[np.float64]
    n_rows: int
    row_contact: NDArray[np.int64]
    normal_entry: NDArray[np.bool_]
    cones: tuple[tuple[str, int], ...]
    blocks: tuple[Block, ...]
    frictional: NDArray[np.bool_]
    const_base: NDArray[np.float64]
    gamma_coef: NDArray[np.float64]
    has_gamma: bool
    h: NDArray[np.float64]
    gather: NDArray[np.int64]   # (m, 4): variable of (f_n, f_t1, f_t2, tau) per contact, n = absent
    dir_rows: NDArray[np.int64]  # (n,): row c*d + role of the stacked frame columns, m*d for torsion
    plain: bool                  # dir_rows == arange(n): every contact has all d force variables
    diagonal: bool               # M(nu) is diagonal (row i = variable i): exact point / soft cones only
    all_frictional: bool
    point_exact: bool            # every contact an exact 3-D point contact (x is (f_n, f_t1, f_t2) per contact)
    normal_rows: slice | NDArray[np.int64]   # index of the normal-force variables: a slice when evenly spaced
    cache: dict[Hashable, Any] = field(default_factory=dict)   # per-structure caches of the formulations


_STRUCTURES: BoundedCache["_Structure"] = BoundedCache("layout structures", 1024)
_ONES: BoundedCache[NDArray[np.float64]] = BoundedCache("unit torsion vectors", 256)


def _structure(d: int, kinds_t: tuple[int, ...], spec: tuple[str, int]) -> _Structure:
    key = (d, kinds_t, spec)
    st: _Structure | None = _STRUCTURES.get(key)
    if st is not None:
        return st
    kinds = np.array(kinds_t, dtype=np.int64)
    m = len(kinds)
    nvar = np.array([len(_ROLES[k]) for k in kinds_t])
    offset = np.concatenate([[0], np.cumsum(nvar)[:-1]]).astype(np.int64)
    n = int(nvar.sum())
    contact_of = np.repeat(np.arange(m), nvar)
    role = np.concatenate([_ROLES[k] for k in kinds_t]).astype(np.int64)
    present = [k for k in (FRICTIONLESS, TORSION_ONLY, PLANAR_POINT, POINT, SOFT) if (kinds == k).any()]
    temps = {k: _template(k, spec) for k in present}
    order = sorted(present, key=lambda k: temps[k][0] == "soc")
    rows, cols, vals, scales, contacts, blocks, cone_list = [], [], [], [], [], [], []
    row0 = 0
    for k in order:  # rows: nonneg blocks first, then soc blocks
        cone_kind, nr, tr, tc, tv, ts = temps[k]
        idx = np.flatnonzero(kinds == k)
        cnt = len(idx)
        rows.append((row0 + np.arange(cnt)[:, None] * nr + tr[None, :]).ravel())
        cols.append((offset[idx][:, None] + tc[None, :]).ravel())
        vals.append(np.tile(tv, cnt))
        scales.append(np.tile(ts, cnt))
        contacts.append(np.repeat(idx, len(tv)))
        blocks.append((k, idx, row0, nr, cone_kind))
        cone_list += [(cone_kind, nr)] * cnt
        row0 += cnt * nr
    m_rows, m_cols = np.concatenate(rows), np.concatenate(cols)
    m_val, m_scale = np.concatenate(vals), np.concatenate(scales)
    m_contact = np.concatenate(contacts)
    row_contact = np.zeros(row0, dtype=np.int64)
    row_contact[m_rows] = m_contact
    normal_entry = role[m_cols] == 0
    h = np.zeros(row0)
    h[m_rows[normal_entry]] = m_val[normal_entry]  # normal coefficients are constants: M a = h
    gamma_coef = np.where(m_scale == _GAMMA, m_val, 0.0)
    gather = np.full((m, 4), n, dtype=np.int64)   # index n reads an appended zero
    slot = np.where(role == 3, 3, role)
    gather[contact_of, slot] = np.arange(n)
    dir_rows = np.where(role < d, contact_of * d + np.minimum(role, d - 1), m * d)
    st = _Structure(kinds=kinds, nvar=nvar, offset=offset, n=n, contact_of=contact_of, role=role,
                    force_var=role < d, torsion_var=role == 3, m_rows=m_rows, m_cols=m_cols, m_val=m_val,
                    m_scale=m_scale, m_contact=m_contact, m_nu=np.where(m_scale == _NU, m_val, 0.0),
                    n_rows=row0, row_contact=row_contact, normal_entry=normal_entry,
                    cones=_merge(cone_list), blocks=tuple(blocks),
                    frictional=np.isin(kinds, (POINT, SOFT, PLANAR_POINT)),
                    const_base=np.where(m_scale == _CONST, m_val, 0.0), gamma_coef=gamma_coef,
                    has_gamma=bool(np.any(gamma_coef)), h=h, gather=gather, dir_rows=dir_rows,
                    plain=bool(n == m * d and np.array_equal(dir_rows, np.arange(n))),
                    diagonal=bool(row0 == n and np.array_equal(m_rows, np.arange(n))
                                  and np.array_equal(m_cols, np.arange(n))),
                    all_frictional=bool(np.isin(kinds, (POINT, SOFT, PLANAR_POINT)).all()),
                    point_exact=bool(d == 3 and (kinds == POINT).all() and spec[0] == "exact"),
                    normal_rows=(slice(0, n, int(nvar[0])) if (nvar == nvar[0]).all() else offset))
    return _STRUCTURES.put(key, st)


def _levi_civita() -> NDArray[np.float64]:
    """``E`` (3, 9) with ``(r @ E).reshape(3, 3)`` the skew matrix ``[r]x`` (``[r]x v = r x v``)."""
    eps = np.zeros((3, 3, 3))
    for i, j, k in ((0, 1, 2), (1, 2, 0), (2, 0, 1)):
        eps[i, j, k], eps[i, k, j] = 1.0, -1.0
    return np.ascontiguousarray(eps.transpose(1, 0, 2)).reshape(3, 9)


_LEVI_CIVITA = _levi_civita()


def build_layout(grasp: Grasp, cones: ConeSpec = "exact", *, common_friction: bool = False) -> Layout:
    """Build the :class:`Layout` of ``grasp`` (cached on the grasp, which is immutable).

    Parameters
    ----------
    grasp : Grasp
    cones : "exact", ("inner", k) or ("outer", k)
    common_friction : bool
        For friction searches: every point/soft contact keeps its tangential
        variables (even with ``mu = 0``), so ``nu`` can be varied.
    """
    spec = parse_cones(cones)
    cache = grasp.__dict__.get("_layouts")
    if cache is None:
        cache = {}
        object.__setattr__(grasp, "_layouts", cache)
    lay = cache.get((spec, common_friction))
    if lay is None:
        other = cache.get((spec, not common_friction))
        if other is not None and other.key[1] == _kinds(grasp, common_friction):
            lay = other   # every frictional contact has mu > 0: both layouts are the same
        else:
            lay = _build_layout(grasp, spec, common_friction)
        cache[(spec, common_friction)] = lay
    return lay


def _kinds(grasp: Grasp, common_friction: bool) -> tuple[int, ...]:
    d, mu = grasp.dim, grasp.mu
    if grasp.uniform_model is not None and (common_friction or np.minimum.reduce(mu) > 0):  # the common case
        model = grasp.uniform_model
        kind = (FRICTIONLESS if model == "frictionless" else PLANAR_POINT if d == 2
                else SOFT if model == "soft" else POINT)
        return (kind,) * grasp.m
    kinds: list[int] = []
    for model, u in zip(grasp.models, mu):
        fric = model != "frictionless" and (common_friction or u > 0)
        if d == 2:
            kinds.append(PLANAR_POINT if fric else FRICTIONLESS)
        elif model == "soft":
            kinds.append(SOFT if fric else TORSION_ONLY)
        else:
            kinds.append(POINT if fric else FRICTIONLESS)
    return tuple(kinds)


def _build_layout(grasp: Grasp, spec: tuple[str, int], common_friction: bool) -> Layout:
    m, d = grasp.m, grasp.dim
    mu = grasp.mu
    kinds_t = _kinds(grasp, common_friction)
    st = _structure(d, kinds_t, spec)
    n = st.n

    r = grasp.points - grasp.reference
    length = float(np.sqrt(np.maximum.reduce(np.add.reduce(r * r, axis=1))))
    if not length > 1e-12 * max(1.0, grasp.extent):
        length = 1.0
    # per contact [I; [r_i / L]x] R_i: the wrench of a unit force along each frame column
    D = 6 if d == 3 else 3
    frames = grasp.frames()  # (m, d, d) columns: inward normal, tangents
    rl = r / length
    if d == 3:
        # rows 3..5: (r_i / L) x R_i[:, j], as the skew matrix of r_i / L times R_i
        top = np.concatenate([frames, (rl @ _LEVI_CIVITA).reshape(m, 3, 3) @ frames], axis=1)
    else:
        top = np.empty((m, 3, 2))
        top[:, :2] = frames
        top[:, 2] = rl[:, 0, None] * frames[:, 1] - rl[:, 1, None] * frames[:, 0]
    cols = top.transpose(1, 0, 2).reshape(D, m * d)   # column c*d + j: contact c, frame column j
    if st.plain:
        basis = np.ascontiguousarray(cols)
        directions = basis[:d].T
    else:
        fv = st.force_var
        basis = np.zeros((D, n))
        basis[:, fv] = cols[:, st.dir_rows[fv]]
        tv = st.torsion_var
        if tv.any():
            basis[3:, tv] = -grasp.normals[st.contact_of[tv]].T / length
        directions = np.ascontiguousarray(basis[:d].T)

    if st.all_frictional and np.minimum.reduce(mu) > 0:
        nu = 1.0 / mu
        mu_used = mu
    else:
        nu = np.zeros(m)
        fr = st.frictional
        mu_f = mu[fr]
        with np.errstate(divide="ignore"):  # common-friction layouts keep mu = 0 contacts: nu = inf until overridden
            nu[fr] = np.where(mu_f > 0, 1.0 / np.where(mu_f > 0, mu_f, 1.0), np.inf)
        mu_used = np.full(m, np.inf)
        mu_used[fr] = mu_f
    if st.has_gamma:
        gamma = np.where(grasp.torsion > 0, grasp.torsion, 1.0)
        m_const = st.const_base + st.gamma_coef / gamma[st.m_contact]
    else:
        gamma = _ONES.get_or_build(m, lambda: np.ones(m))
        m_const = st.const_base
    return Layout(key=(d, kinds_t, spec), m=m, dim=d, structure=st, basis=basis, length=length,
                  directions=directions, m_const=m_const, nu=nu, mu=mu_used, gamma=gamma, cone_spec=spec)


def _merge(cone_list: list[tuple[str, int]]) -> tuple[tuple[str, int], ...]:
    """Merge consecutive nonneg blocks into one (fewer cone objects for the solvers)."""
    out: list[tuple[str, int]] = []
    for kind, dim in cone_list:
        if kind == "nonneg" and out and out[-1][0] == "nonneg":
            out[-1] = ("nonneg", out[-1][1] + dim)
        else:
            out.append((kind, dim))
    return tuple(out)


def cone_margins(layout: Layout, x: NDArray[np.float64],
                 nu: NDArray[np.float64] | float | None = None) -> NDArray[np.float64]:
    """Per-contact margin of local forces ``x`` inside the cones, shape (m,).

    For an exact point contact this is ``f_n - ||f_t|| / mu``; in general the
    largest ``s`` with ``M (x_i - s e_n) in K_i``.  Positive means strictly
    inside, in units of force.  Computed in numpy, independent of any solver.
    """
    mvals = layout.cone_values(nu)
    st = layout.structure
    if st.diagonal and len(st.blocks) == 1:   # one kind of exact point / soft cone: y = M x elementwise
        yb = (mvals * x).reshape(layout.m, -1)
        margins: NDArray[np.float64] = yb[:, 0] - np.sqrt((yb[:, 1:] ** 2).sum(axis=1))
        return margins
    y = np.zeros(layout.n_rows)
    np.add.at(y, layout.m_rows, mvals * x[layout.m_cols])
    out = np.empty(layout.m)
    for _, idx, row0, nr, cone_kind in layout.blocks:
        yb = y[row0:row0 + len(idx) * nr].reshape(len(idx), nr)
        if cone_kind == "soc":
            out[idx] = yb[:, 0] - np.linalg.norm(yb[:, 1:], axis=1)
        else:
            hb = layout.h[row0:row0 + len(idx) * nr].reshape(len(idx), nr)
            out[idx] = (yb / hb).min(axis=1)
    return out


def margin_roots(layout: Layout, x: NDArray[np.float64]) -> NDArray[np.float64]:
    """Per contact, the largest ``nu`` at which ``x`` stays in the cone.

    ``inf`` when ``x`` is inside for every ``nu >= 0``; ``-inf`` when it is
    outside even at ``nu = 0`` (infinite friction).

    ``M(nu) x`` is affine in ``nu`` row by row (``y = y0 + nu y1``); for a
    second-order block the head has no ``nu`` part.  Used by the friction
    search: a witness ``x`` with all normal forces positive shows force
    closure (given full rank) for every ``nu`` below this root.
    """
    st = layout.structure
    if st.point_exact:   # f_n >= nu ||f_t||
        f = x.reshape(layout.m, 3)
        fn, ft = f[:, 0], np.hypot(f[:, 1], f[:, 2])
        if np.minimum.reduce(fn) >= 0 and np.minimum.reduce(ft) > 0:   # the usual case: every root finite
            return fn / ft
        pos = ft > 0
        return np.where(fn >= 0, np.where(pos, fn / np.where(pos, ft, 1.0), np.inf), -np.inf)
    if st.diagonal:   # exact point / soft cones: row i of M is variable i
        y0, y1 = layout.m_const * x, st.m_nu * x
    else:
        y0 = np.zeros(layout.n_rows)
        y1 = np.zeros(layout.n_rows)
        np.add.at(y0, layout.m_rows, layout.m_const * x[layout.m_cols])
        np.add.at(y1, layout.m_rows, layout.m_nu * x[layout.m_cols])
    out = np.full(layout.m, np.inf)
    for _, idx, row0, nr, cone_kind in layout.blocks:
        sl = slice(row0, row0 + len(idx) * nr)
        a0 = y0[sl].reshape(len(idx), nr)
        a1 = y1[sl].reshape(len(idx), nr)
        if cone_kind == "soc":
            head = a0[:, 0]
            b, a = a0[:, 1:], a1[:, 1:]
            aa = (a * a).sum(axis=1)
            ab = (a * b).sum(axis=1)
            bb = (b * b).sum(axis=1)
            disc = ab * ab - aa * (bb - head * head)
            with np.errstate(divide="ignore", invalid="ignore"):
                root = (-ab + np.sqrt(np.maximum(disc, 0.0))) / aa
            ok = (head >= 0) & (head * head >= bb)   # inside at nu = 0
            out[idx] = np.where(ok, np.where(aa > 0, root, np.inf), -np.inf)
        else:
            with np.errstate(divide="ignore", invalid="ignore"):
                r = np.where(a1 < 0, -a0 / a1, np.inf)
            r = np.where(a0 < 0, -np.inf, r)
            out[idx] = r.min(axis=1)
    return out


def dual_margins(layout: Layout, c: NDArray[np.float64], nu: NDArray[np.float64] | None = None) -> NDArray[np.float64]:
    """How far ``g_i = W_i' c`` lies inside each contact's dual cone, shape (m,).

    ``g_i`` in the dual cone means ``c . w >= 0`` for every wrench ``w`` contact
    ``i`` can apply.  Returned per contact: the minimum of ``g_i . e`` over
    the cone's unit-normal-force extreme rays ``e`` (>= 0 means inside).
    For exact cones this is ``g_n - ||(mu g_t, torsion g_tau)||``; with
    ``mu = inf`` any tangential component counts as outside.
    """
    st = layout.structure
    name, k = layout.cone_spec
    if nu is None and name == "exact" and st.plain and st.all_frictional and layout.dim == 3:
        # point contacts with their own finite mu (the common case): g_n - mu ||g_t||
        g = (c @ layout.basis).reshape(layout.m, 3)
        return g[:, 0] - layout.mu * np.hypot(g[:, 1], g[:, 2])
    nu = layout.nu if nu is None else nu
    g = layout.basis.T @ c
    if name == "exact" and np.all(nu[st.frictional] > 0):  # finite friction everywhere
        # one formula for every exact model: g_n - ||(mu g_t1, mu g_t2, torsion g_tau)||
        ge = np.append(g, 0.0)[layout.structure.gather]            # (m, 4)
        fr = layout.structure.frictional
        mu = np.where(fr, layout.mu, 0.0) if nu is layout.nu else np.where(fr, 1.0 / np.where(fr, nu, 1.0), 0.0)
        ge[:, 1:3] *= mu[:, None]
        ge[:, 3] *= layout.gamma
        margins: NDArray[np.float64] = ge[:, 0] - np.sqrt((ge[:, 1:] ** 2).sum(axis=1))
        return margins
    out = np.empty(layout.m)
    with np.errstate(divide="ignore"):
        mu = np.where(nu > 0, 1.0 / np.where(nu > 0, nu, 1.0), np.inf)
    for kind, idx, *_ in layout.blocks:
        off = layout.offset[idx]
        g0 = g[off]
        if kind == FRICTIONLESS:
            out[idx] = g0
            continue
        if kind == TORSION_ONLY:
            out[idx] = g0 - layout.gamma[idx] * np.abs(g[off + 1])
            continue
        mui = mu[idx][:, None]
        nt = 1 if kind == PLANAR_POINT else 2
        gt = g[off[:, None] + 1 + np.arange(nt)[None, :]]
        if kind == SOFT:
            gtau = g[off + 3] * layout.gamma[idx]
        if name == "exact" or kind == PLANAR_POINT:
            sgt = _scaled_tangent(mui, gt)
            tang = np.linalg.norm(sgt, axis=1)
            if kind == SOFT:
                tang = np.hypot(tang, gtau)
            out[idx] = g0 - tang
        else:
            if kind == POINT:
                theta = 2 * np.pi * np.arange(k) / k
                rad = 1.0 if name == "inner" else 1.0 / np.cos(np.pi / k)
                rays = rad * np.stack([np.cos(theta), np.sin(theta)], axis=1)  # (k, 2)
                val = _scaled_tangent(mui, gt) @ rays.T
                out[idx] = g0 + val.min(axis=1)
            else:
                _, r_in, verts = _soft_polytope(k)
                v = verts * (r_in if name == "inner" else 1.0)
                sgt = _scaled_tangent(mui, gt)
                val = sgt @ v[:, :2].T + gtau[:, None] * v[None, :, 2]
                out[idx] = g0 + val.min(axis=1)
    return out


_INF_FRICTION_TOL = 1e-9
DUAL_ZERO_RTOL = 1e-12


def _scaled_tangent(mu: NDArray[np.float64], gt: NDArray[np.float64]) -> NDArray[np.float64]:
    """``mu * g_t``; with ``mu = inf`` a tangential part below 1e-9 counts as zero."""
    finite = np.isfinite(mu)
    safe = np.where(finite, mu, 0.0)
    out = safe * gt
    return np.where(finite, out, np.where(np.abs(gt) <= _INF_FRICTION_TOL, 0.0, np.inf))


def dual_roots(layout: Layout, c: NDArray[np.float64] | None, g: NDArray[np.float64] | None = None, *,
               clean: bool = True) -> NDArray[np.float64]:
    """Per contact, the smallest ``nu`` from which ``W_i' c`` lies in the dual cone.

    The dual cone grows with ``nu = 1/mu`` (less friction, fewer wrenches), so a
    separating wrench ``c`` valid at ``nu`` stays valid for every larger
    ``nu``.  ``max`` over contacts of this root is the exact smallest ``nu``
    at which ``c`` certifies "not force closure".  ``inf`` when ``c`` is not
    a certificate for any ``nu``.  ``g = W' c`` may be passed when known, and
    ``clean=False`` when its idle contacts are exactly zero already.
    """
    if g is None:
        g = cast("NDArray[np.float64]", c) @ layout.basis
    if clean:
        # a contact the certificate does not involve has g_i = 0; clear solver noise there
        idle = _idle_contacts(layout, g, DUAL_ZERO_RTOL)
        if idle.any():
            g = np.where(idle[layout.contact_of], 0.0, g)
    name, k = layout.cone_spec
    st = layout.structure
    if name == "exact" and st.diagonal and len(st.blocks) == 1 and st.blocks[0][4] == "soc":
        # one kind of exact point / soft contact: g0 >= ||(g_t / nu, gtau)||, i.e. nu >= |g_t| / sqrt(head2)
        ge = g.reshape(layout.m, -1)
        g0, tn = ge[:, 0], np.hypot(ge[:, 1], ge[:, 2])
        if ge.shape[1] == 3 and np.minimum.reduce(g0) > 0:   # point contacts, the usual case
            return tn / g0
        head2 = g0 * g0 - (ge[:, 3] * layout.gamma) ** 2 if ge.shape[1] == 4 else g0 * g0
        inside = (g0 > 0) & (head2 > 0)
        return np.where(inside, tn / np.sqrt(np.where(inside, head2, 1.0)),
                        np.where((tn == 0) & (g0 >= 0) & (head2 >= 0), 0.0, np.inf))
    out = np.zeros(layout.m)
    for kind, idx, *_ in layout.blocks:
        off = layout.offset[idx]
        g0 = g[off]
        if kind == FRICTIONLESS:
            out[idx] = np.where(g0 >= 0, 0.0, np.inf)
            continue
        if kind == TORSION_ONLY:
            out[idx] = np.where(g0 >= layout.gamma[idx] * np.abs(g[off + 1]), 0.0, np.inf)
            continue
        nt = 1 if kind == PLANAR_POINT else 2
        gt = g[off[:, None] + 1 + np.arange(nt)[None, :]]
        gtau = g[off + 3] * layout.gamma[idx] if kind == SOFT else np.zeros(len(idx))
        if name == "exact" or kind == PLANAR_POINT:
            # g0 >= ||(g_t / nu, gtau)||  <=>  nu >= ||g_t|| / sqrt(g0^2 - gtau^2)
            head2 = g0 * g0 - gtau * gtau
            tn = np.linalg.norm(gt, axis=1)
            with np.errstate(divide="ignore", invalid="ignore"):
                r = tn / np.sqrt(head2)
            r = np.where(tn == 0, 0.0, r)
            out[idx] = np.where((g0 >= 0) & (head2 >= 0), np.where(head2 > 0, r, np.where(tn == 0, 0.0, np.inf)),
                                np.inf)
            continue
        # polyhedral: g0 + gtau v3_j + (1/nu) g_t . v12_j >= 0 for every extreme ray j
        if kind == POINT:
            theta = 2 * np.pi * np.arange(k) / k
            rad = 1.0 if name == "inner" else 1.0 / np.cos(np.pi / k)
            v12 = rad * np.stack([np.cos(theta), np.sin(theta)], axis=1)
            v3 = np.zeros(k)
        else:
            _, r_in, verts = _soft_polytope(k)
            v = verts * (r_in if name == "inner" else 1.0)
            v12, v3 = v[:, :2], v[:, 2]
        const = g0[:, None] + gtau[:, None] * v3[None, :]
        lin = gt @ v12.T
        with np.errstate(divide="ignore", invalid="ignore"):
            r = np.where(lin >= 0, np.where(const >= 0, 0.0, np.inf),
                         np.where(const > 0, -lin / const, np.inf))
        out[idx] = r.max(axis=1)
    return out


def _contact_abs_max(layout: Layout, g: NDArray[np.float64]) -> NDArray[np.float64]:
    """``max_j |g_j|`` over each contact's variables, shape (m,)."""
    st = layout.structure
    if isinstance(st.normal_rows, slice):   # every contact has the same number of variables
        amax: NDArray[np.float64] = np.maximum.reduce(np.abs(g).reshape(layout.m, -1), axis=1)
        return amax
    per = np.zeros(layout.m)
    np.maximum.at(per, layout.contact_of, np.abs(g))
    return per


def purify_certificate(layout: Layout, c: NDArray[np.float64], rtol: float = 1e-6) -> NDArray[np.float64]:
    """Make the contacts a separating wrench barely touches exactly idle.

    An interior-point dual leaves ``W_i' c`` at noise level (not zero) for
    contacts that play no part in the separation, and the noise decides
    :func:`dual_roots`.  Projecting ``c`` onto the orthogonal complement of
    those contacts' wrench columns zeroes them exactly; the result is judged
    by :func:`dual_roots` on its own, so nothing is assumed.
    """
    return certificate_root(layout, c, rtol)[1]


def certificate_root_estimate(layout: Layout, g: NDArray[np.float64], rtol: float = 1e-6) -> tuple[float, bool]:
    """:func:`certificate_root` judged from ``g = W' c`` alone (any positive scale of ``c``).

    Returns ``(root, exact)``.  ``exact`` is False when some contact is idle
    (see :func:`certificate_root`): the certificate then needs purifying, and
    ``root`` is only the estimate with the idle contacts counted as 0, for
    deciding whether purifying is worth it.
    """
    if layout.structure.point_exact:   # the friction search's usual case, in a few numpy calls
        ge = g.reshape(layout.m, 3)
        per = np.maximum.reduce(np.abs(ge), axis=1)
        if np.minimum.reduce(per) > rtol * max(float(np.maximum.reduce(per)), 1e-300):   # no idle contact
            return _point_certificate_root(ge), True
    idle = _idle_contacts(layout, g, rtol)
    exact = not idle.any()
    if not exact:
        g = np.where(idle[layout.contact_of], 0.0, g)
    return float(np.maximum.reduce(dual_roots(layout, None, g, clean=False))), exact


def _point_certificate_root(ge: NDArray[np.float64]) -> float:
    """``max`` of :func:`dual_roots`' point-contact root ``|g_t| / g0`` over the rows of ``ge`` (k, 3).

    For contacts that are not idle (no all-zero row): a row with ``g0 <= 0``
    is in no dual cone, whatever ``nu``, so the root is ``inf``.
    """
    g0 = ge[:, 0]
    if np.minimum.reduce(g0) > 0:
        return float(np.maximum.reduce(np.hypot(ge[:, 1], ge[:, 2]) / g0))
    return np.inf


def _idle_contacts(layout: Layout, g: NDArray[np.float64], rtol: float) -> NDArray[np.bool_]:
    """Contacts whose part of ``g = W' c`` is below ``rtol`` of the largest (max-abs per contact)."""
    per = _contact_abs_max(layout, g)
    return per <= rtol * max(float(np.maximum.reduce(per)), 1e-300)


def certificate_root(layout: Layout, c: NDArray[np.float64], rtol: float = 1e-6,
                     idle: NDArray[np.bool_] | None = None) -> tuple[float, NDArray[np.float64]]:
    """``(max(dual_roots(layout, c')), c')`` for the purified certificate ``c'`` (:func:`purify_certificate`).

    ``idle`` (m,) adds contacts to project off, whatever their part of ``W' c``
    (the friction search passes those that complementary slackness makes idle).
    """
    g = c @ layout.basis
    if idle is None:
        idle = _idle_contacts(layout, g, rtol)
    else:
        idle = idle | _idle_contacts(layout, g, rtol)
    if idle.any() and not idle.all():
        # project c onto the orthogonal complement of the idle contacts' wrench columns
        U, sv, _, info = _dgesdd(layout.basis[:, idle[layout.contact_of]], full_matrices=0)
        if info != 0:
            U, sv, _ = np.linalg.svd(layout.basis[:, idle[layout.contact_of]], full_matrices=False)
        U = U[:, sv > 1e-12 * max(float(sv[0]), 1e-300)]
        out = c - U @ (c @ U)
        norm = float(np.sqrt(out @ out))
        if norm > 1e-12:
            c = out / norm
            g = c @ layout.basis
            if layout.structure.point_exact:   # the idle contacts (zero up to rounding now) have root 0
                return _point_certificate_root(g.reshape(layout.m, 3)[~idle]), c
            g[idle[layout.contact_of]] = 0.0   # zero up to rounding after the projection
            return float(dual_roots(layout, c, g, clean=False).max()), c
        return float(dual_roots(layout, c, g).max()), c
    # no contact is below rtol (> DUAL_ZERO_RTOL) of the largest: dual_roots' cleanup would be a no-op
    return float(np.maximum.reduce(dual_roots(layout, c, g, clean=False))), c