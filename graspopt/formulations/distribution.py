"""Contact-force distribution for a given external wrench.

Variables ``x`` (local contact forces) and, per objective, one scalar::

    W x = -w_ext                         (balance the external wrench)
    M x in K                             (forces in their cones)
    f_n,i <= f_max,i                     (optional normal-force limits)
    -tau_max <= J' F(x) <= tau_max       (optional joint-torque limits, F = stacked world forces)

Objectives: ``min_total_normal`` (``min sum f_n``), ``min_max_normal``
(``min t``, ``f_n,i <= t``), ``min_norm`` (``min ||f||^2 + ||tau_n / torsion||^2``)
and ``max_margin`` (``max s``, ``M (x - s a) in K``; needs ``f_max``).
"""

from __future__ import annotations

from typing import Hashable

import numpy as np
from numpy.typing import NDArray

from ..cones import Layout
from ..program import ConicProgram, build_program
from ._blocks import COO, cone_rows, equilibrium_rows, stack

OBJECTIVES = ("min_total_normal", "min_max_normal", "min_norm", "max_margin")

# (program with the pattern, value template, rhs template, slices of the entries set per call)
_Structure = tuple[ConicProgram, NDArray[np.float64], NDArray[np.float64], dict[str, slice]]


def force_map(layout: Layout) -> NDArray[np.float64]:
    """Dense ``R`` (m*d, n) with ``R @ x`` the stacked world-frame contact forces."""
    d = layout.dim
    out = np.zeros((layout.m * d, layout.n))
    rows = layout.contact_of[:, None] * d + np.arange(d)[None, :]
    out[rows, np.arange(layout.n)[:, None]] = layout.directions
    return out


def merge_cones(cones: tuple[tuple[str, int], ...]) -> tuple[tuple[str, int], ...]:
    out: list[tuple[str, int]] = []
    for kind, dim in cones:
        if dim == 0:
            continue
        if out and out[-1][0] == kind and kind != "soc":
            out[-1] = (kind, out[-1][1] + dim)
        else:
            out.append((kind, dim))
    return tuple(out)


def distribution_program(layout: Layout, wrench_scaled: NDArray[np.float64], objective: str, *,
                         max_normal: NDArray[np.float64] | None = None,
                         joint_map: NDArray[np.float64] | None = None,
                         joint_limits: NDArray[np.float64] | None = None,
                         nu: NDArray[np.float64] | None = None) -> ConicProgram:
    """Build the distribution program (``wrench_scaled`` has torques divided by ``layout.length``).

    ``joint_map`` is ``J' R`` of shape (n_joints, n).
    """
    d, n = layout.basis.shape
    nj = None if joint_map is None else joint_map.shape[0]
    key = ("dist", layout.key, objective, max_normal is not None, nj)
    st: _Structure | None = layout.structure.cache.get(key)
    if st is None:
        st = layout.structure.cache[key] = _structure(layout, objective, max_normal is not None, nj, key)
    prog0, vals0, b0, sl = st
    vals = vals0.copy()
    vals[:d * n] = layout.basis.ravel()
    vals[sl["cone"]] = -layout.cone_values(nu)
    b = b0.copy()
    b[:d] = -np.asarray(wrench_scaled, dtype=float)
    if max_normal is not None:
        b[sl["fmax"]] = max_normal
    if joint_map is not None:
        jm = joint_map.ravel()
        vals[sl["joint+"]] = jm
        vals[sl["joint-"]] = -jm
        b[sl["jl+"]] = joint_limits
        b[sl["jl-"]] = joint_limits
    P_diag = None if prog0.P_diag is None else _norm_weights(layout)
    return ConicProgram(A_pattern=prog0.A_pattern, A_data=vals[prog0.A_pattern.perm], b=b, q=prog0.q,
                        cones=prog0.cones, P_diag=P_diag, name=prog0.name)


def _norm_weights(layout: Layout) -> NDArray[np.float64]:
    """Diagonal of ``P`` for ``min_norm``: ``1/2 x'Px = ||f||^2 + ||tau_n / torsion||^2``.

    A variable is ``axis_scale`` newtons per unit (elliptic contacts' second tangent), so its weight is that squared.
    """
    st = layout.structure
    w = np.where(st.torsion_var, 1.0 / layout.gamma[layout.contact_of] ** 2, 1.0)
    if layout.axis_scale is not None:
        w = w * layout.axis_scale ** 2
    out: NDArray[np.float64] = 2.0 * w
    return out


def _structure(layout: Layout, objective: str, has_fmax: bool, nj: int | None, key: Hashable) -> _Structure:
    """Pattern, value/rhs templates and the slices filled per call (built once per structure).

    Only structural data may be stored here: everything that depends on the
    grasp's numbers (basis, cone values, torsion weights, limits) is set per call.
    """
    d, n = layout.basis.shape
    m = layout.m
    nz = n + 1 if objective in ("min_max_normal", "max_margin") else n
    parts = [equilibrium_rows(layout)]
    sl: dict[str, slice] = {}
    row = d
    count = d * n

    def add(name: str, part: COO) -> None:
        nonlocal count
        parts.append(part)
        sl[name] = slice(count, count + len(part[0]))
        count += len(part[0])

    if has_fmax:
        add("fmax_rows", (row + np.arange(m), layout.normal_idx, np.ones(m)))
        sl["fmax"] = slice(row, row + m)
        row += m
    if nj is not None:
        rr = np.repeat(np.arange(nj), n)
        cc = np.tile(np.arange(n), nj)
        add("joint+", (row + rr, cc, np.zeros(nj * n)))
        add("joint-", (row + nj + rr, cc, np.zeros(nj * n)))
        sl["jl+"], sl["jl-"] = slice(row, row + nj), slice(row + nj, row + 2 * nj)
        row += 2 * nj
    if objective == "min_max_normal":
        add("mm+", (row + np.arange(m), layout.normal_idx, np.ones(m)))
        add("mm-", (row + np.arange(m), np.full(m, n), -np.ones(m)))
        row += m
    n_extra_rows = row - d
    parts.append(cone_rows(layout, row, None, margin_col=n if objective == "max_margin" else None))
    sl["cone"] = slice(count, count + len(layout.m_rows))
    rows, cols, vals0 = stack(*parts)
    b0 = np.zeros(row + layout.n_rows)
    q = np.zeros(nz)
    P_diag = None
    if objective == "min_total_normal":
        q[layout.normal_idx] = 1.0
    elif objective == "min_max_normal":
        q[n] = 1.0
    elif objective == "max_margin":
        q[n] = -1.0
    else:
        P_diag = _norm_weights(layout)   # a placeholder: the weights depend on the torsion, set per call
    cones = merge_cones((("zero", d), ("nonneg", n_extra_rows)) + layout.cones)
    prog0 = build_program(key, rows, cols, vals0, (row + layout.n_rows, nz), b0, q, cones, P_diag,
                          name=f"force distribution ({objective}), m={m}")
    return prog0, vals0, b0, sl
