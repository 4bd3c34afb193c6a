"""Force-closure margin program, in two equivalent forms.

The margin program is::

    maximize    s
    subject to  W x = 0                 (internal force: no net wrench)
                sum_i f_n,i = 1         (normalisation)
                M (x - s a) in K        (every contact force at least s inside its cone)

``s* > 0`` with ``rank W = D`` iff the grasp is force closure.

* **Kernel form**: with ``N`` an orthonormal basis of ``ker W``, ``x = N y``
  and the variables are ``(y, s)``; the equilibrium rows disappear and every
  primal ``x`` balances to machine precision, but ``A`` is dense.  It is
  the smaller program when the kernel is small (:func:`kernel_form_smaller`:
  two soft or three point contacts, where it solves in about 3/4 of the time).
* **Full form** (``kernel=None``): variables ``(x, s)`` with the rows
  ``W x = 0`` kept; sparse.  The analyses also fall back to it when a solver
  cannot finish the kernel form (very small ``mu``, where the cones are
  nearly rays and the dense rows are badly conditioned).

Duals: with ``t`` the multiplier of the normalisation and ``lam`` those of
the cone rows, the multiplier ``c`` of ``W x = 0`` (explicit in the full
form, eliminated in the kernel form) satisfies ``W' c = M' lam - t a``
(:meth:`MarginProgram.wrench_residual`).  When ``s* <= 0`` (or the program
is infeasible) ``W' c in K*``: the external wrench ``c`` cannot be resisted.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Hashable, Optional, cast

import numpy as np
from numpy.typing import NDArray

from ..cones import Layout
from ..program import ConicProgram, build_program
from .._caches import BoundedCache
from ._blocks import cone_rows, equilibrium_rows, stack


@dataclass(eq=False, slots=True)
class MarginProgram:
    """The margin program of one grasp at one ``nu``, and the maps back to forces and wrenches.

    Attributes
    ----------
    program : ConicProgram
        Variables ``(y, s)`` (kernel form) or ``(x, s)`` (full form).
    kernel : ndarray (n, k) or None
        Orthonormal basis ``N`` of ``ker W``; ``None`` for the full form.
    cone_matrix : ndarray (n_rows, n) or (n,)
        Dense ``M(nu)``, or its diagonal when ``M`` is diagonal (exact point and soft cones).
    layout : Layout
    """

    program: ConicProgram
    kernel: Optional[NDArray[np.float64]]
    cone_matrix: NDArray[np.float64]
    layout: Layout

    @property
    def k(self) -> int:
        """Number of force variables (``k`` kernel coordinates, or ``n``)."""
        return self.layout.n if self.kernel is None else self.kernel.shape[1]

    @property
    def n_eq(self) -> int:
        """Equilibrium rows kept in the program (``D`` in the full form, else 0)."""
        return self.layout.basis.shape[0] if self.kernel is None else 0

    def forces(self, x_sol: NDArray[np.float64]) -> NDArray[np.float64]:
        """Local contact forces ``x`` of a solver's primal."""
        return x_sol[:self.k] if self.kernel is None else self.kernel @ x_sol[:self.k]

    def margin(self, x_sol: NDArray[np.float64]) -> float:
        """The solver's ``s``."""
        return float(x_sol[self.k])

    def cone_duals(self, z_sol: NDArray[np.float64]) -> NDArray[np.float64]:
        """Multipliers ``lam`` of the cone rows."""
        return z_sol[self.n_eq + 1:]

    def wrench_residual(self, z_sol: NDArray[np.float64]) -> NDArray[np.float64]:
        """``g = M' lam - t a``, which equals ``W' c`` for the multiplier ``c`` of ``W x = 0``."""
        lam = self.cone_duals(z_sol)
        g = lam * self.cone_matrix if self.cone_matrix.ndim == 1 else lam @ self.cone_matrix
        g[self.layout.structure.normal_rows] -= z_sol[self.n_eq]
        return g

    def nu_slope(self, x_sol: NDArray[np.float64], z_sol: NDArray[np.float64],
                 x: NDArray[np.float64] | None = None) -> float:
        """``d s*/d nu`` when every frictional contact has the same ``nu`` (envelope theorem).

        ``lam' (dM/dnu) x`` (``x`` the local forces of ``x_sol``, computed when not given).
        """
        lay = self.layout
        if x is None:
            x = self.forces(x_sol)
        st = lay.structure
        if st.diagonal:
            m1x = st.m_nu * x
        else:
            # with weights, bincount returns float64 (the stubs say intp)
            m1x = cast("NDArray[np.float64]",
                       np.bincount(lay.m_rows, weights=lay.m_nu * x[lay.m_cols], minlength=lay.n_rows))
        return float(self.cone_duals(z_sol) @ m1x)


