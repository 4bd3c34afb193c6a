"""One BLAS thread for graspopt's own small linear algebra.

graspopt's matrices are tiny (6 x 3m wrench bases, kernels and Gram matrices of a few hundred entries).
Multithreaded BLAS/LAPACK (OpenBLAS by default in numpy and scipy wheels) splits even those across
threads, and waking the pool costs far more than the arithmetic, most of all on a loaded machine
(``benchmarks/results/bench_scaling.md`` has the figures).  :func:`single_threaded` pins the BLAS
libraries loaded in the process to one thread while graspopt works and restores them afterwards.

The limit is process-wide (BLAS libraries have no per-thread setting), so it is reference-counted:
the first graspopt call to enter sets it, the last one to leave restores the previous counts, and
calls from several threads at once never restore too early.  Other code that runs BLAS in other threads
meanwhile also runs on one BLAS thread.  Set ``GRASPOPT_BLAS_THREADS=keep`` to leave BLAS alone.

OpenBLAS is driven through its own ``openblas_set_num_threads``, which is far cheaper per switch than
threadpoolctl's context manager; other libraries (MKL, BLIS) go through threadpoolctl.
"""

from __future__ import annotations

import contextlib
import ctypes
import functools
import itertools
import os
import threading
from typing import Any, Callable, Iterator, ParamSpec, TypeVar

#: contacts from which the analyses pin BLAS: below this every array is too small for BLAS to thread
MIN_CONTACTS = 8

_lock = threading.Lock()
_depth = 0
_saved: list[int] = []
_libs: list[tuple[Callable[[], int], Callable[[int], Any]]] | None = None


def _find_libs() -> list[tuple[Callable[[], int], Callable[[int], Any]]]:
    """(get, set) thread-count functions of every BLAS library loaded (found once)."""
    if os.environ.get("GRASPOPT_BLAS_THREADS", "").lower() == "keep":
        return []
    try:
        from threadpoolctl import ThreadpoolController
    except ImportError:  # pragma: no cover - a core dependency
        return []
    import numpy  # noqa: F401  (load the BLAS libraries numpy and scipy link)
    import scipy.linalg  # noqa: F401

    out: list[tuple[Callable[[], int], Callable[[int], Any]]] = []
    for lc in ThreadpoolController().lib_controllers:
        if lc.user_api != "blas":
            continue
        fns = None
        if lc.internal_api == "openblas":
            try:
                lib = ctypes.CDLL(lc.filepath)
            except OSError:
                lib = None
            for pre, suf in itertools.product(("", "scipy_"), ("", "64_", "_64")):
                get = getattr(lib, f"{pre}openblas_get_num_threads{suf}", None)
                put = getattr(lib, f"{pre}openblas_set_num_threads{suf}", None)
                if get is not None and put is not None:
                    put.argtypes = [ctypes.c_int]
                    fns = (get, put)
                    break
        if fns is None:  # MKL, BLIS, ...: threadpoolctl's own controller
            fns = (lambda lc=lc: int(lc.get_num_threads() or 1), lc.set_num_threads)
        out.append(fns)
    return out


@contextlib.contextmanager
def single_threaded(active: bool = True) -> Iterator[None]:
    """Run the block with one BLAS thread (see the module docstring); a no-op when not ``active``."""
    global _depth, _libs, _saved
    if not active:
        yield
        return
    with _lock:
        if _libs is None:
            _libs = _find_libs()
        if _depth == 0:
            _saved = [int(get()) for get, _ in _libs]
            for (_, put), n in zip(_libs, _saved):
                if n != 1:
                    put(1)
        _depth += 1
    try:
        yield
    finally:
        with _lock:
            _depth -= 1
            if _depth == 0:
                for (_, put), n in zip(_libs, _saved):
                    if n != 1:
                        put(n)


def blas_threads() -> list[int]:
    """Current thread counts of the BLAS libraries graspopt controls (for tests and diagnostics)."""
    global _libs
    with _lock:
        if _libs is None:
            _libs = _find_libs()
        return [int(get()) for get, _ in _libs]


P = ParamSpec("P")
R = TypeVar("R")


def pinned(min_contacts: int = MIN_CONTACTS) -> Callable[[Callable[P, R]], Callable[P, R]]:
    """Decorator: run a public function under :func:`single_threaded`.

    The first argument's ``m`` (number of contacts, for a :class:`~graspopt.Grasp`) decides: grasps
    with fewer than ``min_contacts`` contacts run unpinned (their arrays are too small for BLAS to
    start threads, and switching costs a few microseconds); ``min_contacts=0`` always pins.
    """
    def deco(fn: Callable[P, R]) -> Callable[P, R]:
        @functools.wraps(fn)
        def wrapper(*args: P.args, **kwargs: P.kwargs) -> R:
            if min_contacts > 0:
                m = getattr(args[0], "m", None) if args else None
                if not isinstance(m, int) or m < min_contacts:
                    return fn(*args, **kwargs)
            with single_threaded():
                return fn(*args, **kwargs)
        return wrapper
    return deco
