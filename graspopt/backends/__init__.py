"""Solver backends: each module turns a :class:`~graspopt.program.ConicProgram` into a
:class:`~graspopt.program.ConicSolution` with the same signature::

    solve(program, *, accuracy="default"|"high"|"low", max_iter=200, time_limit=1.0) -> ConicSolution

and declares what it is in a :class:`~graspopt.backends.capabilities.BackendInfo` (:func:`info`):
the cones it takes, first-order or not, whether its duals are accurate on quadratic
objectives, whether it detects infeasibility, its tolerances.  Each maps its solver's raw
statuses onto :class:`~graspopt.program.Status`.

Direct backends: ``"clarabel"`` (default), ``"qoco"``, ``"ecos"``, ``"scs"``.
Modelling path: ``"cvxpy:<SOLVER>"`` for every conic solver cvxpy has installed.
LP/QP solvers for polyhedral programs only: ``"highs"``, ``"qpsolvers:<name>"``
(e.g. ``"qpsolvers:daqp"``, ``"qpsolvers:osqp"``).  The registry holds whichever
imports succeed.
"""

from __future__ import annotations

import importlib
from dataclasses import dataclass
from typing import Any, Callable

from .._caches import BoundedCache, lru
from .._optional import install_hint
from ..errors import BackendUnavailable
from ..program import ConicProgram, ConicSolution
from .capabilities import BackendInfo

__all__ = ["DEFAULT", "Backend", "BackendInfo", "get", "info", "supports_soc", "available_backends", "solve"]

DEFAULT = "clarabel"
_DIRECT = {"clarabel": "clarabel_", "qoco": "qoco_", "ecos": "ecos_", "scs": "scs_", "highs": "highs_"}


@dataclass(frozen=True, eq=False)
class Backend:
    """A loaded backend: its declaration and its ``solve`` function."""

    info: BackendInfo
    solve: Callable[..., ConicSolution]


# names that did not import, with the reason (bounded: names come from users); the names that did
# are remembered by _load's lru cache (a lookup on every solve, so the cheapest thread-safe map)
_FAILED: BoundedCache[str] = BoundedCache("unavailable backends", 256)


def _import(name: str) -> Backend:
    if name in _DIRECT:
        mod = importlib.import_module(f".{_DIRECT[name]}", __name__)
        return Backend(mod.INFO, mod.solve)
    if name.startswith("cvxpy:"):
        from . import cvxpy_
        solver = name.split(":", 1)[1]
        solve = cvxpy_.solver_for(solver)   # ValueError for a solver it does not offer
        return Backend(cvxpy_.info_for(solver), solve)
    if name.startswith("qpsolvers:"):
        from . import qpsolvers_
        solver = name.split(":", 1)[1]
        solve = qpsolvers_.solver_for(solver)   # ValueError for a solver qpsolvers does not have
        return Backend(qpsolvers_.info_for(solver), solve)
    raise BackendUnavailable(f"backend: unknown backend {name!r}; available: {available_backends()}")


@lru("loaded backends", 256)
def _load(name: str | None) -> Backend:
    """The backend called ``name`` (``None``: the default), imported once; a failure raises every time.

    Cached by name, so the public functions below cost one lookup; an unhashable ``name`` makes the
    cache raise ``TypeError`` (see :func:`_backend`).
    """
    if name is None:
        return _load(DEFAULT)
    if not isinstance(name, str):
        raise BackendUnavailable(f"backend: expected a string, got {type(name).__name__}")
    reason: str | None = _FAILED.get(name)
    if reason is None:
        try:
            return _import(name)
        except BackendUnavailable:
            raise
        except ImportError as exc:
            missing = exc.name or str(exc)
            reason = _FAILED.put(name, f"{missing} is not installed: {install_hint(missing)}")
        except Exception as exc:  # solver-specific import failures
            reason = _FAILED.put(name, f"{type(exc).__name__}: {exc}")
    raise BackendUnavailable(f"backend: {name!r} is not available ({reason})") from None


def _backend(name: str | None) -> Backend:
    try:
        return _load(name)
    except TypeError:  # an unhashable name (the cache cannot look it up)
        raise BackendUnavailable(f"backend: expected a string, got {type(name).__name__}") from None


def get(name: str | None) -> tuple[str, Callable[..., ConicSolution]]:
    """Resolve a backend name (``None`` means the default) to ``(name, solve)``."""
    b = _backend(name)
    return b.info.name, b.solve


def info(name: str | None) -> BackendInfo:
    """What backend ``name`` (``None``: the default) is.

    Raises :class:`~graspopt.errors.BackendUnavailable` if it does not load.
    """
    return _backend(name).info


def supports_soc(name: str) -> bool:
    """Whether backend ``name`` takes second-order cones (exact friction cones)."""
    return _backend(name).info.supports_soc


def available_backends(*, conic_only: bool = False) -> list[str]:
    """Names of the backends that import on this machine.

    Parameters
    ----------
    conic_only : bool
        Only those that take second-order cones (exact friction cones).
    """
    names = list(_DIRECT)
    try:
        from . import cvxpy_
        names += [f"cvxpy:{s}" for s in cvxpy_.installed_conic_solvers()]
    except Exception:
        pass
    try:
        from . import qpsolvers_
        names += [f"qpsolvers:{s}" for s in qpsolvers_.installed_solvers()]
    except Exception:
        pass
    out = []
    for n in names:
        try:
            b = _load(n)
        except BackendUnavailable:
            continue
        if conic_only and not b.info.supports_soc:
            continue
        out.append(n)
    return out


def solve(program: ConicProgram, backend: str | None = None, **kwargs: Any) -> ConicSolution:
    """Solve ``program`` once with ``backend`` (no retry; see :mod:`graspopt.analysis.common`)."""
    return _backend(backend).solve(program, **kwargs)