_CACHE: BoundedCache[ConicProgram] = BoundedCache("dense margin programs", 1024)
# (A0, A1) of the kernel form at one common nu (A = A0 + nu A1), keyed by the numbers they are built from
_AFFINE: BoundedCache[tuple[NDArray[np.float64], NDArray[np.float64]]] = BoundedCache("kernel-form affine rows", 64)


def kernel_form_smaller(layout: Layout, k: int) -> bool:
    """Whether the dense kernel form stores clearly fewer entries than the sparse full form.

    Measured with Clarabel (benchmarks/bench_core.py): the kernel form is faster for two soft
    (k = 2) or three point contacts (k = 3) and slower from four point contacts (k = 6) on.
    """
    cache = layout.structure.cache
    hit: bool | None = cache.get(("kernel smaller", k))
    if hit is None:
        d, n = layout.basis.shape
        dense = (1 + layout.n_rows) * (k + 1)
        sparse = d * n + layout.m + len(layout.m_rows) + int(np.count_nonzero(layout.h))
        hit = cache[("kernel smaller", k)] = dense < 0.8 * sparse
    return hit


def dense_cone_matrix(layout: Layout, nu: NDArray[np.float64] | float | None = None) -> NDArray[np.float64]:
    """``M(nu)`` as a dense (n_rows, n) array (formulations emit no duplicate entries)."""
    out = np.zeros((layout.n_rows, layout.n))
    out[layout.m_rows, layout.m_cols] = layout.cone_values(nu)
    return out


def _dense_structure(key: Hashable, shape: tuple[int, int], b: NDArray[np.float64], q: NDArray[np.float64],
                     cones: tuple[tuple[str, int], ...], name: str) -> ConicProgram:
    """A program whose ``A`` is stored dense, column-major (cached per key)."""
    hit: ConicProgram | None = _CACHE.get(key)
    if hit is None:
        rows, cols = shape
        r = np.tile(np.arange(rows), cols)
        c = np.repeat(np.arange(cols), rows)
        hit = _CACHE.put(key, build_program(key, r, c, np.zeros(rows * cols), shape, b, q, cones, name=name))
    return hit


