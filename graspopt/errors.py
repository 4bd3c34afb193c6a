"""Exceptions raised by graspopt.

All input problems raise :class:`GraspInputError`, a :class:`ValueError`
subclass whose message names the offending field (and contact index where
there is one).  An analysis makes up to three attempts at each conic program
(:func:`graspopt.analysis.common.solve_checked`): the requested backend at
default accuracy, the same backend at high accuracy with twice the
iterations (on an equivalent, more robust program where the analysis has
one: the full instead of the kernel form of the force-closure program),
then another installed backend at high accuracy (Clarabel, ECOS or QOCO for
exact cones; Clarabel or HiGHS for pyramids).  When no attempt gives an
answer that passes the numpy check, :class:`SolverError` is raised.
"""

from __future__ import annotations


class GraspInputError(ValueError):
    """Bad user input: the message names the field and, where relevant, the contact."""


class SolverError(RuntimeError):
    """A conic solve failed, or its answer failed the independent numpy check.

    Attributes
    ----------
    status : str
        The last solver status seen.
    backend : str
        The backend that produced it.
    problem : str
        A short description of the program that failed.
    """

    def __init__(self, message: str, *, status: str = "", backend: str = "", problem: str = ""):
        super().__init__(message)
        self.status = status
        self.backend = backend
        self.problem = problem


class BackendUnavailable(GraspInputError):
    """The requested backend is unknown or its package is not installed."""


class MissingDependency(ImportError):
    """A feature needs an optional package that is not installed.

    The message is one line ending in the ``pip install "graspopt[...]"`` command that
    provides it; ``module`` is the missing import name.
    """

    def __init__(self, message: str, *, module: str = ""):
        super().__init__(message, name=module or None)
        self.module = module
