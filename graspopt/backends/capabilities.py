"""What a backend is: :class:`BackendInfo`, declared once by every backend module.

The registry (:func:`graspopt.backends.info`) answers every capability question from
these declarations: which cones a backend takes, whether it is a first-order method
(looser tolerances, looser agreement), whether its duals are accurate on quadratic
objectives, whether the solver detects infeasibility itself, and the tolerances it
runs with at each ``accuracy`` level.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Mapping

from ..errors import GraspInputError

ACCURACY_LEVELS = ("default", "high", "low")

#: interior-point and active-set tolerances per ``accuracy``
INTERIOR_POINT_TOL: Mapping[str, float] = MappingProxyType({"default": 1e-8, "high": 1e-10, "low": 1e-5})
#: first-order (SCS, OSQP) tolerances per ``accuracy``
FIRST_ORDER_TOL: Mapping[str, float] = MappingProxyType({"default": 1e-7, "high": 1e-9, "low": 1e-4})
#: accepted scale-free certificate violation per ``accuracy``
#: (see :func:`graspopt.backends._common.farkas_violation`)
CERT_TOL: Mapping[str, float] = MappingProxyType({"default": 1e-6, "high": 1e-8, "low": 1e-3})
FIRST_ORDER_CERT_TOL: Mapping[str, float] = MappingProxyType({"default": 1e-4, "high": 1e-6, "low": 1e-2})

CONIC = frozenset({"zero", "nonneg", "soc"})
POLYHEDRAL = frozenset({"zero", "nonneg"})


@dataclass(frozen=True, eq=False)
class BackendInfo:
    """Capabilities and settings of one backend.

    Attributes
    ----------
    name : str
        The registry name (``"clarabel"``, ``"cvxpy:SCS"``, ``"qpsolvers:osqp"``).
    cones : frozenset of str
        Cone kinds it takes (``"zero"``, ``"nonneg"``, ``"soc"``); programs with other
        cones come back ``"unsupported"``.
    first_order : bool
        A first-order method (SCS, OSQP): answers are accurate to about its looser
        tolerances, so analyses use looser boundary tolerances with it.
    qp_duals_accurate : bool
        False when, on quadratic objectives, ``x`` and the multipliers are accurate only to
        about the square root of the tolerance (ECOS's epigraph reformulation).
    detects_infeasibility : bool
        The solver itself reports infeasibility (with a certificate graspopt then checks);
        otherwise graspopt looks for a certificate with auxiliary programs.
    tolerances : mapping
        ``accuracy`` level -> the solver's stopping tolerance.
    certificate_tolerances : mapping
        ``accuracy`` level -> accepted scale-free certificate violation.
    supports_soc : bool
        ``"soc" in cones`` (set from ``cones``).
    """

    name: str
    cones: frozenset[str]
    first_order: bool
    qp_duals_accurate: bool
    detects_infeasibility: bool
    tolerances: Mapping[str, float]
    certificate_tolerances: Mapping[str, float]
    # whether it takes second-order cones (exact friction cones), documented above
    supports_soc: bool = field(init=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "supports_soc", "soc" in self.cones)

    def tolerance(self, accuracy: str) -> float:
        """The stopping tolerance at ``accuracy``; :class:`~graspopt.errors.GraspInputError` for an unknown level."""
        tol = self.tolerances.get(accuracy) if isinstance(accuracy, str) else None
        if tol is None:
            raise GraspInputError(f"accuracy: expected one of {sorted(self.tolerances)}, got {accuracy!r}")
        return tol


def declare(name: str, *, cones: frozenset[str] = CONIC, first_order: bool = False, qp_duals_accurate: bool = True,
            detects_infeasibility: bool = True) -> BackendInfo:
    """A :class:`BackendInfo` with the tolerance tables that go with ``first_order``."""
    return BackendInfo(name=name, cones=cones, first_order=first_order, qp_duals_accurate=qp_duals_accurate,
                       detects_infeasibility=detects_infeasibility,
                       tolerances=FIRST_ORDER_TOL if first_order else INTERIOR_POINT_TOL,
                       certificate_tolerances=FIRST_ORDER_CERT_TOL if first_order else CERT_TOL)
