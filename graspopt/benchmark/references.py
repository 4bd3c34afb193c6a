"""Reference answers of benchmark problems, from Clarabel at high accuracy."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from ..program import Status

if TYPE_CHECKING:
    from ..grasp import Grasp


def wrench_references(grasp: Grasp, wrench: NDArray[np.float64]) -> dict[str, Any]:
    """``min_total_normal`` (``None`` if infeasible) and ``resistance`` from Clarabel at high accuracy."""
    from .. import backends
    from ..cones import build_layout
    from ..formulations import distribution_program, resistance_program

    lay = build_layout(grasp)
    sol = backends.solve(distribution_program(lay, lay.scale_wrench(wrench), "min_total_normal"), "clarabel",
                         accuracy="high", max_iter=400, time_limit=10.0)
    mtn = float(sol.objective) if sol.status == Status.SOLVED else None
    u = np.asarray(wrench, dtype=float) / np.linalg.norm(wrench)
    sol = backends.solve(resistance_program(lay, lay.scale_wrench(u)), "clarabel", accuracy="high",
                         max_iter=400, time_limit=10.0)
    return {"min_total_normal": mtn, "resistance": max(-float(sol.objective), 0.0) if sol.status == Status.SOLVED
            else np.nan}


def reference_values(grasp: Grasp, wrench: NDArray[np.float64]) -> dict[str, Any]:
    """Reference answers from Clarabel: certified verdict and ``mu*``, high-accuracy margin and objectives."""
    from .. import backends, force_closure, min_friction
    from ..analysis.common import rank_info
    from ..cones import build_layout
    from ..formulations import force_closure_program

    fc = force_closure(grasp)
    lay = build_layout(grasp)
    margin = fc.margin
    if fc.rank == lay.basis.shape[0]:
        mp = force_closure_program(lay, rank_info(lay).kernel)
        sol = backends.solve(mp.program, "clarabel", accuracy="high")
        if sol.status == Status.SOLVED:
            margin = lay.m * mp.margin(sol.x)
    return {"is_force_closure": fc.is_force_closure, "margin": margin, "mu_star": min_friction(grasp).mu,
            **wrench_references(grasp, wrench)}
