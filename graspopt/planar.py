"""Planar grasps: points and normals of shape (m, 2), wrenches ``(f_x, f_y, tau_z)``.

The same analyses as the spatial case (they dispatch on the grasp's
dimension); a planar friction cone is exactly two half-planes, so the
"exact" programs here are LPs.  Soft contacts do not exist in the plane.
"""

from __future__ import annotations

from typing import Sequence

from numpy.typing import ArrayLike

from .analysis.distribution import distribute_forces, wrench_resistance
from .analysis.force_closure import force_closure
from .analysis.min_friction import min_friction
from .errors import GraspInputError
from .grasp import Grasp


def grasp(points: ArrayLike, normals: ArrayLike, *, mu: ArrayLike = 0.5, model: str | Sequence[str] = "point",
          reference: ArrayLike | None = None) -> Grasp:
    """A planar :class:`~graspopt.Grasp` (raises unless the arrays are (m, 2))."""
    g = Grasp.from_arrays(points, normals, mu=mu, model=model, reference=reference)
    if g.dim != 2:
        raise GraspInputError(f"points: planar grasps need shape (m, 2), got {g.points.shape}")
    return g


__all__ = ["grasp", "force_closure", "min_friction", "distribute_forces", "wrench_resistance"]
