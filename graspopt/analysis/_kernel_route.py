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
from typing import TYPE_CHECKING, Optional

import numpy as np

from .._caches import lru
from .._optional import available
from ..grasp import Grasp

if TYPE_CHECKING:
    from ..program import Status
    from .force_closure import ForceClosureResult

MAX_CONTACTS = 8          # above it the kernel's dense Newton systems lose to Clarabel's sparse ones
MARGIN_TOL = 1e-9         # accuracy of the kernel's margins (Clarabel's own is about 1e-8)
_POINT_LIKE = frozenset(("point", "frictionless"))


def enabled() -> bool:
    """Whether :func:`graspopt.force_closure` may use the compiled kernel (``GRASPOPT_KERNEL``, numba)."""
    return os.environ.get("GRASPOPT_KERNEL", "auto").lower() != "off" and _numba()


@lru("kernel_route.numba", 1)
def _numba() -> bool:
    return available("numba")


def force_closure(grasp: Grasp, tol: float, cones: tuple[str, int]) -> Optional["ForceClosureResult"]:
    """The kernel's checked verdict on ``grasp``, or None where the general path must decide."""
    m = grasp.m
    if m < 2 or m > MAX_CONTACTS or grasp.dim != 3 or not enabled():
        return None
    models = set(grasp.models)
    if models <= _POINT_LIKE:
        d = 3
        mu = np.where(np.asarray(grasp.models) == "frictionless", 0.0, grasp.mu)
    elif models == {"soft"}:
        d, mu = 4, grasp.mu
    else:
        return None
    from ..batch import _single
    from .._grasp_input import COINCIDENT_RTOL
    from ..program import Status
    from .force_closure import ForceClosureResult

    t0 = time.perf_counter()
    verdict, margin, forces, moments, cert = _single.decide(
        grasp.points, grasp.normals, np.ascontiguousarray(mu, dtype=float), grasp.torsion, d, grasp.reference,
        COINCIDENT_RTOL, MARGIN_TOL / (2.0 * m), tol)
    if verdict == _single.UNDECIDED:
        return None
    yes = verdict == _single.YES
    return ForceClosureResult(
        is_force_closure=yes, margin=float(margin), on_boundary=bool(abs(margin) <= tol),
        forces=forces if yes else None, torsion_moments=moments if yes and d == 4 else None,
        certificate=None if yes else cert, rank=6,
        status="no internal force" if verdict == _single.NONE else Status.SOLVED, backend="kernel",
        solve_time=time.perf_counter() - t0, solves=1, cones=cones, tol=tol)
