"""Output files: checked before any work starts, written atomically.

A result file is either complete or absent: it is written to a temporary file in the same folder and
moved into place with ``os.replace``; the temporary file is removed on any error, Ctrl-C included.
"""

from __future__ import annotations

import os
import secrets
from typing import IO, Any, Callable

from .errors import GraspInputError


def check_output_file(path: Any, field: str = "path") -> str:
    """``path`` as a string after checking that a file can be written there (nothing is created).

    Raises
    ------
    GraspInputError
        Not a path, names an existing folder, or its folder is missing or not writable.
    """
    if not isinstance(path, (str, os.PathLike)):
        raise GraspInputError(f"{field}: expected a file name, got {type(path).__name__}")
    p: str = os.fsdecode(os.fspath(path))
    if not p or p.endswith(("/", os.sep)) or os.path.isdir(p):
        raise GraspInputError(f"{field}: {p!r} is a folder; give a file name")
    folder = os.path.dirname(os.path.abspath(p))
    if not os.path.isdir(folder):
        raise GraspInputError(f"{field}: folder {folder!r} does not exist")
    if not os.access(folder, os.W_OK):
        raise GraspInputError(f"{field}: folder {folder!r} is not writable")
    if os.path.exists(p) and not os.access(p, os.W_OK):
        raise GraspInputError(f"{field}: {p!r} is not writable")
    return p


def check_output_folder(path: Any, field: str = "out") -> str:
    """``path`` as a string after checking that it is, or can become, a writable folder."""
    if not isinstance(path, (str, os.PathLike)):
        raise GraspInputError(f"{field}: expected a folder name, got {type(path).__name__}")
    p: str = os.fsdecode(os.fspath(path))
    if os.path.exists(p) and not os.path.isdir(p):
        raise GraspInputError(f"{field}: {p!r} exists and is not a folder")
    probe = p
    while not os.path.isdir(probe):           # the nearest existing ancestor must be writable
        parent = os.path.dirname(os.path.abspath(probe))
        if parent == os.path.abspath(probe):
            break
        probe = parent
    if not os.access(probe, os.W_OK):
        raise GraspInputError(f"{field}: cannot create or write to {p!r}")
    return p


def atomic_write(path: str, write: Callable[[IO[Any]], object], *, binary: bool = False) -> str:
    """Call ``write(file)`` on a temporary file beside ``path``, then move it to ``path``."""
    path = check_output_file(path)
    folder, base = os.path.split(os.path.abspath(path))
    tmp = os.path.join(folder, f".{base}.{secrets.token_hex(4)}.part")
    try:
        fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666)     # permissions as the umask allows
        fh: IO[Any]
        with (os.fdopen(fd, "wb") if binary else os.fdopen(fd, "w", encoding="utf-8")) as fh:
            write(fh)
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        raise
    return path
