"""The common case of :meth:`graspopt.Grasp.from_arrays` in a few fused numpy operations.

:func:`fast_fields` takes one contact model for every contact, no ``mu2``, and friction and torsion
given as a number or one per contact.  It tests *sufficient* conditions for every check of
:func:`graspopt._grasp_input.checked_fields` with a handful of whole-array operations (the maximum
of ``|p|`` is finite only if every point is; a normal's length is finite only if the normal is; the
largest pairwise difference of the scaled points is their largest coordinate range) and returns
exactly the fields those checks return, bit for bit, or None when a condition fails or the input is
of another kind.  Then :func:`~graspopt._grasp_input.checked_fields` runs and, for bad input, names
the field and contact.  The only errors raised here are those of the number conversions and of
:func:`~graspopt._grasp_input.tangents`, each after every check that precedes it there has passed,
so they are the ones the per-field checks would raise.
"""

from __future__ import annotations

import math
from typing import Sequence

import numpy as np
from numpy import count_nonzero
from numpy.typing import ArrayLike, NDArray

from ._grasp_input import COINCIDENT_RTOL, MU_ZERO, UNIT_RTOL, Fields, tangents
from ._numbers import as_float_array
from .cones.models import MODELS as _REGISTRY, ContactModel, _check_elliptic, _check_soft

# points within 1e300 / m of the origin: the centroid's sum cannot overflow (the per-field path rescales)
_EXTENT_LIMIT = 1e300
_INF = math.inf
_TINY = 5e-324   # the least positive float: x >= _TINY is x > 0


def _constant(x: float) -> NDArray[np.float64]:
    """A read-only 0-d array: numpy takes it as an operand faster than a Python float (same results)."""
    out = np.array(x)
    out.setflags(write=False)
    return out


_ONE, _UNIT_RTOL, _SHORTEST, _INF_0D = _constant(1.0), _constant(UNIT_RTOL), _constant(1e-12), _constant(_INF)


def fast_fields(points: ArrayLike, normals: ArrayLike, mu: ArrayLike, model: str | Sequence[str],
                torsion: ArrayLike, reference: ArrayLike | None, mu2: ArrayLike | None,
                tangent: ArrayLike | None) -> Fields | None:
    """The fields of a valid grasp in the common case, else None (see the module docstring)."""
    if mu2 is not None:
        return None
    pts = as_float_array(points, "points")
    nrm = as_float_array(normals, "normals")
    shape = pts.shape
    if len(shape) != 2 or shape[0] == 0 or shape[1] not in (2, 3) or nrm.shape != shape:
        return None
    m, d = shape
    extent = float(np.maximum.reduce(np.abs(pts), axis=None))   # NaN or inf unless every point is finite
    if not extent < _EXTENT_LIMIT / m or (extent == 0.0 and m > 1):
        return None
    unit = _unit_normals(nrm, normals)
    if unit is None:
        return None
    spec = _uniform_model(model, m, d)
    if spec is None:
        return None
    mus = _friction(mu, m)
    if mus is None:
        return None
    tors = _torsion(torsion, m, spec)
    if tors is None:
        return None
    tan = None if tangent is None else tangents(tangent, unit)
    if pts is points or pts.base is not None:
        pts = pts.copy()   # the grasp freezes its arrays: never the caller's memory
    ref = _reference(reference, pts)
    if ref is None:
        return None
    span = _spread(pts, extent)
    if span is None:
        return None
    if span < 0.0:   # one contact
        return Fields(pts, unit, mus, (spec.name,) * m, tors, ref, mus, tan, extent, None, None)
    reach = span if reference is None else float(np.abs(pts - ref).max())
    return Fields(pts, unit, mus, (spec.name,) * m, tors, ref, mus, tan, extent, span, reach)


def _unit_normals(nrm: NDArray[np.float64], given: object) -> NDArray[np.float64] | None:
    """The unit normals (kept bit for bit when all are unit within UNIT_RTOL), or None (non-finite, too short)."""
    m = nrm.shape[0]
    length = np.sqrt(np.add.reduce(nrm * nrm, axis=1))   # the arithmetic of the per-field check, bit for bit
    dev = np.abs(length - _ONE)          # NaN or inf unless the normal is finite
    if count_nonzero(dev <= _UNIT_RTOL) == m:
        return nrm.copy() if nrm is given or nrm.base is not None else nrm
    if count_nonzero(dev < _INF_0D) == m and count_nonzero(length >= _SHORTEST) == m:
        out: NDArray[np.float64] = nrm / length[:, None]
        return out
    return None


