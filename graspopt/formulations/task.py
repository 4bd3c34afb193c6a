"""Task-wrench-space programs and the radial programs used by the quality metrics.

All programs share the layout of :mod:`graspopt.cones` (local contact forces
``x``, cone rows ``M x in K``, wrench basis ``W`` whose torque rows are divided
by ``layout.length``).  Wrenches passed in must use the same scaling as
``layout.basis``.  ``a`` below picks the normal components, so ``a'x`` is the
total normal force.

Polytope of task wrenches ``v_1..v_p`` (external wrenches on the object)::

    maximize    t
    subject to  W x_j + t v_j = 0      j = 1..p   (each scaled task wrench is balanced)
                a'x_j <= 1                        (total normal force at most 1)
                M x_j in K                        (forces in their cones)

Because the set of external wrenches resisted with ``a'x <= 1`` is convex and
contains 0, resisting the vertices resists the whole polytope ``t conv(v_j)``.

Ellipsoid ``E = {c + A v : ||v|| <= 1}`` (``A`` of shape (D, r)), with the
affine force policy ``x(v) = x0 + X v``::

    maximize    t
    subject to  W x0 + t c = 0,   W X + t A = 0               (balance for every v)
                1 - a'x0 >= ||X'a||                           (budget for every v)
                M_rho x0 >= ||X' M_rho'||      each polyhedral/nonnegative cone row rho
                s1 >= ||M_T x0||,  s2 >= ||vec(M_T X)||,  s3 >= ||X' M_h'||,
                M_h x0 >= s1 + s2 + s3         each second-order block (head h, tail T)

For ``||v|| <= 1``: ``||M_T x(v)|| <= ||M_T x0|| + ||M_T X||_2 <= s1 + s2`` and
``M_h x(v) >= M_h x0 - s3``, so ``x(v)`` lies in every cone, balances
``-t (c + A v)`` and uses total normal force ``a'x0 + (X'a).v <= 1``.  The
optimum is therefore a certified *lower* bound on the largest scale of the
ellipsoid that the grasp resists.  It is one SOCP; the exact value is not an
SOCP in general (with ``c = 0`` and ``A`` the identity in the scaled metric it is
the Ferrari--Canny epsilon, whose exact computation needs a convex hull).

Radial programs (the boundary of a grasp wrench space along a direction
``d``): ``maximize alpha s.t. W x + alpha d = 0, M x in K`` and either
``a'x <= 1`` (L1; this is :func:`graspopt.formulations.resistance_program`) or
``f_n,i <= 1`` for every contact (L-infinity, :func:`linf_radial_program`).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..cones import Layout
from ..program import ConicProgram, build_program
from ._blocks import cone_rows, equilibrium_rows, stack
from .distribution import merge_cones


def _nonneg_rows(layout: Layout) -> int:
    """Number of leading nonnegative cone rows of ``layout`` (its cones put nonneg blocks first)."""
    out = 0
    for kind, dim in layout.cones:
        if kind != "nonneg":
            break
        out += dim
    return out


def linf_radial_program(layout: Layout, direction_scaled: NDArray[np.float64]) -> ConicProgram:
    """``max alpha s.t. W x + alpha d = 0, f_n,i <= 1 (every i), M x in K`` (see module docstring)."""
    d, n = layout.basis.shape
    m = layout.m
    rows, cols, vals = stack(
        equilibrium_rows(layout),
        (np.arange(d), np.full(d, n), np.asarray(direction_scaled, dtype=float)),
        (d + np.arange(m), layout.normal_idx, np.ones(m)),
        cone_rows(layout, d + m),
    )
    b = np.zeros(d + m + layout.n_rows)
    b[d:d + m] = 1.0
    q = np.zeros(n + 1)
    q[n] = -1.0
    cones = merge_cones((("zero", d), ("nonneg", m)) + layout.cones)
    return build_program(("radial_linf", layout.key), rows, cols, vals, (len(b), n + 1), b, q, cones,
                         name=f"L-infinity radial resistance, m={m}")


def task_polytope_program(layout: Layout, vertices_scaled: NDArray[np.float64]) -> ConicProgram:
    """The polytope program of the module docstring; ``vertices_scaled`` has shape (p, D).

    Variables ``(x_1, ..., x_p, t)``.  Row order: ``p*D`` zero rows (balance),
    then the nonnegative rows (``p`` budgets, then the nonnegative cone rows
    of every copy), then the second-order cone rows of every copy.
    """
    V = np.asarray(vertices_scaled, dtype=float)
    p = V.shape[0]
    d, n = layout.basis.shape
    m = layout.m
    nn = _nonneg_rows(layout)
    ns = layout.n_rows - nn
    tcol = p * n
    j = np.arange(p)
    # balance rows W x_j + t v_j = 0
    er, ec, ev = equilibrium_rows(layout)
    r_eq = (er[None, :] + d * j[:, None]).ravel()
    c_eq = (ec[None, :] + n * j[:, None]).ravel()
    v_eq = np.tile(ev, p)
    r_t = np.arange(p * d)
    c_t = np.full(p * d, tcol)
    v_t = V.ravel()
    # budgets a'x_j <= 1
    row_nn0 = p * d
    r_b = np.repeat(row_nn0 + j, m)
    c_b = (layout.normal_idx[None, :] + n * j[:, None]).ravel()
    v_b = np.ones(p * m)
    # cone rows -M x_j (s = M x_j in K)
    mr, mc, mv = layout.m_rows, layout.m_cols, -layout.cone_values()
    is_nn = mr < nn
    row_nnc = row_nn0 + p            # first nonneg cone row of copy 0
    row_soc = row_nnc + p * nn       # first soc row of copy 0
    r_c = np.where(is_nn[None, :], row_nnc + nn * j[:, None] + mr[None, :],
                   row_soc + ns * j[:, None] + (mr - nn)[None, :]).ravel()
    c_c = (mc[None, :] + n * j[:, None]).ravel()
    v_c = np.tile(mv, p)
    rows = np.concatenate([r_eq, r_t, r_b, r_c])
    cols = np.concatenate([c_eq, c_t, c_b, c_c])
    vals = np.concatenate([v_eq, v_t, v_b, v_c])
    n_rows = row_soc + p * ns
    b = np.zeros(n_rows)
    b[row_nn0:row_nn0 + p] = 1.0
    q = np.zeros(p * n + 1)
    q[tcol] = -1.0
    soc = tuple(c for c in layout.cones if c[0] != "nonneg")
    cones = merge_cones((("zero", p * d), ("nonneg", p + p * nn)) + soc * p)
    return build_program(("task_poly", layout.key, p), rows, cols, vals, (n_rows, p * n + 1), b, q, cones,
                         name=f"task polytope resistance, m={m}, p={p}")


def ellipsoid_blocks(layout: Layout) -> tuple[NDArray[np.int64], NDArray[np.int64], NDArray[np.int64]]:
    """Rows of ``M`` used by the ellipsoid program.

    Returns ``(nonneg_rows, soc_heads, soc_sizes)``: the nonnegative cone
    rows, and for every second-order block its head row and size.
    """
    nn_rows, heads, sizes = [], [], []
    for _, idx, row0, nr, cone_kind in layout.blocks:
        starts = row0 + nr * np.arange(len(idx))
        if cone_kind == "soc":
            heads.append(starts)
            sizes.append(np.full(len(idx), nr))
        else:
            nn_rows.append((starts[:, None] + np.arange(nr)[None, :]).ravel())

    def cat(parts: list[NDArray[Any]]) -> NDArray[np.int64]:
        return np.concatenate(parts).astype(np.int64) if parts else np.zeros(0, dtype=np.int64)

    order = np.argsort(cat(heads), kind="stable")
    return np.sort(cat(nn_rows)), cat(heads)[order], cat(sizes)[order]


class _Triplets:
    """The (row, column, value) triplets of a constraint matrix, collected in order by the program's phases."""

    def __init__(self) -> None:
        self.rows: list[NDArray[np.int64]] = []
        self.cols: list[NDArray[np.int64]] = []
        self.vals: list[NDArray[np.float64]] = []

    def put(self, rr: ArrayLike, cc: ArrayLike, vv: ArrayLike) -> None:
        self.rows.append(np.asarray(rr, dtype=np.int64).ravel())
        self.cols.append(np.asarray(cc, dtype=np.int64).ravel())
        self.vals.append(np.asarray(vv, dtype=float).ravel())

    def arrays(self) -> tuple[NDArray[np.int64], NDArray[np.int64], NDArray[np.float64]]:
        """Rows, columns and values, concatenated in the order they were put."""
        return np.concatenate(self.rows), np.concatenate(self.cols), np.concatenate(self.vals)


