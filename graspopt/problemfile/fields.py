"""Typed reads of the fields of a problem file, with errors naming the file, the line and the field."""

from __future__ import annotations

import difflib
import math
from functools import cached_property
from typing import Any, NoReturn, Sequence

from .locate import KeyLines
from .schema import FieldPath, ProblemFileError, field_name


class FieldReader:
    """The file being validated: typed reads of its fields, and failures naming file, line and field.

    Every method takes the value and its field path, and returns the value
    checked (or raises :class:`ProblemFileError`).
    """

    def __init__(self, path: str, text: str):
        self.path = path
        self.text = text

    @cached_property
    def _key_lines(self) -> KeyLines:
        return KeyLines.of(self.text)   # located only when a message needs a line

    def fail(self, fpath: FieldPath, message: str) -> NoReturn:
        """Raise :class:`ProblemFileError` for the field at ``fpath``."""
        raise ProblemFileError(self.path, self._key_lines.line_of(fpath), field_name(fpath), message)

    # ---------------------------------------------------------- typed readers
    def table(self, value: Any, fpath: FieldPath, allowed: Sequence[str],
              required: Sequence[str] = ()) -> dict[str, Any]:
        if not isinstance(value, dict):
            self.fail(fpath, f"expected a table, got {describe(value)}")
        for key in value:
            if key not in allowed:
                close = difflib.get_close_matches(key, allowed, n=1)
                hint = f" (did you mean {close[0]!r}?)" if close else ""
                self.fail(fpath + (key,), f"unknown field {key!r}{hint}; allowed here: {', '.join(allowed)}")
        for key in required:
            if key not in value:
                self.fail(fpath + (key,), "missing required field")
        return value

    def string(self, value: Any, fpath: FieldPath, choices: Sequence[str] | None = None) -> str:
        if not isinstance(value, str):
            self.fail(fpath, f"expected a string, got {describe(value)}")
        if choices is not None and value not in choices:
            close = difflib.get_close_matches(value, choices, n=1)
            hint = f" (did you mean {close[0]!r}?)" if close else ""
            self.fail(fpath, f"unknown value {value!r}{hint}; use one of {', '.join(map(repr, choices))}")
        return value

    def boolean(self, value: Any, fpath: FieldPath) -> bool:
        if not isinstance(value, bool):
            self.fail(fpath, f"expected true or false, got {describe(value)}")
        return value

    def number(self, value: Any, fpath: FieldPath, *, minimum: float | None = None, positive: bool = False,
               allow_inf: bool = False) -> float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            self.fail(fpath, f"expected a number, got {describe(value)}")
        x = float(value)
        if math.isnan(x) or (math.isinf(x) and not allow_inf):
            self.fail(fpath, f"must be finite, got {x}")
        if positive and not x > 0:
            self.fail(fpath, f"must be > 0, got {x}")
        if minimum is not None and x < minimum:
            self.fail(fpath, f"must be >= {minimum}, got {x}")
        return x

    def vector(self, value: Any, fpath: FieldPath, length: int | None = None, what: str = "") -> tuple[float, ...]:
        if not isinstance(value, list):
            self.fail(fpath, f"expected an array of numbers, got {describe(value)}")
        if length is not None and len(value) != length:
            self.fail(fpath, f"expected {length} numbers{what}, got {len(value)}")
        return tuple(self.number(v, fpath + (k,)) for k, v in enumerate(value))


def describe(value: Any) -> str:
    """A value's type and value, for messages: ``string 'x'``, ``an array of 2``."""
    if isinstance(value, bool):
        return f"boolean {str(value).lower()}"
    if isinstance(value, (int, float)):
        return f"number {value!r}"
    if isinstance(value, str):
        return f"string {value!r}"
    if isinstance(value, list):
        return f"an array of {len(value)}"
    if isinstance(value, dict):
        return "a table"
    return type(value).__name__
