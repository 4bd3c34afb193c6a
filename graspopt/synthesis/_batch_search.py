"""Batched scoring for :func:`graspopt.synthesize_multifinger` (margin objective, ``batch`` extra installed).

The sampling phase scores every drawn fingertip set in one call of :func:`graspopt.batch.force_closure`;
each local-search iteration scores every start's proposed set, with what its margin gradient needs, in
one such call.

**Gradients.**  The margin depends on the fingertip positions only through the torque balance
``sum_i p_i x f_i = 0`` of the internal forces (the force balance makes the torque reference
irrelevant, and scaling the torque rows leaves the feasible forces unchanged), so by the envelope
theorem ``d margin / d p_i = f_i x w`` for the optimal forces ``f_i`` and one vector ``w`` (the torque
multiplier; normals held fixed), as :func:`graspopt.analysis.sensitivity.margin_gradient` computes it
from the conic duals.  The batch returns the forces ``f`` of every force-closure set; ``w`` follows
from three forward differences, the fingertips all moved by ``h`` along fixed generic directions
``d_ki`` (k = 1..3): ``margin(P + d_k) - margin(P) = sum_i (f_i x w) . d_ki = a_k . w`` with
``a_k = sum_i d_ki x f_i``.  A set that is not force closure (no forces returned) but has a
finite margin takes ``2m`` forward differences instead, one fingertip moved along one tangent
direction at a time, in a second call made only for the sets the search keeps.  The margins are the
batch's certified ones (accurate to its ``margin_tol`` of 1e-7), so a displacement of ``1e-4`` of the
object size leaves a relative error of about 1e-3 in the gradient, far below the jitter the moves add.

The batches here are small (a few hundred sets), so :mod:`graspopt.batch` runs them on one thread
(a parallel launch waits until every worker thread is scheduled, which on a busy machine costs more
than the work).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Optional

import numpy as np
from numpy.typing import NDArray

from ..errors import GraspInputError
from ..grasp import tangent_basis

if TYPE_CHECKING:
    from .multifinger import _Settings

F = NDArray[np.float64]

#: forward-difference step of the margin gradients, as a fraction of the object size
FD_STEP = 1e-4


def batch_force_closure(s: "_Settings", P: F, N: F) -> tuple[F, F] | None:
    """Margins (``-inf`` where none exists) and witness forces (NaN where not force closure) of the
    sets ``P, N`` (K, m, 3) by :func:`graspopt.batch.force_closure`; None when the batch refuses the
    input as a whole."""
    from ..batch import force_closure

    try:
        r = force_closure(P, N, s.mu, model=s.model, torsion=s.torsion if s.model == "soft" else None)
    except GraspInputError:
        return None
    margins: F = np.where(np.isnan(r.margin), -np.inf, r.margin)
    return margins, r.forces


def batch_margins(s: "_Settings", P: F, N: F) -> F | None:
    """Margins of the sets ``P, N`` (K, m, 3) (``-inf`` where none exists), or None when the batch
    refuses the input as a whole."""
    out = batch_force_closure(s, P, N)
    return None if out is None else out[0]


def _directions(m: int) -> F:
    """(3, m, 3): the displacement of fingertip ``i`` in shift ``k`` is column ``k`` of a fixed
    rotation ``R_i`` (the same for every call: a generic choice, so that the three shifts determine
    ``w`` wherever the gradient depends on it)."""
    q, _ = np.linalg.qr(np.random.default_rng(20240611).normal(size=(m, 3, 3)))
    out: F = np.transpose(q, (2, 0, 1))
    return out


def shifted(P: F, h: float) -> tuple[F, F]:
    """The sets (K, m, 3) with every fingertip moved by ``h`` along its direction of each of the three
    shifts (:func:`_directions`): (K, 3, m, 3), and the displacements (3, m, 3)."""
    d = h * _directions(P.shape[1])
    out: F = P[:, None] + d[None]
    return out, d


def shift_gradients(base: F, moved: F, d: F, forces: F) -> list[Optional[F]]:
    """``f_i x w`` (m, 3) per set, ``w`` the least-norm solution of ``a_k . w = margin(P + d_k) -
    margin(P)`` (``a_k = sum_i d_ki x f_i``) for the margins of the sets (K,) and of the shifted sets
    (K, 3), displacements ``d`` (3, m, 3) and witness forces (K, m, 3); None where the set is not
    force closure or a margin is not finite.  Directions of ``w`` that no shift sees (``a``
    singular there) are those the gradient does not depend on, such as the common line of parallel
    forces, and the least-norm solution leaves them out."""
    a = np.cross(d[None], forces[:, None]).sum(axis=2)                        # (K, 3, 3): rows a_k
    ok = np.isfinite(base) & np.isfinite(moved).all(axis=1) & np.isfinite(a).all(axis=(1, 2))
    a = np.where(ok[:, None, None], a, 0.0)
    w = np.linalg.pinv(a, rcond=1e-6) @ np.where(ok[:, None], moved - base[:, None], 0.0)[..., None]
    grad = np.cross(forces, w[:, None, :, 0])
    return [grad[k] if ok[k] else None for k in range(len(base))]


def tangents(N: F) -> F:
    """(K, m, 2, 3): the two unit tangent directions (:func:`graspopt.grasp.tangent_basis`) of every normal."""
    K, m, _ = N.shape
    t1, t2 = tangent_basis(N.reshape(-1, 3) / np.linalg.norm(N.reshape(-1, 3), axis=1, keepdims=True))
    out: F = np.stack([t1, t2], axis=1).reshape(K, m, 2, 3)
    return out


def neighbours(P: F, T: F, h: float) -> F:
    """(K, m, 2, m, 3): set ``k`` with fingertip ``i`` moved by ``h`` along its tangent ``T[k, i, j]``."""
    m = P.shape[1]
    shift = np.eye(m)[None, :, None, :, None] * T[:, :, :, None, :]      # only fingertip i moves
    out: F = P[:, None, None] + h * shift
    return out


def fd_gradients(base: F, moved: F, T: F, h: float) -> list[Optional[F]]:
    """Tangential gradients (m, 3) from the margins of the sets (K,) and of their neighbours (K, m, 2);
    None for a set where any of these margins is not finite."""
    slope = (moved - base[:, None, None]) / h
    grad = (slope[..., None] * T).sum(axis=2)
    ok = np.isfinite(base) & np.isfinite(moved).all(axis=(1, 2))
    return [grad[k] if ok[k] else None for k in range(len(base))]


def _tangent_rows(P: F, N: F, h: float) -> tuple[F, F, F]:
    """The ``2m`` neighbours of every set (K, m, 3) flattened (K * 2m, m, 3), their normals, and the
    tangents (K, m, 2, 3) they move along."""
    K, m, _ = P.shape
    T = tangents(N)
    Q = neighbours(P, T, h).reshape(-1, m, 3)
    NQ = np.broadcast_to(N[:, None, None], (K, m, 2, m, 3)).reshape(-1, m, 3)
    return Q, NQ, T


def tangent_gradients(s: "_Settings", P: F, N: F) -> list[Optional[F]] | None:
    """Margin gradients of the sets (K, m, 3) projected on the tangent planes, by ``2m`` forward
    differences in one batch call (None for a set where a margin is not finite; None if refused)."""
    K, m, _ = P.shape
    h = FD_STEP * s.size
    Q, NQ, T = _tangent_rows(P, N, h)
    scored = batch_force_closure(s, np.concatenate([P, Q]), np.concatenate([N, NQ]))
    if scored is None:
        return None
    return fd_gradients(scored[0][:K], scored[0][K:].reshape(K, m, 2), T, h)


def margins_and_gradients(s: "_Settings", P: F, N: F, tangent: NDArray[np.bool_]
                          ) -> tuple[F, list[Optional[F]], int] | None:
    """Margins of the sets ``P, N`` (K, m, 3) and their margin gradients, with the number of grasps
    scored, in one batch call; None when the batch refuses the input as a whole.

    The sets ``tangent`` (K,) (those expected not to be force closure) take ``2m`` tangential forward
    differences, the others three shifts (see the module docstring); a gradient is None where the
    shifts found no witness forces or a margin is not finite (:func:`tangent_gradients` gives it).
    """
    K, m, _ = P.shape
    h = FD_STEP * s.size
    ti, ri = np.flatnonzero(tangent), np.flatnonzero(~tangent)
    Qr, d = shifted(P[ri], h)
    Qt, NQt, T = _tangent_rows(P[ti], N[ti], h)
    scored = batch_force_closure(s, np.concatenate([P, Qr.reshape(-1, m, 3), Qt]),
                                 np.concatenate([N, np.repeat(N[ri], 3, axis=0), NQt]))
    if scored is None:
        return None
    v, forces = scored
    base, split = v[:K], K + 3 * len(ri)
    grads: list[Optional[F]] = [None] * K
    for k, g in zip(ri, shift_gradients(base[ri], v[K:split].reshape(-1, 3), d, forces[ri])):
        grads[k] = g
    for k, g in zip(ti, fd_gradients(base[ti], v[split:].reshape(-1, m, 2), T, h)):
        grads[k] = g
    return base, grads, len(v)