def force_closure_program(layout: Layout, kernel: NDArray[np.float64] | None,
                          nu: NDArray[np.float64] | float | None = None) -> MarginProgram:
    """The margin program of ``layout`` (see the module docstring).

    Parameters
    ----------
    layout : Layout
    kernel : ndarray (n, k) or None
        Orthonormal basis of ``ker W`` (from :class:`graspopt.analysis.common.RankInfo`):
        kernel form; ``None``: full form.
    nu : ndarray (m,) or float, optional
        Overrides the per-contact ``1/mu`` (the friction search varies it; a float applies to every
        frictional contact).
    """
    d, n = layout.basis.shape
    m = layout.m
    if kernel is None:
        return _full_program(layout, nu)
    k = kernel.shape[1]
    st = layout.structure
    hit = st.cache.get(("fc-kernel", k))
    if hit is None:
        rows = 1 + layout.n_rows
        b = np.zeros(rows)
        b[0] = 1.0
        q = np.zeros(k + 1)
        q[k] = -1.0
        prog0 = _dense_structure(("fc-kernel", layout.key, k), (rows, k + 1), b, q,
                                 (("zero", 1),) + layout.cones, f"force closure, m={m}")
        template = np.zeros((k + 1, rows))   # A transposed: its C order is A's column-major order
        template[k, 1:] = layout.h
        hit = st.cache[("fc-kernel", k)] = (prog0, template)
    hit, template = hit
    if st.diagonal and isinstance(nu, float):
        # one common nu (the friction search): A is affine in nu, A = A0 + nu A1, kept for this kernel
        A0_data, A1_data = _affine_rows(layout, kernel, template)
        A_data = A1_data * nu
        A_data += A0_data
        M = layout.cone_values(nu)
    else:
        A = template.copy()
        A[:k, 0] = np.add.reduce(kernel[st.normal_rows], axis=0)
        if st.diagonal:
            M = layout.cone_values(nu)       # the diagonal, in row order
            np.multiply(kernel.T, -M, out=A[:k, 1:])
        else:
            M = dense_cone_matrix(layout, nu)
            A[:k, 1:] = -(M @ kernel).T
        A_data = A.ravel()
    prog = ConicProgram(A_pattern=hit.A_pattern, A_data=A_data, b=hit.b, q=hit.q, cones=hit.cones,
                        name=hit.name)
    return MarginProgram(program=prog, kernel=kernel, cone_matrix=M, layout=layout)


def _affine_rows(layout: Layout, kernel: NDArray[np.float64],
                 template: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """``(A0, A1)`` (flat, read-only) with ``A = A0 + nu A1`` the kernel form at a common ``nu`` (cached).

    Keyed by the structure and the bytes of the kernel and of ``M0``: a friction
    search re-solves one grasp at many ``nu`` and builds them once.
    """
    key = (layout.key, kernel.shape, kernel.tobytes(), layout.m_const.tobytes())
    hit: tuple[NDArray[np.float64], NDArray[np.float64]] | None = _AFFINE.get(key)
    if hit is None:
        st = layout.structure
        k = kernel.shape[1]
        A0 = template.copy()
        A0[:k, 0] = np.add.reduce(kernel[st.normal_rows], axis=0)
        A1 = np.zeros_like(A0)
        np.multiply(kernel.T, -layout.m_const, out=A0[:k, 1:])
        np.multiply(kernel.T, -st.m_nu, out=A1[:k, 1:])
        A0_data, A1_data = A0.ravel(), A1.ravel()
        A0_data.setflags(write=False)
        A1_data.setflags(write=False)
        hit = _AFFINE.put(key, (A0_data, A1_data))
    return hit


def _full_program(layout: Layout, nu: NDArray[np.float64] | float | None) -> MarginProgram:
    d, n = layout.basis.shape
    m = layout.m
    hit = layout.structure.cache.get("fc-full")
    if hit is None:
        rows, cols, vals = stack(
            equilibrium_rows(layout),
            (np.full(m, d), layout.normal_idx, np.ones(m)),
            cone_rows(layout, d + 1, nu, margin_col=n),
        )
        n_rows = d + 1 + layout.n_rows
        b = np.zeros(n_rows)
        b[d] = 1.0
        q = np.zeros(n + 1)
        q[n] = -1.0
        prog0 = build_program(("fc-full", layout.key), rows, cols, vals, (n_rows, n + 1), b, q,
                              (("zero", d + 1),) + layout.cones, name=f"force closure (full form), m={m}")
        template = vals.copy()   # W entries, normalisation ones, cone entries, margin column h
        hit = layout.structure.cache["fc-full"] = (prog0, template)
    prog0, template = hit
    vals = template.copy()
    vals[:d * n] = layout.basis.ravel()
    vals[d * n + m:d * n + m + len(layout.m_rows)] = -layout.cone_values(nu)
    prog = ConicProgram(A_pattern=prog0.A_pattern, A_data=vals[prog0.A_pattern.perm], b=prog0.b, q=prog0.q,
                        cones=prog0.cones, name=prog0.name)
    M = layout.cone_values(nu) if layout.structure.diagonal else dense_cone_matrix(layout, nu)
    return MarginProgram(program=prog, kernel=None, cone_matrix=M, layout=layout)
