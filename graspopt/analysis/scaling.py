"""Column scaling of the force variables for extreme friction coefficients and torsion lengths.

The cone rows are ``M(nu) = M0 + nu M1`` with ``nu = 1/mu``.  With a small
``mu`` the tangential forces of a witness are ``O(mu)`` while their cone
entries are ``O(1/mu)``: the solver's absolute accuracy on ``f_t`` (about
1e-9) comes back multiplied by ``1/mu`` in ``f_n - ||f_t|| / mu``, and the
measured margin drops (by 4e-4 at ``mu = 1e-6``).  A small soft-finger
torsion length ``gamma`` (next to the contact spread) does the same to
``tau / gamma``.  The program is therefore solved in the variables

    ``x' = x / D``,  ``D = mu`` on the tangential forces of contacts with ``mu < MU_SCALE``,
    ``D = gamma`` on the torsional moments of contacts with ``gamma < GAMMA_SCALE L``, else 1,

which is the same grasp with ``W' = W D`` and ``M' = M D``: those contacts
get ``mu' = 1`` (``gamma' = 1``; ``L`` is the torque scale of the basis).  Normal forces are not scaled (``D a = a``),
so the margin, the normalisation and the separating wrenches ``c`` are the
same in both variables (``W'' c = D W' c`` and the dual cones correspond);
witnesses map back as ``x = D x'``.  Callers still check both in the
original variables.

At the other end, ``nu < NU_INFINITE`` (``mu > 1e9``) is infinite friction:
``g_n >= mu ||g_t||`` cannot be verified in floating point for such ``mu``
(rounding alone leaves ``||g_t|| ~ 1e-16``), so the program and the
certificate check use ``nu = 0``; a witness's margin is still measured at
the true ``mu``.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Optional

import numpy as np
from numpy.typing import NDArray

from ..cones import SOFT, TORSION_ONLY, Layout, Role
from .common import RankInfo

MU_SCALE = 0.1        # below this mu, tangential variables f_t / mu
GAMMA_SCALE = 0.01    # below this torsion length (times the torque scale), torsional variables tau / gamma
#                       (above it the unscaled margin is within 1e-8 of the scaled one: no need to pay for scaling)
NU_INFINITE = 1e-9    # 1/mu below this: infinite friction


@dataclass(frozen=True, eq=False)
class ScaledProgram:
    """Where the margin program of a layout is solved, and how its answers map back.

    Attributes
    ----------
    layout : Layout
        The program's layout (scaled basis and cone rows; the original when ``columns`` is None).
    rank_info : RankInfo
        Its SVD, with the rank of the original basis.
    nu : ndarray (m,) or None
        ``nu`` for the program's layout.
    check_nu : ndarray (m,) or None
        ``nu`` for checking certificates against the original layout (infinite friction as 0).
    columns : ndarray (n,) or None
        ``D``: original forces are ``columns * x'``.
    """

    layout: Layout
    rank_info: RankInfo
    nu: Optional[NDArray[np.float64]]
    check_nu: Optional[NDArray[np.float64]]
    columns: Optional[NDArray[np.float64]]


def scaled_program(layout: Layout, ri: RankInfo, nu: NDArray[np.float64] | None) -> ScaledProgram | None:
    """The program layout for ``layout`` at ``nu`` (default its own), or None to solve it as given.

    See the module docstring; torsion lengths are compared with ``layout.length``
    (the torque scale of the basis).
    """
    st = layout.structure
    nu_c = layout.nu if nu is None else nu
    if st.all_frictional:   # the common case, in two or three reductions
        if (np.maximum.reduce(nu_c) <= 1.0 / MU_SCALE and np.minimum.reduce(nu_c) >= NU_INFINITE
                and (not st.has_gamma or np.minimum.reduce(layout.gamma) >= GAMMA_SCALE * layout.length)):
            return None
    fr = st.frictional
    finite = np.isfinite(nu_c)
    infinite = fr & (nu_c < NU_INFINITE) & (nu_c > 0)   # nu = 0 is infinite friction already
    small = fr & finite & (nu_c > 1.0 / MU_SCALE)
    gamma = layout.gamma
    if st.has_gamma:   # soft contacts: gamma is 1 on the others
        tiny = (gamma < GAMMA_SCALE * layout.length) & ((st.kinds == SOFT) | (st.kinds == TORSION_ONLY))
    else:
        tiny = np.zeros(layout.m, dtype=bool)
    if not (infinite.any() or small.any() or tiny.any()):
        return None
    check_nu = np.where(infinite, 0.0, nu_c)
    if not (small.any() or tiny.any()):
        # only infinite friction: same variables, nu = 0 for the program
        return ScaledProgram(layout, ri, check_nu, check_nu, None)
    prog_nu = np.where(small, 1.0, check_nu)
    cols = np.ones(layout.n)
    role, owner = st.role, st.contact_of
    tangential = ((role == Role.TANGENT1) | (role == Role.TANGENT2)) & small[owner]
    cols[tangential] = 1.0 / nu_c[owner[tangential]]
    torsional = (role == Role.TORSION) & tiny[owner]
    cols[torsional] = gamma[owner[torsional]]
    gamma = np.where(tiny, 1.0, gamma)
    m_const = st.const_base + st.gamma_coef / gamma[st.m_contact] if st.has_gamma else layout.m_const
    basis = layout.basis * cols
    with np.errstate(divide="ignore"):
        mu = np.where(prog_nu > 0, 1.0 / np.where(prog_nu > 0, prog_nu, 1.0), np.inf)
    lay = dataclasses.replace(layout, basis=basis, directions=np.ascontiguousarray(basis[:layout.dim].T),
                              m_const=m_const, nu=prog_nu, mu=np.where(fr, mu, layout.mu), gamma=gamma,
                              rank_info=None, own_values=None)
    lay.rank_info = RankInfo(basis, rank=ri.rank)
    return ScaledProgram(lay, lay.rank_info, prog_nu, check_nu, cols)
