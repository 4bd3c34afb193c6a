"""The part of a layout that depends only on ``(dim, kinds, cones)``: variables, roles and cone-row pattern."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Hashable, Tuple

import numpy as np
from numpy.typing import NDArray

from .._caches import BoundedCache, lru
from .models import FRICTIONAL_KINDS, KINDS, Kind, Role
from .polytopes import Scale, Template

# a row block of a layout: (contact kind, contacts, first row, rows per contact, cone kind)
Block = Tuple[int, NDArray[np.int64], int, int, str]


@dataclass(frozen=True, eq=False)
class Structure:
    """Variables and the pattern of ``M(nu)`` for one ``(dim, kinds, cones)``: shared by every such grasp."""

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
    has_torsion: bool           # some contact has a torsional moment variable
    h: NDArray[np.float64]
    gather: NDArray[np.int64]   # (m, 4): variable of (f_n, f_t1, f_t2, tau) per contact, n = absent
    dir_rows: NDArray[np.int64]  # (n,): row c*d + role of the stacked frame columns, m*d for torsion
    plain: bool                  # dir_rows == arange(n): every contact has all d force variables
    diagonal: bool               # M(nu) is diagonal (row i = variable i): exact point / soft cones only
    all_frictional: bool
    point_exact: bool            # every contact an exact 3-D point contact (x is (f_n, f_t1, f_t2) per contact)
    normal_rows: slice | NDArray[np.int64]   # index of the normal-force variables: a slice when evenly spaced
    cache: dict[Hashable, Any] = field(default_factory=dict)   # per-structure caches of the formulations


_STRUCTURES: BoundedCache[Structure] = BoundedCache("layout structures", 1024)


@lru("cone templates", 64)
def kind_template(kind: int, cone: tuple[str, int]) -> Template:
    """(cone kind, rows, row, col, coeff, scale) of one contact's cone block."""
    return KINDS[Kind(kind)].template(cone)


def get_structure(d: int, kinds_t: tuple[int, ...], spec: tuple[str, int]) -> Structure:
    """The cached :class:`Structure` of ``(d, kinds, cones)``."""
    key = (d, kinds_t, spec)
    st: Structure | None = _STRUCTURES.get(key)
    if st is not None:
        return st
    return _STRUCTURES.put(key, _build_structure(d, kinds_t, spec))


def _variables(kinds_t: tuple[int, ...]) -> tuple[NDArray[np.int64], NDArray[np.int64], NDArray[np.int64],
                                                  NDArray[np.int64]]:
    """Per contact: variable count and offset; per variable: contact and role."""
    roles = [KINDS[Kind(k)].roles for k in kinds_t]
    nvar = np.array([len(r) for r in roles], dtype=np.int64)
    offset = np.concatenate([[0], np.cumsum(nvar)[:-1]]).astype(np.int64)
    contact_of = np.repeat(np.arange(len(kinds_t)), nvar)
    role = np.concatenate(roles).astype(np.int64)
    return nvar, offset, contact_of, role


def _rows(kinds: NDArray[np.int64], offset: NDArray[np.int64], spec: tuple[str, int]) -> tuple[
        list[NDArray[Any]], list[Block], list[tuple[str, int]], int]:
    """COO pieces (rows, cols, vals, scales, contacts), blocks and cones: nonneg blocks first, then soc."""
    present = [k for k in Kind if (kinds == k).any()]
    temps = {k: kind_template(k, spec) for k in present}
    order = sorted(present, key=lambda k: temps[k][0] == "soc")
    pieces: list[list[NDArray[Any]]] = [[], [], [], [], []]
    blocks: list[Block] = []
    cone_list: list[tuple[str, int]] = []
    row0 = 0
    for k in order:
        cone_kind, nr, tr, tc, tv, ts = temps[k]
        idx = np.flatnonzero(kinds == k)
        cnt = len(idx)
        pieces[0].append((row0 + np.arange(cnt)[:, None] * nr + tr[None, :]).ravel())
        pieces[1].append((offset[idx][:, None] + tc[None, :]).ravel())
        pieces[2].append(np.tile(tv, cnt))
        pieces[3].append(np.tile(ts, cnt))
        pieces[4].append(np.repeat(idx, len(tv)))
        blocks.append((int(k), idx, row0, nr, cone_kind))
        cone_list += [(cone_kind, nr)] * cnt
        row0 += cnt * nr
    return [np.concatenate(p) for p in pieces], blocks, cone_list, row0


def _build_structure(d: int, kinds_t: tuple[int, ...], spec: tuple[str, int]) -> Structure:
    kinds = np.array(kinds_t, dtype=np.int64)
    m = len(kinds)
    nvar, offset, contact_of, role = _variables(kinds_t)
    n = int(nvar.sum())
    (m_rows, m_cols, m_val, m_scale, m_contact), blocks, cone_list, n_rows = _rows(kinds, offset, spec)
    row_contact = np.zeros(n_rows, dtype=np.int64)
    row_contact[m_rows] = m_contact
    normal_entry = role[m_cols] == Role.NORMAL
    h = np.zeros(n_rows)
    h[m_rows[normal_entry]] = m_val[normal_entry]  # normal coefficients are constants: M a = h
    gamma_coef = np.where(m_scale == Scale.GAMMA, m_val, 0.0)
    gather = np.full((m, 4), n, dtype=np.int64)   # index n reads an appended zero
    gather[contact_of, role] = np.arange(n)
    dir_rows = np.where(role < d, contact_of * d + np.minimum(role, d - 1), m * d)
    frictional = np.isin(kinds, FRICTIONAL_KINDS)
    torsion_var = role == Role.TORSION
    return Structure(
        kinds=kinds, nvar=nvar, offset=offset, n=n, contact_of=contact_of, role=role,
        force_var=role < d, torsion_var=torsion_var, m_rows=m_rows, m_cols=m_cols, m_val=m_val,
        m_scale=m_scale, m_contact=m_contact, m_nu=np.where(m_scale == Scale.NU, m_val, 0.0),
        n_rows=n_rows, row_contact=row_contact, normal_entry=normal_entry,
        cones=merge_nonneg(cone_list), blocks=tuple(blocks), frictional=frictional,
        const_base=np.where(m_scale == Scale.CONST, m_val, 0.0), gamma_coef=gamma_coef,
        has_gamma=bool(np.any(gamma_coef)), has_torsion=bool(torsion_var.any()), h=h, gather=gather,
        dir_rows=dir_rows, plain=bool(n == m * d and np.array_equal(dir_rows, np.arange(n))),
        diagonal=bool(n_rows == n and np.array_equal(m_rows, np.arange(n)) and np.array_equal(m_cols, np.arange(n))),
        all_frictional=bool(frictional.all()),
        point_exact=bool(d == 3 and (kinds == Kind.POINT).all() and spec[0] == "exact"),
        normal_rows=(slice(0, n, int(nvar[0])) if (nvar == nvar[0]).all() else offset))


def merge_nonneg(cone_list: list[tuple[str, int]]) -> tuple[tuple[str, int], ...]:
    """Merge consecutive nonneg blocks into one (fewer cone objects for the solvers)."""
    out: list[tuple[str, int]] = []
    for kind, dim in cone_list:
        if kind == "nonneg" and out and out[-1][0] == "nonneg":
            out[-1] = ("nonneg", out[-1][1] + dim)
        else:
            out.append((kind, dim))
    return tuple(out)
