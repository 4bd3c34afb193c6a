"""The accelerator of :mod:`graspopt.quality._epa`: local minima of the support function by radial programs,
and the caps around them (with their images under the grasp's symmetries, :mod:`graspopt.quality._symmetry`).

A local minimiser of ``h`` on the sphere is found with a few radial programs
(largest wrench along ``c`` inside ``K``, one SOCP each through the graspopt
backends): their duals give the normal ``u`` of ``K`` where the ray along
``c`` leaves it, and ``c <- u`` is iterated (the radial value decreases
monotonically).  The solver output is only used as a search direction:
bounds come from numpy and qhull alone, so a failed or inaccurate solve
cannot make an answer wrong.

Each new minimum gets a cap (:mod:`graspopt.quality._regions`); when the
contact wrench sets have symmetries ``T``, the caps around ``T v`` are added
at once as *images* of that cap: they get no hull (the source cap's bound
holds there, less the rounding margin), and directions in them are folded
back into the source cap (:func:`fold`), so their support points serve the
source cap's hull.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from .. import backends
from ..formulations.resistance import resistance_program
from ..formulations.task import linf_radial_program
from ..program import SOLVED_LIKE
from ._model import WrenchModel
from ._points import Points
from ._regions import Cap, cap_of
from ._symmetry import ANGLE_PAD

if TYPE_CHECKING:
    from ._epa import _Search

TAU_START = 0.05          # accelerator starts: facets within this fraction of the upper bound
MAX_STARTS = 12           # accelerator starts per round
IMAGE_SAME = 0.05         # rad: an image this close to an existing cap's center is that cap (not added)


def accelerate(s: _Search, pts: Points, N: NDArray[np.float64], val: NDArray[np.float64]) -> None:
    """Local minima of ``h`` from the critical facets not near a known minimum, and the points there."""
    crit = np.flatnonzero(val <= (1.0 + TAU_START) * s.upper)
    crit = crit[np.argsort(val[crit], kind="stable")]
    starts = 0
    for k in crit:       # at most MAX_STARTS radial searches
        if starts >= MAX_STARTS:
            break
        if s.known and float(np.max(np.asarray(s.known) @ N[k])) > np.cos(0.2):
            continue
        if cap_of(s.caps, N[k][None])[0] >= 0:
            continue
        starts += 1
        rad = radial(s.model, s.norm, N[k], s.backend, 4, s.rtol)
        s.nsoc += len(rad)
        for hu, uu, _ in rad:
            s.offer(np.array([hu]), uu[None])
        u = rad[-1][1] if rad else N[k]
        x = rad[-1][2] if rad else None
        _remember(s, np.vstack([u, N[k]]))
        j = int(cap_of(s.caps, u[None])[0])
        if j < 0 and s.regional_ok:   # a new weak direction: its own cap (and its images)
            j = new_cap(s, u)
        if j in s.images:   # an image cap's points belong to its source
            (u,), (j,) = fold(s, u[None], np.array([j]))
            x = None
        pts.add_local(u, s.spread, x=x, tag=int(j))


def _remember(s: _Search, U: NDArray[np.float64]) -> None:
    """Known directions (a minimum and its start): no start near them again, nor near their images (the
    search from an image of a start ends at the image of its minimum)."""
    T = s.sym if s.sym is not None else np.zeros((0, s.model.D, s.model.D))
    s.known.extend(np.vstack([U, np.einsum("nij,qj->nqi", T, U).reshape(-1, s.model.D)]))


def new_cap(s: _Search, v: NDArray[np.float64]) -> int:
    """Add the cap around ``v`` and its images under the symmetries (those not already a cap); its index.

    The symmetries are looked for at the second weak direction (most grasps have one): then the caps so
    far get their images first, and when ``v`` lies in one of them, that image cap is returned."""
    if s.caps and s.sym is None:
        if len(s.symmetries()):
            for j in range(len(s.caps)):
                _add_images(s, j)
            k = int(cap_of(s.caps, v[None])[0])
            if k >= 0:
                return k
    j = len(s.caps)
    s.caps.append(Cap.around(v))
    if s.sym is not None:
        _add_images(s, j)
    return j


def _add_images(s: _Search, j: int) -> None:
    """The image caps ``T C_j`` whose centers are not within ``IMAGE_SAME`` of an existing cap's."""
    T = s.symmetries()
    src = s.caps[j]
    W = T @ src.center
    W /= np.linalg.norm(W, axis=1, keepdims=True)
    for w, Ti in zip(W, T):   # one per symmetry, not per point
        C = np.array([c.center for c in s.caps])
        if float((C @ w).max()) > np.cos(IMAGE_SAME):
            continue
        s.images[len(s.caps)] = (j, Ti)
        s.caps.append(Cap.around(w, src.radius - ANGLE_PAD))
        s.cap_lower.pop(j, None)   # certified before it had images: again, at the level plus the margin


def fold(s: _Search, U: NDArray[np.float64], tags: NDArray[np.int64]) -> tuple[NDArray[np.float64], NDArray[np.int64]]:
    """Directions ``U`` with their caps ``tags``: those in an image cap of ``T C_j`` mapped to ``T' u`` in
    ``C_j`` with the tag ``j`` (the support there is the same, up to rounding); the others unchanged."""
    if not s.images or not len(U):
        return U, tags
    src = np.arange(len(s.caps))
    Ts = np.broadcast_to(np.eye(s.model.D), (len(s.caps), s.model.D, s.model.D)).copy()
    for k, (j, T) in s.images.items():   # one per image cap
        src[k], Ts[k] = j, T
    hit = tags >= 0
    U, tags = U.copy(), tags.copy()
    V = np.einsum("qij,qi->qj", Ts[tags[hit]], U[hit])          # T' u
    U[hit] = V / np.linalg.norm(V, axis=1, keepdims=True)
    tags[hit] = src[tags[hit]]
    return U, tags


def radial(model: WrenchModel, norm: str, c: NDArray[np.float64], backend: str, iters: int,
           rtol: float) -> list[tuple[float, NDArray[np.float64], NDArray[np.float64]]]:
    """Fixed-point iteration ``c <- u(c)`` on the radial programs; returns ``[(h(u), u, x), ...]``."""
    out = []
    best = np.inf
    lay = model.layout
    for _ in range(iters):
        prog = resistance_program(lay, -c) if norm == "L1" else linf_radial_program(lay, -c)
        try:
            sol = backends.solve(prog, backend)
        except Exception:  # the accelerator is optional: any solver trouble just ends it
            break
        if sol.status not in SOLVED_LIKE:
            break
        u = -np.asarray(sol.z[:model.D], dtype=float)
        nu = float(np.linalg.norm(u))
        if not (np.isfinite(nu) and nu > 0) or u @ c <= 0:
            break
        u = u / nu
        hu = float(model.support(u[None], norm)[0][0])
        out.append((hu, u, np.asarray(sol.x[:lay.n], dtype=float)))
        if hu > best * (1.0 - 0.1 * rtol):
            break
        best, c = hu, u
    return out
