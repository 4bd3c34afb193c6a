"""The ``cones=`` argument: ``"exact"``, ``("inner", k)`` or ``("outer", k)``."""

from __future__ import annotations

import numbers
from typing import Tuple, Union

from ..errors import GraspInputError

ConeSpec = Union[str, Tuple[str, int]]

MIN_PYRAMID_EDGES = 3
# Beyond a few thousand edges a pyramid is exact to ~1e-7 relative (1 - cos(pi/k)) while its rows cost
# memory and time linearly in k (the L-infinity hull metrics even quadratically): 4096 bounds both.
MAX_PYRAMID_EDGES = 4096


def parse_cones(cones: ConeSpec) -> tuple[str, int]:
    """Validate ``cones=``: ``"exact"``, or ``("inner", k)`` / ``("outer", k)`` with an integer ``k``.

    ``k`` is the number of pyramid edges (facets for soft fingers), an integer
    (Python or numpy; not a bool or a float such as ``8.0``) with
    ``3 <= k <= 4096`` (soft contacts need ``k >= 6``).  Raises
    :class:`~graspopt.GraspInputError` naming ``cones`` otherwise.
    """
    if cones == "exact" or cones == ("exact", 0):
        return ("exact", 0)
    if isinstance(cones, str):
        raise GraspInputError(f"cones: unknown value {cones!r}; use 'exact', ('inner', k) or ('outer', k)")
    try:
        kind, k = cones
    except (TypeError, ValueError):
        raise GraspInputError(f"cones: expected 'exact' or (kind, k), got {cones!r}") from None
    if not isinstance(kind, str) or kind not in ("inner", "outer"):
        raise GraspInputError(f"cones: expected ('inner'|'outer', k), got {cones!r}")
    if isinstance(k, bool) or not isinstance(k, numbers.Integral):
        raise GraspInputError(f"cones: the number of pyramid edges k must be an integer, got {k!r}")
    if not MIN_PYRAMID_EDGES <= int(k) <= MAX_PYRAMID_EDGES:
        raise GraspInputError(f"cones: the number of pyramid edges k must be in [{MIN_PYRAMID_EDGES}, "
                              f"{MAX_PYRAMID_EDGES}], got {k!r}")
    return (kind, int(k))
