"""Independent numpy checks of solver output (no solver code is trusted here).

Generic checks on a :class:`~graspopt.program.ConicProgram`: cone
membership, Farkas infeasibility certificates and the duality gap (through
:meth:`~graspopt.program.ConicProgram.residuals`, the one residual
computation).  Grasp-level checks (witness forces strictly inside cones,
separating wrenches in dual cones) live in :mod:`graspopt.cones`
(:func:`~graspopt.cones.cone_margins`, :func:`~graspopt.cones.dual_margins`).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from .program import ConicProgram, cone_violation

__all__ = ["cone_violation", "farkas_violation", "duality_gap"]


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
    relative to ``1 + |primal obj|`` (see :class:`~graspopt.program.Residuals`).
    """
    r = program.residuals(x, z)
    return {"primal": r.primal, "dual": r.dual, "gap": r.gap, "objective": r.primal_objective}
