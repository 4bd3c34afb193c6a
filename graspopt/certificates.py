"""Independent numpy checks of solver output (no solver code is trusted here).

Generic checks on a :class:`~graspopt.program.ConicProgram`: cone
membership, primal feasibility, Farkas infeasibility certificates and the
duality gap.  Grasp-level checks (witness forces strictly inside cones,
separating wrenches in dual cones) live in :mod:`graspopt.cones`
(:func:`~graspopt.cones.cone_margins`, :func:`~graspopt.cones.dual_margins`).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from .program import ConicProgram

Cones = tuple[tuple[str, int], ...]
# zero rows, nonneg rows, [(soc dim, row indices (k, dim))]
_CL = tuple[NDArray[np.intp], NDArray[np.intp], list[tuple[int, NDArray[np.intp]]]]
_LAYOUTS: dict[Cones, _CL] = {}


def _cone_layout(cones: Cones) -> _CL:
    """(zero rows, nonneg rows, [(soc dim, row indices (k, dim))]) of a cone tuple (cached)."""
    hit = _LAYOUTS.get(cones)
    if hit is None:
        zero: list[int] = []
        nonneg: list[int] = []
        soc: dict[int, list[list[int]]] = {}
        i = 0
        for kind, dim in cones:
            rows = list(range(i, i + dim))
            if kind == "zero":
                zero += rows
            elif kind == "nonneg":
                nonneg += rows
            elif dim:
                soc.setdefault(dim, []).append(rows)
            i += dim
        hit = (np.array(zero, dtype=np.intp), np.array(nonneg, dtype=np.intp),
               [(dim, np.array(r, dtype=np.intp)) for dim, r in soc.items()])
        if len(_LAYOUTS) > 4096:
            _LAYOUTS.clear()
        _LAYOUTS[cones] = hit
    return hit


def cone_violation(v: NDArray[np.float64], cones: Cones, *, dual: bool = False) -> float:
    """Largest violation of ``v in K`` (``K*`` with ``dual=True``); 0 when inside.

    Zero cones need ``v = 0`` (their dual is free), nonnegative cones
    ``v >= 0``, second-order cones ``v_0 >= ||v_1:||`` (self-dual).
    Vectorised over the cones (grouped by kind and dimension).
    """
    zero, nonneg, soc = _cone_layout(cones)
    worst = 0.0
    if not dual and zero.size:
        worst = max(worst, float(np.abs(v[zero]).max()))
    if nonneg.size:
        worst = max(worst, float(-v[nonneg].min()))
    for _, rows in soc:
        blk = v[rows]
        worst = max(worst, float((np.sqrt((blk[:, 1:] ** 2).sum(axis=1)) - blk[:, 0]).max()))
    return worst


def farkas_violation(program: ConicProgram, z: NDArray[np.float64], *, scale_free: bool = False) -> float:
    """How far ``z`` is from a primal-infeasibility certificate (0 is exact).

    A certificate has ``A'z = 0``, ``z in K*`` and ``b'z < 0``; scaled so that
    ``b'z = -1``, the violation is ``max(||A'z||_inf, dual-cone violation)``
    (with ``scale_free=True`` the first term is divided by ``max(1, ||A||_max)``:
    a certificate with violation ``v`` then rules out feasible ``x`` with
    ``||x||_1 < 1 / (v ||A||_max)``).  ``inf`` when ``b'z >= 0`` or ``z`` is
    not a finite vector of the right size.
    """
    z = np.asarray(z, dtype=float)
    if z.shape != (program.n_rows,) or not np.isfinite(z).all():
        return np.inf
    bz = float(program.b @ z)
    if not bz < 0:
        return np.inf
    zz = z / -bz
    res = float(np.abs(program.rmatvec(zz)).max(initial=0.0))
    if scale_free:
        res /= max(1.0, float(np.abs(program.A_data).max(initial=0.0)))
    return max(res, cone_violation(zz, program.cones, dual=True))


def duality_gap(program: ConicProgram, x: NDArray[np.float64], z: NDArray[np.float64]) -> dict[str, float]:
    """Primal/dual residuals and gap of a candidate optimal pair, in numpy.

    ``primal``: cone violation of ``b - A x``; ``dual``: ``||P x + q + A'z||_inf``
    and dual-cone violation of ``z``; ``gap``: ``|primal obj - dual obj|``
    relative to ``1 + |primal obj|``.
    """
    Px = program.P_diag * x if program.P_diag is not None else np.zeros_like(x)
    primal_obj = 0.5 * float(x @ Px) + float(program.q @ x)
    dual_obj = -0.5 * float(x @ Px) - float(program.b @ z)
    return {
        "primal": cone_violation(program.b - program.matvec(x), program.cones),
        "dual": max(float(np.abs(Px + program.q + program.rmatvec(z)).max()),
                    cone_violation(z, program.cones, dual=True)),
        "gap": abs(primal_obj - dual_obj) / (1.0 + abs(primal_obj)),
        "objective": primal_obj,
    }
