"""Batched force closure: one compiled pass per grasp decides and certifies, the single-grasp path takes the rest."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Optional

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .._optional import require
from ..errors import GraspInputError
from .._grasp_input import COINCIDENT_RTOL
from ._launch import KERNEL_LOCK, SERIAL_BELOW
from ._frames import MU_RANGE, TORSION_RANGE, VARIABLES, Batch, checked_arrays, raise_coincident

#: ``status`` values
KERNEL, NO_INTERNAL_FORCE, SINGLE = "kernel", "no internal force", "single grasp"
_STATUS = np.array([KERNEL, NO_INTERNAL_FORCE, SINGLE])   # indexed by the codes of graspopt.batch._fused
CHUNKS_PER_THREAD = 8   # blocks per thread of a parallel launch (grasps differ in their Newton steps)


@dataclass(frozen=True, eq=False)
class BatchForceClosure:
    """Verdicts of :func:`graspopt.batch.force_closure`, one row per grasp (every row checked).

    Attributes
    ----------
    is_force_closure : ndarray (N,) of bool
        ``margin > tol`` and full rank.
    margin : ndarray (N,)
        ``m * s*`` as :attr:`graspopt.ForceClosureResult.margin`: for the kernel's "yes" the margin
        measured from the returned witness (a certified lower bound, within ``margin_tol`` of the
        optimum), for its "no" the path's final value (with ``margin_tol=inf`` a value at most ``tol``:
        0 where the certificate is a torque about the line through two contacts, which bounds the
        margin by 0); ``-inf`` without any internal force.
    status : ndarray (N,) of str
        ``"kernel"``, ``"no internal force"`` (kernel, exact certificate) or ``"single grasp"``
        (decided by :func:`graspopt.force_closure`: rank not certain, friction or torsion outside the
        kernel's range, or a kernel answer that did not pass the checks).
    forces : ndarray (N, m, 3)
        World-frame witness forces (unit total normal force) where force closure, else NaN.
    torsion_moments : ndarray (N, m) or None
        Soft fingers: the witness's torsional moments (N m per unit total normal force), else None.
    certificate : ndarray (N, 6)
        Where not force closure: a unit wrench ``c`` (force, torque about the reference) with
        ``c . w >= 0`` (up to ``10 tol``) for every wrench the contacts can apply; else NaN.
    contacts : ndarray (N,) of int
        Contacts per grasp (``forces`` rows beyond it are NaN, see :func:`force_closure_mixed`).
    tol : float
    """

    is_force_closure: NDArray[np.bool_]
    margin: NDArray[np.float64]
    status: NDArray[np.str_]
    forces: NDArray[np.float64]
    torsion_moments: Optional[NDArray[np.float64]]
    certificate: NDArray[np.float64]
    contacts: NDArray[np.int64]
    tol: float

    def __len__(self) -> int:
        return len(self.margin)

    @property
    def kernel_fraction(self) -> float:
        """Share of the grasps the compiled kernel decided."""
        return float(np.mean(self.status != SINGLE)) if len(self.status) else 1.0


def force_closure(points: ArrayLike, normals: ArrayLike, mu: ArrayLike = 0.5, *, model: str = "point",
                  torsion: ArrayLike | None = None, reference: ArrayLike | None = None, tol: float = 1e-6,
                  margin_tol: float = 1e-7, fallback: bool = True) -> BatchForceClosure:
    """Force closure of ``N`` grasps of ``m`` contacts each, with a checked certificate per grasp.

    Decides the program of :func:`graspopt.force_closure` (``max s`` over internal forces with unit
    total normal force, every contact force at least ``s`` inside its cone) for every grasp at once
    with a compiled barrier method; each answer is re-checked from the input arrays (a
    witness that balances, with unit total normal force and its cone margin measured from the forces;
    or a unit wrench inside every dual cone up to ``10 tol``), and a grasp the kernel cannot settle goes to
    :func:`graspopt.force_closure` itself, so every verdict carries a checked witness or certificate.

    Conventions: outward surface normals, forces pushing inward, SI units; torques of the
    certificate about ``reference`` (default: the centroid of each grasp's contacts). The verdict and
    the margin do not depend on the reference point, rigid motions or scale (soft-finger torsion
    lengths scaling with the grasp): each grasp is solved in its normalised frame.

    Parameters
    ----------
    points, normals : array_like (N, m, 3)
        Contact points (m) and outward surface normals (any length but zero).
    mu : float or array_like (N,), (m,) or (N, m)
        Friction coefficients (0: frictionless contact).  Ignored for ``model="frictionless"``.
    model : {"point", "soft", "frictionless"}
        One contact model for the whole batch.
    torsion : float or array_like, optional
        Soft fingers (required there): torsion lengths in metres; the soft cone is
        ``||(f_t / mu, tau_n / torsion)|| <= f_n``, as for :class:`graspopt.Contact`.
    reference : array_like (3,) or (N, 3), optional
        Torque reference point of the certificates.
    tol : float
        Margin tolerance, as in :func:`graspopt.force_closure`.
    margin_tol : float
        Accuracy of the margins (the barrier path stops at a duality gap of ``margin_tol`` on the
        margin scale); ``inf`` settles only the verdict, which is faster.
    fallback : bool
        Send undecided grasps to :func:`graspopt.force_closure` (default).  ``False`` leaves them
        with ``status == "single grasp"``, NaN margin and ``is_force_closure`` False.

    Returns
    -------
    BatchForceClosure

    Raises
    ------
    GraspInputError
        A field with the wrong shape or value (named in the message).
    MissingDependency
        numba is not installed (``pip install "graspopt[batch]"``).
    """
    require("numba", "graspopt.batch")
    _check_tolerances(tol, margin_tol)
    P, n, mu_a, tor = checked_arrays(points, normals, mu, model, torsion)
    return decide_arrays(P, n, mu_a, tor, model, _reference_rows(reference, len(P)), tol, margin_tol,
                         fallback)


def _check_tolerances(tol: float, margin_tol: float) -> None:
    if not (np.isfinite(tol) and tol > 0):
        raise GraspInputError(f"tol: must be a positive finite number, got {tol}")
    if not margin_tol > 0:
        raise GraspInputError(f"margin_tol: must be positive, got {margin_tol}")


def _reference_rows(reference: ArrayLike | None, N: int) -> NDArray[np.float64]:
    """(N, 3) torque reference points, or (0, 3) for each grasp's centroid (taken in the kernel)."""
    if reference is None:
        return np.zeros((0, 3))
    return np.ascontiguousarray(_reference(reference, np.zeros((N, 1, 3))))


def _reference(reference: ArrayLike | None, points: NDArray[np.float64]) -> NDArray[np.float64]:
    """(N, 3) torque reference points: ``reference`` broadcast, or each grasp's centroid."""
    if reference is None:
        centroid: NDArray[np.float64] = points.mean(axis=1)
        return centroid
    ref = np.asarray(reference, dtype=float)
    try:
        ref = np.broadcast_to(ref, (len(points), 3))
    except ValueError:
        raise GraspInputError(f"reference: expected shape (3,) or (N, 3), got {ref.shape}") from None
    if not np.isfinite(ref).all():
        raise GraspInputError("reference: must be finite")
    out: NDArray[np.float64] = ref
    return out


def decide_arrays(P: NDArray[np.float64], n: NDArray[np.float64], mu: NDArray[np.float64],
                  tor: NDArray[np.float64], model: str, ref: NDArray[np.float64], tol: float, margin_tol: float,
                  fallback: bool, rows: NDArray[np.intp] | None = None) -> BatchForceClosure:
    """The fused kernel, then the single-grasp path, for the checked arrays of one contact count
    (:func:`graspopt.batch._frames.checked_arrays`; ``rows`` maps grasps back to the caller's indices)."""
    from . import _fused
    from ._kernel import T_GROWTH

    N, m = mu.shape
    d = VARIABLES[model]
    exact = bool(np.isfinite(margin_tol))
    gap_stop = margin_tol / (2.0 * m) if exact else 1e-3 * tol / m
    opts = (gap_stop, T_GROWTH, 0.0 if exact else tol / m, tol, COINCIDENT_RTOL) + MU_RANGE + TORSION_RANGE \
        + (10.0 * tol,)
    out = (np.empty(N, dtype=np.bool_), np.empty(N), np.empty(N, dtype=np.int8), np.empty((N, m, 3)),
           np.empty((N if d == 4 else 0, m)), np.empty((N, 6)), np.empty(N, dtype=np.int64))
    _launch(_fused, P, n, mu, tor, ref, d, opts, out)
    raise_coincident(out[6], m, rows)
    fc, margin, code, forces, moments, cert, _ = out
    todo = np.flatnonzero(code == _fused.SINGLE)
    if fallback and len(todo):
        _decide_singly(todo, P, n, mu, tor, model, ref, tol, out)
    return BatchForceClosure(is_force_closure=fc, margin=margin, status=_STATUS[code], forces=forces,
                             torsion_moments=moments if d == 4 else None, certificate=cert,
                             contacts=np.full(N, m, dtype=np.int64), tol=tol)


def _launch(fused: Any, P: NDArray[np.float64], n: NDArray[np.float64], mu: NDArray[np.float64],
            tor: NDArray[np.float64], ref: NDArray[np.float64], d: int, opts: tuple[float, ...],
            out: tuple[NDArray[Any], ...]) -> None:
    """On the calling thread below ``SERIAL_BELOW`` grasps (:mod:`graspopt.batch._launch`; the serial
    entry needs no lock), else all of numba's threads."""
    import numba

    N = len(P)
    threads = numba.get_num_threads()
    if N < SERIAL_BELOW or threads == 1:
        fused.decide_range(P, n, mu, tor, ref, d, opts, 0, N, out)
        return
    with KERNEL_LOCK:
        fused.decide_parallel(P, n, mu, tor, ref, d, opts, min(N, CHUNKS_PER_THREAD * threads), out)


def _decide_singly(rows: NDArray[np.intp], P: NDArray[np.float64], n: NDArray[np.float64],
                   mu: NDArray[np.float64], tor: NDArray[np.float64], model: str, ref: NDArray[np.float64],
                   tol: float, out: tuple[NDArray[Any], ...]) -> None:
    """Decide ``rows`` with :func:`graspopt.force_closure`, one grasp at a time, into ``out``."""
    from ..analysis.force_closure import force_closure as single
    from ..grasp import Grasp

    fc, margin, code, forces, moments, cert, _ = out
    for g in rows:
        grasp = Grasp.from_arrays(P[g], n[g], mu=mu[g] if model != "frictionless" else 0.0,
                                  model=model if model != "frictionless" else "point",
                                  torsion=tor[g] if model == "soft" else 0.0,
                                  reference=ref[g] if len(ref) else P[g].mean(axis=0))
        r = single(grasp, tol=tol, backend="clarabel")   # the general path: the kernel has tried
        fc[g], margin[g] = r.is_force_closure, r.margin
        if r.forces is not None:
            forces[g] = r.forces
            if model == "soft" and r.torsion_moments is not None:
                moments[g] = r.torsion_moments
        if r.certificate is not None:
            cert[g] = r.certificate / np.linalg.norm(r.certificate)


def _subset(b: Batch, rows: NDArray[np.intp]) -> Batch:
    return Batch(points=b.points[rows], normals=b.normals[rows], mu=b.mu[rows], torsion=b.torsion[rows],
                 model=b.model, centre=b.centre[rows], exponent=b.exponent[rows], frames=b.frames[rows],
                 basis=b.basis[rows], scaled=b.scaled[rows], kernel_ok=b.kernel_ok[rows])
