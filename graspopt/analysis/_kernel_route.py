"""The compiled route of :func:`graspopt.force_closure`: small grasps decided without a conic solver.

With the ``batch`` extra (numba) installed, :func:`graspopt.force_closure` with its default backend
and exact cones first hands a spatial grasp of at most :data:`MAX_CONTACTS` point, frictionless or
soft contacts to the compiled pass of :mod:`graspopt.batch` (:func:`graspopt.batch._fused.decide_range`
on one grasp, on the calling thread): the normalised basis, one barrier solve, and the checks of
:mod:`graspopt.batch._certify`, which measure the returned witness or separating wrench again from
the input arrays.  Whatever the kernel does not settle (rank not certain, friction or torsion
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
# a "no" needs its wrench this close to every dual cone (normalised frame): the general path's answers
# are, to solver accuracy, while the barrier's wrench at a degenerate boundary (say frictionless contacts
# with the margin at 0) can miss by ~1e-7, which the general criterion (10 tol) would still accept
CERTIFICATE_ATOL = 1e-8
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


class _Compiled(NamedTuple):
    decide_range: Any
    single: int                    # status code: the general path must decide
    no_internal_force: int         # status code: no internal force at all (certificate only)
    growth: float                  # the kernel's barrier growth per centring
    ranges: tuple[float, ...]      # mu and normalised torsion ranges the kernel takes


@lru("kernel_route.fused", 1)
def _compiled() -> _Compiled:
    """:func:`graspopt.batch._fused.decide_range` and its constants (imported on first use: numba)."""
    from ..batch import _frames, _fused, _kernel
    return _Compiled(_fused.decide_range, _fused.SINGLE, _fused.NO_INTERNAL_FORCE, _kernel.T_GROWTH,
                     _frames.MU_RANGE + _frames.TORSION_RANGE)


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
    fused = _compiled()
    t0 = time.perf_counter()
    out = (np.empty(1, dtype=np.bool_), np.empty(1), np.empty(1, dtype=np.int8), np.empty((1, m, 3)),
           np.empty((1 if d == 4 else 0, m)), np.empty((1, 6)), np.empty(1, dtype=np.int64))
    # the pass checks a "no"'s wrench itself: within the stricter of its own criterion and CERTIFICATE_ATOL
    opts = (MARGIN_TOL / (2.0 * m), fused.growth, 0.0, tol, COINCIDENT_RTOL) + fused.ranges \
        + (min(10.0 * tol, CERTIFICATE_ATOL),)
    fused.decide_range(grasp.points[None], grasp.normals[None], mu[None], grasp.torsion[None],
                       grasp.reference[None], d, opts, 0, 1, out)
    fc, margin, code, forces, moments, cert, _ = out
    if code[0] == fused.single:
        return None
    yes = bool(fc[0])
    return KernelVerdict(yes, float(margin[0]), forces[0] if yes else None, moments[0] if yes and d == 4 else None,
                         None if yes else cert[0],
                         "no internal force" if code[0] == fused.no_internal_force else Status.SOLVED,
                         time.perf_counter() - t0)