def _put_balance(t: _Triplets, layout: Layout, c: NDArray[np.float64], A: NDArray[np.float64]) -> int:
    """Puts the zero rows ``W x0 + t c = 0``, ``W X_k + t A_k = 0``; returns their number."""
    d, n = layout.basis.shape
    r = A.shape[1]
    tcol = n * (1 + r)
    er, ec, ev = equilibrium_rows(layout)
    for k in range(r + 1):
        t.put(er + d * k, ec + n * k, ev)
    t.put(np.arange(d * (r + 1)), np.full(d * (r + 1), tcol), np.concatenate([c, A.T.ravel()]))
    return int(d * (r + 1))


def _put_block_sums(t: _Triplets, layout: Layout, heads: NDArray[np.int64], row: int, aux0: int) -> int:
    """Puts the nonnegative rows ``M_h x0 - s1 - s2 - s3 >= 0`` of every soc block; returns their number."""
    mr, mc, mv = layout.m_rows, layout.m_cols, layout.cone_values()
    nb = len(heads)
    head_of = {int(h): i for i, h in enumerate(heads)}
    sel = np.isin(mr, heads)
    hr = np.array([head_of[int(x)] for x in mr[sel]], dtype=np.int64)
    t.put(row + hr, mc[sel], -mv[sel])
    t.put(np.repeat(row + np.arange(nb), 3), aux0 + np.arange(3 * nb), np.ones(3 * nb))
    return nb


