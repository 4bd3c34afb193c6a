"""Batched force closure: the compiled kernel decides, numpy certifies, the single-grasp path takes the rest."""

from __future__ import annotations

import threading
from dataclasses import dataclass
from typing import Optional

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .._optional import require
from ..errors import GraspInputError
from ._check import dual_margins, witness_margins
from ._frames import Batch, prepare, world_forces, world_wrenches

#: ``status`` values
KERNEL, NO_INTERNAL_FORCE, SINGLE = "kernel", "no internal force", "single grasp"
# numba's parallel region is entered by one thread at a time: its "workqueue" threading layer (used
# where neither TBB nor OpenMP is present) aborts on concurrent launches, and one launch uses every core
_KERNEL_LOCK = threading.Lock()


@dataclass(frozen=True, eq=False)
class BatchForceClosure:
    """Verdicts of :func:`graspopt.batch.force_closure`, one row per grasp (every row checked in numpy).

    Attributes
    ----------
    is_force_closure : ndarray (N,) of bool
        ``margin > tol`` and full rank.
    margin : ndarray (N,)
        ``m * s*`` as :attr:`graspopt.ForceClosureResult.margin`: for the kernel's "yes" the margin
        measured from the returned witness (a certified lower bound, within ``margin_tol`` of the
        optimum), for its "no" the path's final value; ``-inf`` without any internal force.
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
    with a compiled barrier method; each answer is re-checked in numpy from the input arrays (a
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
    batch = prepare(points, normals, mu, model, torsion)
    return _decide(batch, _reference(reference, batch.points), tol, margin_tol, fallback)


def _check_tolerances(tol: float, margin_tol: float) -> None:
    if not (np.isfinite(tol) and tol > 0):
        raise GraspInputError(f"tol: must be a positive finite number, got {tol}")
    if not margin_tol > 0:
        raise GraspInputError(f"margin_tol: must be positive, got {margin_tol}")


def _decide(batch: Batch, ref: NDArray[np.float64], tol: float, margin_tol: float,
            fallback: bool) -> BatchForceClosure:
    """Kernel, checks and the single-grasp path for one checked batch (all grasps with m contacts)."""
    from . import _kernel

    N, m = batch.mu.shape
    exact = bool(np.isfinite(margin_tol))
    gap_stop = margin_tol / (2.0 * m) if exact else 1e-3 * tol / m
    decide = 0.0 if exact else tol / m
    run = np.flatnonzero(batch.kernel_ok)
    scaled = batch.scaled if len(run) == N else batch.scaled[run]
    with _KERNEL_LOCK:
        status_k, s, upper, y, c, _ = _kernel.margins(scaled, m, batch.d, gap_stop, _kernel.T_GROWTH, decide)
    out = _Rows(batch, ref, tol)
    out.take_kernel(run, status_k, s, upper, y, c)
    todo = np.flatnonzero(~out.done)
    if fallback and len(todo):
        out.take_single(todo, batch.model)
    return out.result()


def _reference(reference: ArrayLike | None, points: NDArray[np.float64]) -> NDArray[np.float64]:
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


class _Rows:
    """The result arrays while they are filled (local to one call)."""

    def __init__(self, batch: Batch, ref: NDArray[np.float64], tol: float) -> None:
        N, m = batch.mu.shape
        self.batch, self.ref, self.tol = batch, ref, tol
        self.done = np.zeros(N, dtype=bool)
        self.fc = np.zeros(N, dtype=bool)
        self.margin = np.full(N, np.nan)
        self.status = np.full(N, SINGLE, dtype=object)
        self.forces = np.full((N, m, 3), np.nan)
        self.moments = np.full((N, m), np.nan) if batch.d == 4 else None
        self.cert = np.full((N, 6), np.nan)

    def take_kernel(self, run: NDArray[np.intp], status: NDArray[np.int64], s: NDArray[np.float64],
                    upper: NDArray[np.float64], y: NDArray[np.float64], c: NDArray[np.float64]) -> None:
        """Accept the kernel's answers that pass the numpy checks."""
        from . import _kernel

        b, tol = self.batch, self.tol
        m = b.mu.shape[1]
        sub = b if len(run) == len(b.mu) else _subset(b, run)
        x = y * sub.scale
        wm, wok = witness_margins(sub, x)
        dm = dual_margins(sub, c)
        decided = status == _kernel.DECIDED
        yes = decided & wok & (wm > tol)
        no = decided & ~yes & (m * upper <= tol) & (dm >= -10 * tol)
        none = (status == _kernel.NO_INTERNAL) & (dm >= -10 * tol)
        i_yes, i_no, i_none = run[yes], run[no], run[none]
        self.fc[i_yes] = True
        self.margin[i_yes] = wm[yes]
        self.margin[i_no] = m * s[no]
        self.margin[i_none] = -np.inf
        self.status[i_yes] = self.status[i_no] = KERNEL
        self.status[i_none] = NO_INTERNAL_FORCE
        self.done[run[yes | no | none]] = True
        self._world_forces(i_yes, sub, x[yes], yes)
        self._world_certificates(run[no | none], c[no | none])

    def _world_forces(self, rows: NDArray[np.intp], sub: Batch, x: NDArray[np.float64],
                      mask: NDArray[np.bool_]) -> None:
        m, d = sub.mu.shape[1], sub.d
        if not len(rows):
            return
        local = x.reshape(len(rows), m, d)
        local = local / local[:, :, 0].sum(axis=1)[:, None, None]
        self.forces[rows], moments = world_forces(sub, np.flatnonzero(mask), local)
        if self.moments is not None and moments is not None:
            self.moments[rows] = moments

    def _world_certificates(self, rows: NDArray[np.intp], c: NDArray[np.float64]) -> None:
        if len(rows):
            self.cert[rows] = world_wrenches(self.batch, rows, self.ref[rows], c)

    def take_single(self, rows: NDArray[np.intp], model: str) -> None:
        """Decide ``rows`` with :func:`graspopt.force_closure`, one grasp at a time."""
        from ..analysis.force_closure import force_closure as single
        from ..grasp import Grasp

        b = self.batch
        for g in rows:
            tor = b.torsion[g] if model == "soft" else 0.0
            grasp = Grasp.from_arrays(b.points[g], b.normals[g], mu=b.mu[g] if model != "frictionless" else 0.0,
                                      model=model if model != "frictionless" else "point", torsion=tor,
                                      reference=self.ref[g])
            r = single(grasp, tol=self.tol, backend="clarabel")
            self.fc[g], self.margin[g], self.done[g] = r.is_force_closure, r.margin, True
            if r.forces is not None:
                self.forces[g] = r.forces
                if self.moments is not None and r.torsion_moments is not None:
                    self.moments[g] = r.torsion_moments
            if r.certificate is not None:
                self.cert[g] = r.certificate / np.linalg.norm(r.certificate)

    def result(self) -> BatchForceClosure:
        fc = self.fc & self.done
        N, m = self.batch.mu.shape
        return BatchForceClosure(is_force_closure=fc, margin=self.margin, status=self.status.astype(str),
                                 forces=self.forces, torsion_moments=self.moments, certificate=self.cert,
                                 contacts=np.full(N, m, dtype=np.int64), tol=self.tol)


def _subset(b: Batch, rows: NDArray[np.intp]) -> Batch:
    return Batch(points=b.points[rows], normals=b.normals[rows], mu=b.mu[rows], torsion=b.torsion[rows],
                 model=b.model, centre=b.centre[rows], exponent=b.exponent[rows], frames=b.frames[rows],
                 basis=b.basis[rows], scaled=b.scaled[rows], kernel_ok=b.kernel_ok[rows])
