"""The compiled route of :func:`graspopt.force_closure`: small grasps decided without a conic solver.

With the ``batch`` extra (numba) installed, :func:`graspopt.force_closure` with its default backend
and exact cones first hands a spatial grasp of at most :data:`MAX_CONTACTS` point, frictionless or
soft contacts to the compiled kernel of :mod:`graspopt.batch` (:func:`graspopt.batch._single.decide`):
one barrier solve and an independent check of the witness or the separating wrench, about a tenth
of a Clarabel call.  Whatever the kernel does not settle (rank not certain, friction or torsion
outside its range, a margin within ``tol`` of the boundary, a check that fails) goes on to the
general path, so the answer and its checks are those of :func:`graspopt.force_closure` either way.

``GRASPOPT_KERNEL`` (environment, read at each call) chooses: ``auto`` (default; the kernel when
numba imports), ``off`` (never).  The first call in a fresh environment compiles the kernel
(tens of seconds, once: it is cached on disk).
"""

from __future__ import annotations

import os
import time
from typing import Any, NamedTuple, Optional

import numpy as np
from numpy.typing import NDArray

from .._caches import lru
from .._optional import available
from .._grasp_input import COINCIDENT_RTOL
from ..grasp import Grasp
from ..program import Status

MAX_CONTACTS = 8          # above it the kernel's dense Newton systems lose to Clarabel's sparse ones
MARGIN_TOL = 1e-9         # accuracy of the kernel's margins (Clarabel's own is about 1e-8)
_POINT_LIKE = frozenset(("point", "frictionless"))


class KernelVerdict(NamedTuple):
    """A checked answer of the kernel (fields as in :class:`graspopt.ForceClosureResult`)."""

    is_force_closure: bool
    margin: float
    forces: Optional[NDArray[np.float64]]
    torsion_moments: Optional[NDArray[np.float64]]
    certificate: Optional[NDArray[np.float64]]
    status: str
    seconds: float


def enabled() -> bool:
    """Whether :func:`graspopt.force_closure` may use the compiled kernel (``GRASPOPT_KERNEL``, numba)."""
    return os.environ.get("GRASPOPT_KERNEL", "auto").lower() != "off" and _numba()


@lru("kernel_route.numba", 1)
def _numba() -> bool:
    return available("numba")


@lru("kernel_route.decide", 1)
def _compiled() -> Any:
    """:mod:`graspopt.batch._single` (imported on first use: it imports numba)."""
    from ..batch import _single
    return _single


def _variables(grasp: Grasp) -> tuple[int, NDArray[np.float64]] | None:
    """``(d, mu)`` for the kernel: 3 variables per point-like contact (frictionless ones at ``mu = 0``),
    4 per soft finger; None for other models or a mix of soft and point contacts."""
    model = grasp.uniform_model
    if model == "point":
        return 3, grasp.mu
    if model == "soft":
        return 4, grasp.mu
    models = set(grasp.models)
    if models <= _POINT_LIKE:
        return 3, np.where(np.array([k == "frictionless" for k in grasp.models]), 0.0, grasp.mu)
    return None


def force_closure(grasp: Grasp, tol: float) -> Optional[KernelVerdict]:
    """The kernel's checked verdict on ``grasp``, or None where the general path must decide."""
    m = grasp.m
    if m < 2 or m > MAX_CONTACTS or grasp.points.shape[1] != 3 or not enabled():
        return None
    dm = _variables(grasp)
    if dm is None:
        return None
    d, mu = dm
    single = _compiled()
    t0 = time.perf_counter()
    verdict, margin, forces, moments, cert = single.decide(
        grasp.points, grasp.normals, mu, grasp.torsion, d, grasp.reference, COINCIDENT_RTOL,
        MARGIN_TOL / (2.0 * m), tol)
    if verdict == single.UNDECIDED:
        return None
    yes = bool(verdict == single.YES)
    return KernelVerdict(yes, float(margin), forces if yes else None, moments if yes and d == 4 else None,
                         None if yes else cert, "no internal force" if verdict == single.NONE else Status.SOLVED,
                         time.perf_counter() - t0)
