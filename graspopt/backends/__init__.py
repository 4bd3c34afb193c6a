"""Solver backends: each module turns a :class:`~graspopt.program.ConicProgram` into a
:class:`~graspopt.program.ConicSolution` with the same signature::

    solve(program, *, accuracy="default"|"high"|"low", max_iter=200, time_limit=1.0) -> ConicSolution

Direct backends: ``"clarabel"`` (default), ``"qoco"``, ``"ecos"``, ``"scs"``.
Modelling path: ``"cvxpy:<SOLVER>"`` for every conic solver cvxpy has installed.
LP/QP solvers for polyhedral programs only: ``"highs"``, ``"qpsolvers:<name>"``
(e.g. ``"qpsolvers:daqp"``, ``"qpsolvers:osqp"``).  The registry holds whichever
imports succeed.
"""

from __future__ import annotations

import importlib
from typing import Any, Callable

from .._optional import install_hint
from ..errors import BackendUnavailable
from ..program import ConicProgram, ConicSolution

DEFAULT = "clarabel"
_DIRECT = {"clarabel": "clarabel_", "qoco": "qoco_", "ecos": "ecos_", "scs": "scs_", "highs": "highs_"}
_LOADED: dict[str, Callable[..., ConicSolution]] = {}
_FAILED: dict[str, str] = {}
# backends that cannot take second-order cones
LP_ONLY_PREFIXES = ("highs", "qpsolvers:")


def _load(name: str) -> Callable[..., ConicSolution]:
    if name in _LOADED:
        return _LOADED[name]
    if name in _FAILED:
        raise BackendUnavailable(f"backend: {name!r} is not available ({_FAILED[name]})")
    try:
        if name in _DIRECT:
            mod = importlib.import_module(f".{_DIRECT[name]}", __name__)
            fn: Callable[..., ConicSolution] = mod.solve
        elif name.startswith("cvxpy:"):
            from . import cvxpy_
            fn = cvxpy_.solver_for(name.split(":", 1)[1])
        elif name.startswith("qpsolvers:"):
            from . import qpsolvers_
            fn = qpsolvers_.solver_for(name.split(":", 1)[1])
        else:
            raise BackendUnavailable(f"backend: unknown backend {name!r}; available: {available_backends()}")
    except BackendUnavailable:
        raise
    except ImportError as exc:
        missing = exc.name or str(exc)
        _FAILED[name] = f"{missing} is not installed: {install_hint(missing)}"
        raise BackendUnavailable(f"backend: {name!r} is not available ({_FAILED[name]})") from None
    except Exception as exc:  # solver-specific import failures
        _FAILED[name] = f"{type(exc).__name__}: {exc}"
        raise BackendUnavailable(f"backend: {name!r} is not available ({_FAILED[name]})") from None
    _LOADED[name] = fn
    return fn


def get(name: str | None) -> tuple[str, Callable[..., ConicSolution]]:
    """Resolve a backend name (``None`` means the default) to ``(name, solve)``."""
    if name is None:
        name = DEFAULT
    if not isinstance(name, str):
        raise BackendUnavailable(f"backend: expected a string, got {type(name).__name__}")
    return name, _load(name)


def supports_soc(name: str) -> bool:
    return not name.startswith(LP_ONLY_PREFIXES)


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
            _load(n)
        except BackendUnavailable:
            continue
        if conic_only and not supports_soc(n):
            continue
        out.append(n)
    return out


def solve(program: ConicProgram, backend: str | None = None, **kwargs: Any) -> ConicSolution:
    """Solve ``program`` once with ``backend`` (no retry; see :mod:`graspopt.analysis.common`)."""
    _, fn = get(backend)
    return fn(program, **kwargs)