def _put_budget(t: _Triplets, layout: Layout, row: int, r: int) -> NDArray[np.float64]:
    """Puts the budget cone ``(1 - a'x0, a'X_0, ..., a'X_{r-1})``; returns its right-hand side."""
    m, n = layout.m, layout.basis.shape[1]
    t.put(np.full(m, row), layout.normal_idx, np.ones(m))
    t.put(np.repeat(row + 1 + np.arange(r), m),
          (layout.normal_idx[None, :] + n * (1 + np.arange(r))[:, None]).ravel(), -np.ones(r * m))
    bb = np.zeros(1 + r)
    bb[0] = 1.0
    return bb


def _put_row_cones(t: _Triplets, layout: Layout, nn_rows: NDArray[np.int64], row: int, r: int) -> list[int]:
    """Puts ``(M_rho x0, M_rho X_0, ..., M_rho X_{r-1})`` for every nonnegative cone row; returns the cone sizes."""
    mr, mc, mv = layout.m_rows, layout.m_cols, layout.cone_values()
    n = layout.basis.shape[1]
    for rho in nn_rows:
        e = mr == rho
        for k in range(r + 1):
            t.put(np.full(int(e.sum()), row + k), mc[e] + n * k, -mv[e])
        row += 1 + r
    return [1 + r] * len(nn_rows)


def _put_soc_block(t: _Triplets, layout: Layout, h: int, nr: int, aux: int, row: int, r: int) -> list[int]:
    """Puts ``(s1, M_T x0)``, ``(s2, vec M_T X)``, ``(s3, M_h X)`` of one soc block; returns the cone sizes."""
    mr, mc, mv = layout.m_rows, layout.m_cols, layout.cone_values()
    n = layout.basis.shape[1]
    q_ = nr - 1
    e = np.isin(mr, np.arange(h + 1, h + nr))
    # (s1, M_T x0)
    t.put([row], [aux], [-1.0])
    t.put(row + 1 + (mr[e] - h - 1), mc[e], -mv[e])
    row += 1 + q_
    # (s2, vec(M_T X)) ordered k-major
    t.put([row], [aux + 1], [-1.0])
    for k in range(r):
        t.put(row + 1 + k * q_ + (mr[e] - h - 1), mc[e] + n * (1 + k), -mv[e])
    row += 1 + q_ * r
    # (s3, M_h X_0, ..., M_h X_{r-1})
    t.put([row], [aux + 2], [-1.0])
    e = mr == h
    for k in range(r):
        t.put(np.full(int(e.sum()), row + 1 + k), mc[e] + n * (1 + k), -mv[e])
    return [1 + q_, 1 + q_ * r, 1 + r]


def task_ellipsoid_program(layout: Layout, center_scaled: NDArray[np.float64],
                           matrix_scaled: NDArray[np.float64]) -> ConicProgram:
    """The ellipsoid program of the module docstring.

    Variables: ``x0`` (n), then ``X[:, k]`` for ``k = 0..r-1`` (n each), then
    ``t``, then ``(s1, s2, s3)`` for every second-order block.
    """
    c = np.asarray(center_scaled, dtype=float)
    A = np.asarray(matrix_scaled, dtype=float)
    n = layout.basis.shape[1]
    r = A.shape[1]
    nn_rows, heads, sizes = ellipsoid_blocks(layout)
    tcol = n * (1 + r)
    aux0 = tcol + 1
    nvar = aux0 + 3 * len(heads)
    t = _Triplets()
    n_zero = _put_balance(t, layout, c, A)
    n_nonneg = _put_block_sums(t, layout, heads, n_zero, aux0)
    row = n_zero + n_nonneg
    budget_b = _put_budget(t, layout, row, r)
    row += 1 + r
    soc_dims = [1 + r] + _put_row_cones(t, layout, nn_rows, row, r)
    row += (1 + r) * len(nn_rows)
    for bi, (h, nr) in enumerate(zip(heads, sizes)):
        dims = _put_soc_block(t, layout, int(h), int(nr), aux0 + 3 * bi, row, r)
        soc_dims += dims
        row += sum(dims)
    rows, cols, vals = t.arrays()
    b = np.concatenate([np.zeros(n_zero + n_nonneg), budget_b, np.zeros(sum(soc_dims) - (1 + r))])
    q = np.zeros(nvar)
    q[tcol] = -1.0
    cones = merge_cones((("zero", n_zero), ("nonneg", n_nonneg)) + tuple(("soc", s) for s in soc_dims))
    return build_program(("task_ell", layout.key, r), rows, cols, vals, (row, nvar), b, q, cones,
                         name=f"task ellipsoid resistance (affine policy), m={layout.m}, r={r}")
