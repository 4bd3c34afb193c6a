"""The one rule for numeric input: real numbers only, with the offending field named.

Every public entry point reads numbers through :func:`as_float_array`, :func:`as_float` or
:func:`as_int`, so that strings (``"0.5"`` too), bytes, booleans, complex numbers and ``None`` are
refused with a :class:`~graspopt.GraspInputError` instead of being converted or crashing later.
"""

from __future__ import annotations

import numbers
from itertools import chain
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .errors import GraspInputError

_REAL_KINDS = frozenset("iuf")
_F64 = np.dtype(np.float64)
_chain = chain.from_iterable
_BOOL_TYPES = frozenset((bool, np.bool_))
_KIND_WORDS = {"b": "booleans", "c": "complex numbers", "U": "strings", "S": "bytes", "M": "datetimes",
               "m": "timedeltas", "V": "raw records"}


def _short(value: object, limit: int = 60) -> str:
    r = repr(value)
    return r if len(r) <= limit else r[:limit - 3] + "..."


def _holds_bool(seq: list[Any] | tuple[Any, ...], ndim: int) -> bool:
    """Whether a list that numpy read as ``ndim``-D numbers has a boolean anywhere (C-level scan for 1-D/2-D)."""
    if ndim == 1:
        return not _BOOL_TYPES.isdisjoint(map(type, seq))
    if ndim == 2:
        return not _BOOL_TYPES.isdisjoint(map(type, _chain(seq)))
    return _bool_row(seq) >= 0


def _bool_row(seq: list[Any] | tuple[Any, ...]) -> int:
    """Index of the first entry of a (nested) list that is or holds a boolean, else -1."""
    for i, x in enumerate(seq):
        t = type(x)
        if t is float or t is int:
            continue
        if (t is bool or t is np.bool_ or ((t is list or t is tuple) and _bool_row(x) >= 0)
                or (isinstance(x, np.ndarray) and x.dtype.kind == "b")):
            return i
    return -1


def _not_numbers(value: object, arr: NDArray[Any], field: str) -> GraspInputError:
    if arr.ndim == 0:
        return GraspInputError(f"{field}: must be a number, got {_short(value)} ({type(value).__name__})")
    return GraspInputError(f"{field}: must be numbers, got {_KIND_WORDS.get(arr.dtype.kind, 'non-numbers')} "
                           f"({_short(value)})")


def as_float_array(value: ArrayLike, field: str) -> NDArray[np.float64]:
    """``value`` as a float64 array, accepting real numbers only (the one rule for numeric input).

    Accepted: Python ints and floats, numpy integer and floating scalars and
    arrays, and (nested) lists or tuples of them; object arrays whose
    entries are all real numbers.  Rejected with a
    :class:`~graspopt.GraspInputError` that starts with ``field``: strings
    and bytes (``"0.5"`` too), booleans (also one inside a list of numbers),
    complex numbers, ``None`` and other non-numbers, and ragged lists.

    Shapes and finiteness are left to the caller.  The result is ``value``
    itself when that is already a float64 array: copy it before freezing or
    writing into it.
    """
    # mypy does not narrow ``value`` through the saved ``t = type(value)``; the ignores below (no casts) keep
    # this hot path exactly as fast as it was
    t = type(value)
    arr: NDArray[Any]
    if t is np.ndarray:                               # fast path: numeric numpy input
        dt = value.dtype  # type: ignore[union-attr]  # value is an ndarray here
        if dt is _F64:
            return value  # type: ignore[return-value]  # a float64 ndarray here
        kind = dt.kind
        if kind in _REAL_KINDS:
            return value.astype(np.float64)  # type: ignore[union-attr, no-any-return]  # value is an ndarray here
        arr = value  # type: ignore[assignment]  # value is an ndarray here
    else:
        try:
            arr = np.asarray(value)
        except (TypeError, ValueError, OverflowError) as exc:
            raise GraspInputError(f"{field}: cannot be read as an array of numbers ({exc})") from None
        dt = arr.dtype
        kind = dt.kind
        if kind in _REAL_KINDS:
            # numpy reads [0.5, True] as [0.5, 1.0]; ArrayLike does hold lists and tuples (mypy thinks not)
            if ((t is list or t is tuple)  # type: ignore[comparison-overlap]
                    and _holds_bool(value, arr.ndim)):  # type: ignore[arg-type]  # value is a list or tuple here
                i = _bool_row(value)  # type: ignore[arg-type]  # value is a list or tuple here
                x = value[i]  # type: ignore[index]  # value is a list or tuple here
                what = (f"a number, got {_short(x)} ({type(x).__name__})" if isinstance(x, (bool, np.bool_))
                        else f"numbers, got {_short(x)}")
                raise GraspInputError(f"{field}[{i}]: must be {what}")
            return arr if dt is _F64 else arr.astype(np.float64)
    if kind == "O":
        for k, x in enumerate(arr.flat):              # object arrays only: rare, not a hot path
            if isinstance(x, (bool, np.bool_)) or not isinstance(x, numbers.Real):
                where = field if arr.ndim == 0 else f"{field}[{np.unravel_index(k, arr.shape)[0]}]"
                raise GraspInputError(f"{where}: must be a number, got {_short(x)} ({type(x).__name__})")
        try:
            return arr.astype(np.float64)
        except (OverflowError, TypeError, ValueError) as exc:
            raise GraspInputError(f"{field}: cannot be read as numbers ({exc})") from None
    raise _not_numbers(value, arr, field)


def as_float(value: object, field: str) -> float:
    """One real number (Python int/float, numpy integer/floating scalar or 0-d array); see :func:`as_float_array`."""
    t = type(value)
    if t is float:
        return value  # type: ignore[return-value]
    if t is not int:
        arr = as_float_array(value, field)  # type: ignore[arg-type]
        if arr.ndim != 0:
            raise GraspInputError(f"{field}: must be a number, got {_short(value)}")
        return float(arr)
    try:
        return float(value)  # type: ignore[arg-type]
    except OverflowError:
        raise GraspInputError(f"{field}: {_short(value)} is too large for a float") from None


def as_int(value: object, field: str, lo: int, hi: int | None = None) -> int:
    """One integer in ``[lo, hi]`` (Python or numpy integer; booleans, floats and strings are refused)."""
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < lo \
            or (hi is not None and value > hi):
        span = f"in [{lo}, {hi}]" if hi is not None else f">= {lo}"
        raise GraspInputError(f"{field}: must be an integer {span}, got {_short(value)}")
    return int(value)