def _uniform_model(model: str | Sequence[str], m: int, d: int) -> ContactModel | None:
    """The one registered model of every contact (allowed in ``d`` dimensions) whose check holds when
    ``mu2 = mu`` and the torsion test of :func:`_torsion` passes, else None."""
    if isinstance(model, str):
        name: object = model
    elif type(model) is tuple or type(model) is list:
        if len(model) != m or not isinstance(model[0], str) or model.count(model[0]) != m:
            return None
        name = model[0]
    else:
        return None
    spec = _REGISTRY.get(name) if isinstance(name, str) else None
    if spec is None or (d == 2 and spec.planar is None):
        return None
    if spec.check is not None and spec.check is not _check_soft and spec.check is not _check_elliptic:
        return None   # a check this path does not know: the per-field path runs it
    return spec


def _numbers(value: ArrayLike, m: int, field: str) -> tuple[float, NDArray[np.float64] | None] | None:
    """``(the number, None)`` or ``(NaN, array (m,))`` for a per-contact value, None for another shape."""
    t = type(value)
    if t is float or t is np.float64:
        return float(value), None  # type: ignore[arg-type]  # a float here
    arr = as_float_array(value, field)
    if arr.ndim == 0:
        return float(arr), None
    if arr.shape != (m,):
        return None
    return math.nan, arr


def _at_least(arr: NDArray[np.float64], low: float) -> bool:
    """Whether every entry is finite and >= low (counts: cheaper than reductions on a few numbers)."""
    m = arr.shape[0]
    return bool(count_nonzero(arr >= low) == m and count_nonzero(arr < _INF_0D) == m)


def _friction(mu: ArrayLike, m: int) -> NDArray[np.float64] | None:
    """Friction coefficients, those below MU_ZERO set to 0, or None unless all are finite and >= 0."""
    got = _numbers(mu, m, "mu")
    if got is None:
        return None
    v, arr = got
    if arr is None:
        if not 0.0 <= v < _INF:
            return None
        out = np.empty(m)
        out.fill(v if v >= MU_ZERO else 0.0)
        return out
    if _at_least(arr, MU_ZERO):
        copied: NDArray[np.float64] = arr.copy()
        return copied
    if _at_least(arr, 0.0):
        return np.where(arr < MU_ZERO, 0.0, arr)
    return None


def _torsion(torsion: ArrayLike, m: int, spec: ContactModel) -> NDArray[np.float64] | None:
    """Torsional lengths (finite, >= 0; > 0 for soft fingers), zero for models that do not read them."""
    got = _numbers(torsion, m, "torsion")
    if got is None:
        return None
    v, arr = got
    positive = spec.check is _check_soft
    if arr is None:
        if not (0.0 < v < _INF if positive else 0.0 <= v < _INF):
            return None
    elif not _at_least(arr, _TINY if positive else 0.0):
        return None
    if "torsion" not in spec.parameters:
        return np.zeros(m)
    if arr is None:
        out = np.empty(m)
        out.fill(v)
        return out
    copied: NDArray[np.float64] = arr.copy()
    return copied


def _reference(reference: ArrayLike | None, pts: NDArray[np.float64]) -> NDArray[np.float64] | None:
    """The given reference point (copied) or the centroid, as ``pts.mean(axis=0)`` computes it; None if bad."""
    m, d = pts.shape
    if reference is None:
        ref: NDArray[np.float64] = np.add.reduce(pts, axis=0)   # finite: |p_ij| < 1e300 / m
        ref /= m
        return ref
    ref = as_float_array(reference, "reference")
    if ref.shape != (d,) or not float(np.maximum.reduce(np.abs(ref))) < _INF:
        return None
    copied: NDArray[np.float64] = ref.copy()
    return copied


def _spread(pts: NDArray[np.float64], extent: float) -> float | None:
    """The largest coordinate range (-1 for one contact) when no two contacts are near each other, else None.

    In units of the extent like :func:`graspopt._grasp_input.check_coincident`: the largest of the
    differences ``u_ia - u_ja`` is ``max_a (max_i u_ia - min_j u_ja)`` exactly (rounding is monotone),
    and squared distances above twice the square of its threshold are distances above it.
    """
    m = pts.shape[0]
    if m == 1:
        return -1.0
    u = pts / extent
    diff = u[:, None, :] - u
    span = float(np.maximum.reduce(diff, axis=None))
    limit = COINCIDENT_RTOL * max(span, 1.0)
    np.multiply(diff, diff, out=diff)
    # the diagonal (0) is within the limit: exactly m entries are when no two contacts are close
    if count_nonzero(np.add.reduce(diff, axis=2) <= 2.0 * limit * limit) != m:
        return None
    return span * extent
