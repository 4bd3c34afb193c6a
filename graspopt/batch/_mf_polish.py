"""Newton on the optimality conditions of the minimum-friction program, for point contacts (numba).

With the unscaled forces ``x = x0 + E w`` (kernel of the wrench basis, unit normal sum) the program is
``min mu`` subject to ``phi_i = ||x_i,t|| - mu x_i,n <= 0`` for every contact.  For a guess of the active
contacts ``A`` its optimality conditions are, in the unknowns ``(w, mu, lam)``,

* ``sum_A lam_i grad_w phi_i = 0`` and ``1 = sum_A lam_i x_i,n`` (stationarity in ``w`` and ``mu``),
* ``phi_i = 0`` for ``i`` in ``A`` and ``lam_i = 0`` elsewhere,

smooth where every active contact has tangential force.  From a point near the optimum (a centre of the
barrier path of :mod:`graspopt.batch._mf_kernel`) plain Newton steps converge quadratically.  At the
solution every active contact lies on its cone's boundary (the witness root is ``mu``) and
``v_i = lam_i (mu, -x_i,t / ||x_i,t||)`` lies on the boundary of the dual cone; ``v`` is orthogonal to the
kernel (``v . x = -sum lam_i phi_i = 0``), so ``W' c = v`` has an exact solution: the certificate.  A wrong
guess of ``A`` shows as a negative multiplier or a contact outside its cone, which the caller's roots
reject; nothing here is trusted.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from ._linalg import _FAST, _apply_qt, _solve_upper

POLISH_STEPS = 8       # Newton steps of one polish
POLISH_RTOL = 1e-14    # the polish stops once the step is below this (relative to the unknowns)


@njit(cache=True, error_model="numpy", fastmath=_FAST)
def _lu_solve(J, F, dz):  # pragma: no cover - compiled
    """dz = J^-1 F by Gaussian elimination with partial pivoting (J, F overwritten); False if singular."""
    n = J.shape[0]
    for col in range(n):
        piv = col
        for r in range(col + 1, n):
            if abs(J[r, col]) > abs(J[piv, col]):
                piv = r
        if not abs(J[piv, col]) > 0.0:
            return False
        if piv != col:
            for j in range(n):
                J[col, j], J[piv, j] = J[piv, j], J[col, j]
            F[col], F[piv] = F[piv], F[col]
        for r in range(col + 1, n):
            f = J[r, col] / J[col, col]
            if f != 0.0:
                for j in range(col, n):
                    J[r, j] -= f * J[col, j]
                F[r] -= f * F[col]
    for r in range(n - 1, -1, -1):
        acc = F[r]
        for j in range(r + 1, n):
            acc -= J[r, j] * dz[j]
        dz[r] = acc / J[r, r]
    return True


@njit(cache=True, error_model="numpy", fastmath=_FAST)
def _system(x0, E, w, mu, lam, active, m, x, J, F):  # pragma: no cover - compiled
    """Residual F and Jacobian J of the optimality conditions at (w, mu, lam) (x = x0 + E w filled);
    False where an active contact has no tangential force (the conditions are not smooth there)."""
    n, k = E.shape
    d = 3
    for i in range(n):
        acc = x0[i]
        for j in range(k):
            acc += E[i, j] * w[j]
        x[i] = acc
    J[:, :] = 0.0
    F[:] = 0.0
    F[k] = 1.0
    for i in range(m):
        r0 = i * d
        row = k + 1 + i
        if not active[i]:
            J[row, row] = 1.0
            F[row] = lam[i]
            continue
        rho = np.sqrt(x[r0 + 1] ** 2 + x[r0 + 2] ** 2)
        if not rho > 0.0:
            return False
        u1, u2 = x[r0 + 1] / rho, x[r0 + 2] / rho
        F[row] = rho - mu * x[r0]
        F[k] -= lam[i] * x[r0]
        J[k, row] = -x[r0]
        J[row, k] = -x[r0]
        for j in range(k):
            gj = E[r0 + 1, j] * u1 + E[r0 + 2, j] * u2 - mu * E[r0, j]
            F[j] += lam[i] * gj
            J[j, row] = gj
            J[row, j] = gj
            J[j, k] -= lam[i] * E[r0, j]
            J[k, j] -= lam[i] * E[r0, j]
            # (I - u u') / rho, projected: the curvature of ||x_t|| across the tangential direction
            pj = (-E[r0 + 1, j] * u2 + E[r0 + 2, j] * u1)
            for l in range(k):
                pl = (-E[r0 + 1, l] * u2 + E[r0 + 2, l] * u1)
                J[j, l] += lam[i] * pj * pl / rho
    return True


@njit(cache=True, error_model="numpy", fastmath=_FAST)
def _multipliers(x0, E, w, mu, active, m, x, lam, G, A, b):  # pragma: no cover - compiled
    """lam: least-squares multipliers of the stationarity conditions at (w, mu) for the active contacts
    (the conditions are linear in lam; Newton then starts on consistent multipliers).  G (k + 1, m),
    A (m, m), b (m,): work space."""
    n, k = E.shape
    d = 3
    G[:, :] = 0.0
    for i in range(n):
        acc = x0[i]
        for j in range(k):
            acc += E[i, j] * w[j]
        x[i] = acc
    for i in range(m):
        lam[i] = 0.0
        if not active[i]:
            continue
        r0 = i * d
        rho = np.sqrt(x[r0 + 1] ** 2 + x[r0 + 2] ** 2)
        if not rho > 0.0:
            return False
        for j in range(k):
            G[j, i] = (E[r0 + 1, j] * x[r0 + 1] + E[r0 + 2, j] * x[r0 + 2]) / rho - mu * E[r0, j]
        G[k, i] = x[r0]
    # normal equations on the active columns (the inactive ones carry an identity row)
    A[:, :] = 0.0
    b[:] = 0.0
    for i in range(m):
        if not active[i]:
            A[i, i] = 1.0
            continue
        b[i] = G[k, i]
        for l in range(m):
            if active[l]:
                for j in range(k + 1):
                    A[i, l] += G[j, i] * G[j, l]
    return _lu_solve(A, b, lam)


@njit(cache=True, error_model="numpy", fastmath=_FAST)
def polish(x0, E, m, w, mu, lam, active, x, J, F, dz, G, A, b):  # pragma: no cover - compiled
    """Newton steps on the optimality conditions from (w, mu, lam) (updated in place; x = x0 + E w of the
    result).  Returns (mu, converged).  J (s, s), F (s,), dz (s,) with ``s = k + 1 + m``, G (k + 1, m),
    A (m, m), b (m,): work space."""
    k = E.shape[1]
    if not _multipliers(x0, E, w, mu, active, m, x, lam, G, A, b):
        return mu, False
    for _ in range(POLISH_STEPS):
        if not _system(x0, E, w, mu, lam, active, m, x, J, F):
            return mu, False
        if not _lu_solve(J, F, dz):
            return mu, False
        big, move = 1.0, 0.0
        for j in range(k):
            w[j] -= dz[j]
            big = max(big, abs(w[j]))
            move = max(move, abs(dz[j]))
        mu -= dz[k]
        for i in range(m):
            lam[i] -= dz[k + 1 + i]
        if not (np.isfinite(mu) and mu > 0.0):
            return mu, False
        if move <= POLISH_RTOL * big and abs(dz[k]) <= POLISH_RTOL * mu:
            break
    _system(x0, E, w, mu, lam, active, m, x, J, F)
    return mu, True


@njit(cache=True, error_model="numpy", fastmath=_FAST)
def certificate(W_R, V, beta, x, mu, lam, m, r):  # pragma: no cover - compiled
    """The dual wrench c with ``W' c = v``, ``v_i = lam_i (mu, -x_i,t / ||x_i,t||)`` (least squares with the
    QR of W'; r (n,) is work space)."""
    d = 3
    for i in range(m):
        r0 = i * d
        rho = np.sqrt(x[r0 + 1] ** 2 + x[r0 + 2] ** 2)
        r[r0] = lam[i] * mu
        if rho > 0.0:
            r[r0 + 1] = -lam[i] * x[r0 + 1] / rho
            r[r0 + 2] = -lam[i] * x[r0 + 2] / rho
        else:
            r[r0 + 1] = 0.0
            r[r0 + 2] = 0.0
    qr = _apply_qt(V, beta, r)
    return _solve_upper(W_R, qr[:W_R.shape[0]])
