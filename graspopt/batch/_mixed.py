"""Batched force closure for grasps with different contact counts: grouped by count, one kernel call each."""

from __future__ import annotations

from typing import Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .._optional import require
from ..errors import GraspInputError
from ._force_closure import BatchForceClosure, _check_tolerances, _reference_rows, decide_arrays
from ._frames import checked_arrays


def _per_grasp_values(name: str, value: object, counts: NDArray[np.int64]) -> list[object]:
    """A scalar for every grasp, or one entry (scalar or per-contact array) per grasp."""
    if value is None or isinstance(value, (int, float, np.number)) or (
            isinstance(value, np.ndarray) and value.ndim == 0):
        return [value] * len(counts)
    if isinstance(value, np.ndarray) and value.ndim == 1 and len(value) == len(counts):
        return list(value)
    if isinstance(value, (list, tuple)) and len(value) == len(counts):
        return list(value)
    raise GraspInputError(f"{name}: expected a scalar or one entry per grasp ({len(counts)}), "
                          f"got {type(value).__name__} of length {len(value) if hasattr(value, '__len__') else '?'}")


def force_closure_mixed(points: Sequence[ArrayLike], normals: Sequence[ArrayLike], mu: object = 0.5, *,
                        model: str = "point", torsion: object = None, reference: ArrayLike | None = None,
                        tol: float = 1e-6, margin_tol: float = 1e-7, fallback: bool = True) -> BatchForceClosure:
    """:func:`force_closure` for ``N`` grasps whose contact counts differ.

    Conventions and certificates as :func:`graspopt.batch.force_closure`; the grasps are grouped by
    contact count and each group is one kernel call.

    Parameters
    ----------
    points, normals : sequence of array_like (m_i, 3)
        One array per grasp (m_i >= 2 contacts).
    mu, torsion : float, or a sequence with one float or (m_i,) array per grasp
    reference : array_like (3,) or (N, 3), optional
    model, tol, margin_tol, fallback
        As in :func:`graspopt.batch.force_closure`.

    Returns
    -------
    BatchForceClosure
        ``forces`` (and ``torsion_moments``) padded to the largest count with NaN; ``contacts`` gives
        each grasp's count.
    """
    require("numba", "graspopt.batch")
    _check_tolerances(tol, margin_tol)
    if len(points) != len(normals):
        raise GraspInputError(f"normals: {len(normals)} grasps, but points has {len(points)}")
    P = [np.asarray(p, dtype=float) for p in points]
    Nn = [np.asarray(n, dtype=float) for n in normals]
    for g, (p, n) in enumerate(zip(P, Nn)):
        if p.ndim != 2 or p.shape[1] != 3 or p.shape[0] < 2:
            raise GraspInputError(f"points[{g}]: expected shape (m, 3) with m >= 2, got {p.shape}")
        if n.shape != p.shape:
            raise GraspInputError(f"normals[{g}]: shape {n.shape} differs from points[{g}] {p.shape}")
    counts = np.array([len(p) for p in P], dtype=np.int64)
    mus, tors = _per_grasp_values("mu", mu, counts), _per_grasp_values("torsion", torsion, counts)
    N = len(P)
    ref = _reference_rows(reference, N)
    width = int(counts.max()) if N else 2
    margin, fc = np.full(N, np.nan), np.zeros(N, dtype=bool)
    status = np.empty(N, dtype=object)
    forces, cert = np.full((N, width, 3), np.nan), np.full((N, 6), np.nan)
    moments = np.full((N, width), np.nan) if model == "soft" else None
    for m in np.unique(counts):
        rows = np.flatnonzero(counts == m)
        mu_g = np.array([np.broadcast_to(np.asarray(mus[g], dtype=float), (m,)) for g in rows])
        tor_g = None if model != "soft" or tors[0] is None else np.array(
            [np.broadcast_to(np.asarray(tors[g], dtype=float), (m,)) for g in rows])
        arrays = checked_arrays(np.stack([P[g] for g in rows]), np.stack([Nn[g] for g in rows]), mu_g, model,
                                tor_g, rows=rows)
        r = decide_arrays(*arrays, model, ref[rows] if len(ref) else ref, tol, margin_tol, fallback, rows=rows)
        margin[rows], fc[rows], status[rows], cert[rows] = r.margin, r.is_force_closure, r.status, r.certificate
        forces[rows, :m] = r.forces
        if moments is not None and r.torsion_moments is not None:
            moments[rows, :m] = r.torsion_moments
    return BatchForceClosure(is_force_closure=fc, margin=margin, status=status.astype(str), forces=forces,
                             torsion_moments=moments, certificate=cert, contacts=counts, tol=tol)
