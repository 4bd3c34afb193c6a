"""Symmetries of the L1 grasp wrench space: isometries that permute the contact wrench sets.

An orthogonal map ``T`` of the (scaled) wrench space with ``T S_i = S_pi(i)``
for a permutation ``pi`` of the contacts maps
``K = conv({0} u S_1 u ... u S_m)`` onto itself, so ``h_K(T u) = h_K(u)``: a
lower bound on ``h_K`` over a cap ``C`` (:mod:`graspopt.quality._regions`)
holds on ``T C`` too, and the image caps of a weak direction need no hulls
of their own.  Symmetric grasps -- the ones with many equally weak
directions -- are exactly the grasps where this saves most.

* **Candidates.**  Rigid motions of the grasp about the reference point: a
  3-D orthogonal ``M`` acts on wrenches as ``diag(M, det(M) M)`` (a torque is
  a pseudovector), a 2-D one as ``diag(M, det M)``; torque scaling does not
  change this.  ``M`` is fixed by where two contacts' normal forces go, so
  every contact pair (or, in the plane, every contact) gives two candidates
  (``det M = +-1``).  Candidates only propose: nothing depends on how they
  were found.
* **Check (numpy).**  ``T`` is orthogonal, and for every contact
  ``T Bn_i = Bn_pi(i)`` (the normal-force wrenches) and ``T A_i = A_pi(i) Q_i``
  with ``Q_i`` orthogonal (``A_i`` the columns ``s_ij Bt_ij``: the set
  ``{A_i z : ||z|| <= 1}`` goes onto that of ``pi(i)``), all to ``CHECK_TOL``
  times the size of the sets.
* **Rounding.**  With those residuals ``h_K(T u)`` and ``h_K(u)`` differ by
  a few ``CHECK_TOL`` times the size; a transferred bound is lowered by
  ``MARGIN`` times the size, and an image cap is ``ANGLE_PAD`` narrower than
  its source, so that ``T^{-1}`` of it lies inside the source cap.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from ._model import WrenchModel

CHECK_TOL = 1e-11      # residuals of the check, relative to the size of the contact wrench sets
MARGIN = 1e-8          # a transferred bound is lowered by this times that size
ANGLE_PAD = 1e-9       # rad: an image cap is this much narrower than its source


def set_size(model: WrenchModel) -> float:
    """The largest norm of a point of the contact wrench sets, bounded above: ``max ||Bn_i|| + ||A_i||_F``."""
    A = model.s[..., None] * model.Bt
    return float((np.linalg.norm(model.Bn, axis=1) + np.linalg.norm(A, axis=(1, 2))).max())


def wrench_symmetries(model: WrenchModel) -> NDArray[np.float64]:
    """The checked symmetries ``T`` (n, D, D) of the model's contact wrench sets, the identity left out.

    Exact cones only (polyhedral ones are not rotation invariant in general): else none."""
    if model.V is not None or model.D not in (3, 6):
        return np.zeros((0, model.D, model.D))
    cands = _candidates(model)
    T: NDArray[np.float64] = cands[np.abs(cands - np.eye(model.D)).max(axis=(1, 2)) > 1e-9]
    if not len(T):
        return T
    T = T[_checked(model, T)]
    if len(T) > 1:   # the same map from several contact pairs: keep one of each
        flat = np.round(T.reshape(len(T), -1), 8)
        _, first = np.unique(flat, axis=0, return_index=True)
        T = T[np.sort(first)]
    return T


def _candidates(model: WrenchModel) -> NDArray[np.float64]:
    """Wrench maps of the rigid motions that send contact 0's normal force (and, in space, that of the
    contact most oblique to it) to those of other contacts; (n, D, D)."""
    D, m = model.D, model.m
    half = 3 if D == 6 else 2
    d = model.Bn[:, :half]
    d = d / np.maximum(np.linalg.norm(d, axis=1, keepdims=True), 1e-300)
    if half == 2:
        J = np.array([[0.0, -1.0], [1.0, 0.0]])
        src = np.stack([d[0], J @ d[0]], axis=1)                     # (2, 2) frame of contact 0
        nb = np.sum(model.Bn * model.Bn, axis=1)
        j = np.flatnonzero(np.abs(nb - nb[0]) <= 1e-6 * float(nb.max()))   # the norm is kept
        out = []
        for sgn in (1.0, -1.0):
            dst = np.stack([d[j], sgn * d[j] @ J.T], axis=2)         # (p, 2, 2)
            out.append(dst @ src.T)
        M = np.concatenate(out)
    else:
        cross = np.linalg.norm(_cross(np.broadcast_to(d[0], d.shape), d), axis=1)
        a = int(np.argmax(cross))
        if cross[a] < 1e-6:   # all normal forces parallel: no frame to map
            return np.zeros((0, D, D))
        src = _frame(d[0][None], d[a][None])[0]                      # (3, 3)
        # contacts 0 and a go to j and k: the normal wrenches' norms and their inner product are kept
        nb = np.linalg.norm(model.Bn, axis=1)
        G = model.Bn @ model.Bn.T
        j, k = np.nonzero(~np.eye(m, dtype=bool))
        tol = 1e-6 * float(nb.max()) ** 2
        keep = ((np.abs(G[j, j] - G[0, 0]) <= tol) & (np.abs(G[k, k] - G[a, a]) <= tol)
                & (np.abs(G[j, k] - G[0, a]) <= tol)
                & (np.abs(np.einsum("pd,pd->p", d[j], d[k]) - float(d[0] @ d[a])) <= 1e-6))
        j, k = j[keep], k[keep]
        dst = _frame(d[j], d[k])                                     # (p, 3, 3)
        flip = dst.copy()
        flip[:, :, 2] *= -1.0
        M = np.concatenate([dst, flip]) @ src.T
    det = np.sign(np.linalg.det(M))
    T = np.zeros((len(M), D, D))
    T[:, :half, :half] = M
    if half == 3:
        T[:, 3:, 3:] = det[:, None, None] * M
    else:
        T[:, 2, 2] = det
    return T


def _frame(p: NDArray[np.float64], q: NDArray[np.float64]) -> NDArray[np.float64]:
    """Right-handed orthonormal frames (columns) from unit ``p`` and the part of ``q`` orthogonal to it."""
    e = q - np.einsum("pd,pd->p", q, p)[:, None] * p
    with np.errstate(invalid="ignore", divide="ignore"):   # parallel pairs: NaN maps, which fail the check
        e = e / np.linalg.norm(e, axis=1, keepdims=True)
    return np.stack([p, e, _cross(p, e)], axis=2)


def _cross(p: NDArray[np.float64], q: NDArray[np.float64]) -> NDArray[np.float64]:
    """Row-wise cross products of (n, 3) arrays (``np.cross`` costs tens of microseconds in overhead)."""
    i, j = [1, 2, 0], [2, 0, 1]
    out: NDArray[np.float64] = p[:, i] * q[:, j] - p[:, j] * q[:, i]
    return out


def _checked(model: WrenchModel, T: NDArray[np.float64]) -> NDArray[np.bool_]:
    """Which candidate maps pass the check of the module docstring (vectorised over candidates; the cheap
    tests first, so that a grasp without symmetries costs little)."""
    size = set_size(model)
    D, m = model.D, model.m
    tol = CHECK_TOL * size
    TB = np.einsum("nij,mj->nmi", T, model.Bn)                        # (n, m, D)
    dist = np.linalg.norm(TB[:, :, None, :] - model.Bn[None, None], axis=3)
    pi = dist.argmin(axis=2)                                           # (n, m)
    ok = (np.take_along_axis(dist, pi[..., None], axis=2)[..., 0] <= tol).all(axis=1)
    ok &= (np.sort(pi, axis=1) == np.arange(m)).all(axis=1)            # a permutation
    ok &= (model.k[pi] == model.k).all(axis=1)
    ok &= (np.abs(model.s[pi] - model.s) <= CHECK_TOL * np.abs(model.s).max()).all(axis=(1, 2))
    ok &= np.abs(np.einsum("nij,nik->njk", T, T) - np.eye(D)).max(axis=(1, 2)) <= CHECK_TOL
    idx = np.flatnonzero(ok)
    if len(idx):
        ok[idx] = _sets_mapped(model, T[idx], pi[idx], tol)
    return np.asarray(ok, dtype=bool)


def _sets_mapped(model: WrenchModel, T: NDArray[np.float64], pi: NDArray[np.intp], tol: float) -> NDArray[np.bool_]:
    """``T A_i = A_pi(i) Q_i`` with ``Q_i`` orthogonal, per candidate (``A_i``: the columns ``s_ij Bt_ij``)."""
    A = np.swapaxes(model.s[..., None] * model.Bt, 1, 2)               # (m, D, 3)
    TA = np.einsum("nij,mjk->nmik", T, A)                              # (n, m, D, 3)
    Ap = A[pi]                                                         # (n, m, D, 3)
    pad = (np.arange(3)[None, :] >= model.k[:, None]).astype(float)    # (m, 3): unused columns
    G = np.einsum("nmdi,nmdj->nmij", Ap, Ap) + pad[None, :, :, None] * np.eye(3)
    Q = np.linalg.solve(G, np.einsum("nmdi,nmdj->nmij", Ap, TA))       # (n, m, 3, 3)
    res = np.abs(np.einsum("nmdi,nmij->nmdj", Ap, Q) - TA).max(axis=(1, 2, 3))
    QQ = np.einsum("nmij,nmik->nmjk", Q, Q) - (1.0 - pad)[None, :, :, None] * np.eye(3)
    out: NDArray[np.bool_] = (res <= tol) & (np.abs(QQ).max(axis=(1, 2, 3)) <= 10 * CHECK_TOL)
    return out
