"""The exact-cone grasp model as cvxpy objects, for research code to extend."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ._optional import require
from .cones import ConeSpec, build_layout, parse_cones
from .grasp import Grasp
from .analysis.validate import wrench_vector


@dataclass(frozen=True)
class CvxpyModel:
    """cvxpy pieces of a grasp (see :func:`to_cvxpy`).

    Attributes
    ----------
    x : cvxpy.Variable (n,)
        Local contact force coordinates, contact by contact: ``f_n``, then
        ``f_t1, f_t2`` for frictional and ``tau_n`` for soft contacts.
    forces : cvxpy.Expression (m, d)
        World-frame contact forces on the object (N).
    normal_forces : cvxpy.Expression (m,)
        ``f_n,i`` (N).
    wrench : cvxpy.Expression (D,)
        Net contact wrench on the object, torques about ``grasp.reference`` (SI).
    constraints : list
        Friction-cone constraints, plus ``wrench == -w_ext`` when a wrench was given.
    """

    # cvxpy ships no type information: its objects are Any
    x: Any
    forces: Any
    normal_forces: Any
    wrench: Any
    constraints: list[Any]


def to_cvxpy(grasp: Grasp, *, wrench: ArrayLike | None = None, cones: ConeSpec = "exact") -> CvxpyModel:
    """Build the grasp's force variables and friction cones in cvxpy.

    Example: minimise the largest normal force under gravity with your own
    extra constraint::

        mdl = go.to_cvxpy(g, wrench=[0, 0, -9.81 * 0.2, 0, 0, 0])
        prob = cp.Problem(cp.Minimize(cp.max(mdl.normal_forces)),
                          mdl.constraints + [mdl.normal_forces <= 15])
        prob.solve(solver="CLARABEL")

    Conventions as in :mod:`graspopt.grasp` (outward normals, pushing forces, SI).
    Needs cvxpy (``pip install "graspopt[cvxpy]"``).
    """
    cp = require("cvxpy", "to_cvxpy")

    layout = build_layout(grasp, parse_cones(cones))
    x = cp.Variable(layout.n, name="x")
    d = layout.dim
    # world forces: F = R x with R (m*d, n)
    from .formulations.distribution import force_map

    R = force_map(layout)
    forces = cp.reshape(R @ x, (layout.m, d), order="C")
    half = 3 if d == 3 else 2
    basis = layout.basis.copy()
    basis[half:] *= layout.length   # undo the conditioning scale: SI torques
    net = basis @ x
    M = layout.cone_matrix()
    y = M @ x
    cons = []
    for _, idx, row0, nr, cone_kind in layout.blocks:
        for j in range(len(idx)):  # building a model, not a hot path
            blk = y[row0 + j * nr: row0 + (j + 1) * nr]
            cons.append(cp.SOC(blk[0], blk[1:]) if cone_kind == "soc" else blk >= 0)
    if wrench is not None:
        cons.append(net == -wrench_vector(wrench, layout))
    return CvxpyModel(x=x, forces=forces, normal_forces=x[layout.normal_idx], wrench=net, constraints=cons)
