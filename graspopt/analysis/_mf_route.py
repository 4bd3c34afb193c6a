"""The compiled route of :func:`graspopt.min_friction`: small grasps bracketed without a conic solver.

With the ``batch`` extra (numba) installed, :func:`graspopt.min_friction` for force closure (no
``wrench``) with its default backend and exact cones first hands a spatial grasp of two to four point
contacts, or two soft fingers (:data:`ROUTED`: where that search closes most brackets alone), to the
compiled search of :mod:`graspopt.batch` on one grasp, on the calling thread
(:func:`graspopt.batch._mf_single.bracket`): the normalised basis, for three point contacts the
closed form of a squeezed pair, one barrier path whose trial coefficient follows Newton's estimate
of ``mu*``, and then the checks of :mod:`graspopt.batch._mf_verify`, which measure the returned world
witness (upper end) and separating wrench (lower end) again from the grasp's arrays.  The bracket
counts only when those checked ends are within :data:`~graspopt.analysis._friction_search.REL_GAP`
of each other, the separating wrench is in every dual cone at the lower end to within
:data:`~graspopt.analysis._kernel_route.CERTIFICATE_ATOL` (and ``10 tol``: the criterion of
:func:`graspopt.force_closure`), and ``mu`` lies in the kernel's range of coefficients
(above :data:`~graspopt.analysis.min_friction.RESOLUTION` too, since the general path decides
``mu = 0`` with its own program).  Everything else (rank not certain, torsion outside the kernel's
range, a search that did not close, a check that fails, mixed or elliptic contacts, frictionless
contacts) goes on to the general path.

``GRASPOPT_KERNEL`` chooses as for :func:`graspopt.force_closure` (``off``: never).
"""

from __future__ import annotations

import time
from typing import Any, NamedTuple, Optional

import numpy as np
from numpy.typing import NDArray

from .._caches import lru
from ..grasp import Grasp
from ._friction_search import REL_GAP
from ._kernel_route import CERTIFICATE_ATOL, enabled

MAX_TRIALS = 12        # trial coefficients of the compiled search before the general path takes over
# Newton steps of the compiled search before the general path takes over: the brackets it closes need
# at most ~40 (99th percentile 31-39 on random grasps of 2-4 contacts); the others would run to 160
MAX_STEPS = 60
# the largest number of contacts per model routed: the compiled search alone closes ~100% of three
# point contacts (closed form), ~50% of four and ~85% of two soft fingers, but under 25% of five or
# more point contacts and almost no three soft fingers (the batch path's per-trial search finishes
# those), where trying would only add its cost to the general path's
ROUTED = {"point": 4, "soft": 2}
_VARIABLES = {"point": 3, "soft": 4}


class KernelBracket(NamedTuple):
    """A checked bracket of the kernel (fields as in :class:`graspopt.MinFrictionResult`)."""

    mu: float
    lower: float
    forces: NDArray[np.float64]
    torsion_moments: Optional[NDArray[np.float64]]
    certificate: NDArray[np.float64]
    solves: int
    seconds: float


class _Compiled(NamedTuple):
    bracket: Any
    launch: Any
    settled: int
    mu_range: tuple[float, float]
    torsion_range: tuple[float, float]


@lru("mf_route.compiled", 1)
def _compiled() -> _Compiled:
    """:func:`graspopt.batch._mf_single.bracket` and its constants (imported on first use: numba)."""
    from ..batch import _frames, _launch, _mf_kernel, _mf_single
    return _Compiled(_mf_single.bracket, _launch.launch, _mf_kernel.SETTLED, _frames.MU_RANGE,
                     _frames.TORSION_RANGE)


def min_friction(grasp: Grasp, tol: float) -> Optional[KernelBracket]:
    """The kernel's checked bracket on ``mu*`` of ``grasp`` (force closure), or None where the general
    path must decide."""
    model = grasp.uniform_model or ""
    m = grasp.m
    if not 2 <= m <= ROUTED.get(model, 0) or grasp.points.shape[1] != 3 or not enabled():
        return None
    d = _VARIABLES[model]
    k = _compiled()
    t0 = time.perf_counter()
    f, tau, cert = np.empty((m, 3)), np.empty(m), np.empty(6)
    # a lower end needs its wrench in every dual cone as closely as the force-closure route's 'no' does
    atol = min(10.0 * tol, CERTIFICATE_ATOL)
    opts = np.array([REL_GAP, MAX_TRIALS, MAX_STEPS, atol, k.torsion_range[0], k.torsion_range[1]])
    with k.launch(1):
        code, upper, lower, trials = k.bracket(grasp.points[None], grasp.normals[None], grasp.torsion[None],
                                               grasp.reference, d, opts, f, tau, cert)
    # the general path decides mu = 0 (below its resolution) and coefficients outside the kernel's range
    if code != k.settled or not (k.mu_range[0] <= upper <= k.mu_range[1]):
        return None
    return KernelBracket(float(upper), float(min(lower, upper)), f, tau if d == 4 else None, cert, int(trials),
                         time.perf_counter() - t0)
