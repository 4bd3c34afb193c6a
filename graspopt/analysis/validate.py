"""Validation helpers for analysis arguments (raise GraspInputError naming the field).

Every numeric argument goes through :func:`graspopt.grasp.as_float_array`
(re-exported here with :func:`~graspopt.grasp.as_float`): real numbers only,
no strings, booleans or complex values.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..errors import GraspInputError
from .._numbers import as_float, as_float_array
from .._grasp_input import per_contact

if TYPE_CHECKING:
    from ..cones import Layout

__all__ = ["as_float", "as_float_array", "positive_per_contact", "wrench_vector"]


def wrench_vector(wrench: ArrayLike, layout: "Layout", field: str = "wrench") -> NDArray[np.float64]:
    """A finite wrench of the right dimension (6 spatial, 3 planar)."""
    d = layout.basis.shape[0]
    w = as_float_array(wrench, field)
    if w.shape != (d,):
        raise GraspInputError(f"{field}: expected shape ({d},), got {w.shape}")
    if not np.isfinite(w).all():
        raise GraspInputError(f"{field}[{int(np.flatnonzero(~np.isfinite(w))[0])}]: must be finite")
    return w


def positive_per_contact(value: ArrayLike, m: int, field: str) -> NDArray[np.float64]:
    """A scalar or (m,) array of positive finite numbers, broadcast to (m,)."""
    arr = per_contact(value, m, field)   # the grasp's own rule: broadcast, shape, finite
    bad = ~(arr > 0)
    if bad.any():
        raise GraspInputError(f"{field}[{int(np.flatnonzero(bad)[0])}]: must be positive, got {arr[bad][0]}")
    return arr
