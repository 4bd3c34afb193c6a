"""Line numbers of the tables and keys of a problem file, for error messages.

A problem file has already been parsed by :mod:`tomllib` when an error is
reported, so this needs no TOML grammar: it finds the lines that start a
statement (not inside a multi-line string, array or inline table) and reads
the ``[table]``, ``[[array]]`` header or the (dotted) ``key =`` at the
start of each.  An error inside a value (an array element, a key of an
inline table) is reported on the line of the key that holds the value.
"""

from __future__ import annotations

import re
import sys
from dataclasses import dataclass
from typing import Iterator, Mapping

from .schema import FieldPath

if sys.version_info >= (3, 11):
    import tomllib
else:  # Python 3.10: the same parser, as a package (a core dependency there)
    import tomli as tomllib

# Strings and comments are single tokens (so nothing inside them counts), brackets change the nesting depth,
# and a newline at depth 0 ends a statement.  Multi-line strings come first: '''x''' is not three strings.
_TOKEN = re.compile(r'''"""(?:\\.|[^\\])*?"""|\'\'\'.*?\'\'\'|"(?:\\.|[^"\\\n])*"|'[^'\n]*'|\#[^\n]*|[\[\]{}]|\n''',
                    re.S)
_KEY_PART = r'''(?:[A-Za-z0-9_-]+|"(?:\\.|[^"\\])*"|'[^']*')'''
_DOTTED_KEY = rf"{_KEY_PART}(?:[ \t]*\.[ \t]*{_KEY_PART})*"
_STATEMENT = re.compile(rf"[ \t]*(?:(?P<aot>\[\[)[ \t]*(?P<aot_key>{_DOTTED_KEY})[ \t]*\]\]"
                        rf"|\[[ \t]*(?P<table_key>{_DOTTED_KEY})[ \t]*\]"
                        rf"|(?P<key>{_DOTTED_KEY})[ \t]*=)")


def statement_lines(text: str) -> Iterator[tuple[int, str]]:
    """``(line number, text)`` of every line that starts a statement (1-based)."""
    starts = [1]
    depth = 0
    line = 1
    for tok in _TOKEN.finditer(text):
        t = tok.group()
        if t == "\n":
            line += 1
            if depth == 0:
                starts.append(line)
        elif t in "[{":
            depth += 1
        elif t in "]}":
            depth = max(depth - 1, 0)
        else:
            line += t.count("\n")  # a multi-line string: the lines it spans start nothing
    lines = text.split("\n")
    return ((n, lines[n - 1]) for n in starts)


def split_key(key: str) -> tuple[str, ...]:
    """The parts of a (valid) dotted TOML key: ``a."b.c".d`` -> ``("a", "b.c", "d")``."""
    parts = []
    for part in re.findall(_KEY_PART, key):
        if part.startswith('"'):
            part = tomllib.loads(f"k = {part}")["k"]   # escapes decoded the way TOML does
        elif part.startswith("'"):
            part = part[1:-1]
        parts.append(part)
    return tuple(parts)


@dataclass(frozen=True)
class KeyLines:
    """The line of each table and key of a TOML text, by field path.

    Paths are tuples of keys and array indices: ``("contacts", 2, "mu")`` is
    the ``mu`` key of the third ``[[contacts]]`` table.  A dotted key also
    records its prefixes (``expect.margin = ...`` records ``expect`` too).
    """

    lines: Mapping[FieldPath, int]

    @classmethod
    def of(cls, text: str) -> KeyLines:
        """Locate the headers and keys of ``text`` (a syntactically valid TOML document)."""
        found: dict[FieldPath, int] = {}
        counts: dict[FieldPath, int] = {}   # [[array]] tables seen so far, by the array's path
        table: FieldPath = ()
        for line, content in statement_lines(text):
            m = _STATEMENT.match(content)
            if m is None:
                continue
            if m.group("key") is not None:
                _record(found, table, split_key(m.group("key")), line)
                continue
            keys = split_key(m.group("aot_key") or m.group("table_key"))
            table = _table_path(keys, counts, new_element=m.group("aot") is not None)
            _record(found, (), table, line)
        return cls(found)

    def line_of(self, path: FieldPath) -> int:
        """Line of the longest recorded prefix of ``path`` (1 if none: the file as a whole)."""
        for k in range(len(path), 0, -1):
            if path[:k] in self.lines:
                return self.lines[path[:k]]
        return 1


def _record(found: dict[FieldPath, int], table: FieldPath, keys: FieldPath, line: int) -> None:
    """Record ``table + keys`` and the prefixes ``keys`` adds at ``line`` (first occurrence wins)."""
    for k in range(1, len(keys) + 1):
        found.setdefault(table + keys[:k], line)


def _table_path(keys: tuple[str, ...], counts: dict[FieldPath, int], new_element: bool) -> FieldPath:
    """The field path of a table header: array-of-tables names get the index of their latest element.

    ``new_element`` (an ``[[array]]`` header) appends one more element to the
    array named by the full key.
    """
    path: FieldPath = ()
    for n, key in enumerate(keys):
        path += (key,)
        if new_element and n == len(keys) - 1:
            counts[path] = counts.get(path, 0) + 1
        if path in counts:
            path += (counts[path] - 1,)
    return path
