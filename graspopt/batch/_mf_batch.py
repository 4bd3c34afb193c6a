"""The compiled search of :func:`graspopt.batch.min_friction` with its checks, one pass per grasp (numba).

Per grasp, on numba's threads: the coincidence rule of :class:`graspopt.Grasp`
(:func:`graspopt.batch._bases._first_coincident`), then :func:`graspopt.batch._mf_single.checked_ends`:
the normalised basis from the caller's arrays, the search of :mod:`graspopt.batch._mf_kernel`, and
both ends measured again from the caller's arrays and the world answer by
:mod:`graspopt.batch._mf_verify` (the certificate's dual-cone margin at the lower end at least
``-atol``).  Only those measured ends are returned; the grasps they leave open go on with the
per-trial search of :mod:`graspopt.batch._min_friction`.  numba's disk cache does not notice edits to
the functions called here from other modules: after changing them, delete ``graspopt/batch/__pycache__``.
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

from ._bases import _first_coincident
from ._linalg import _FAST
from ._mf_single import checked_ends


@njit(cache=True, parallel=True, error_model="numpy", fastmath=_FAST)
def brackets(P, n, tor, d, opts, rtol):  # pragma: no cover - compiled
    """Every grasp of P, n (N, m, 3; unit outward normals), tor (N, m), d variables per contact, the
    ``opts`` of :func:`graspopt.batch._mf_single.bracket`, coincidence rtol: (search status (N,), checked
    upper (N,), checked lower (N,), trials (N,), first coincident pair (N,), -1 for none; the grasps with a
    coincident pair are not searched)."""
    N, m, _ = P.shape
    status = np.zeros(N, dtype=np.int64)
    upper, lower = np.full(N, np.inf), np.zeros(N)
    trials, coincident = np.zeros(N, dtype=np.int64), np.zeros(N, dtype=np.int64)
    for g in prange(N):
        coincident[g] = _first_coincident(P, g, rtol)
        if coincident[g] >= 0:
            continue
        ref = np.zeros(3)
        for i in range(m):
            for a in range(3):
                ref[a] += P[g, i, a] / m
        f, tau, cert = np.zeros((m, 3)), np.zeros(m), np.zeros(6)
        st, hi, lo, tr = checked_ends(P[g:g + 1], n[g:g + 1], tor[g:g + 1], ref, d, opts, f, tau, cert)
        status[g], upper[g], lower[g], trials[g] = st, hi, lo, tr
    return status, upper, lower, trials, coincident
