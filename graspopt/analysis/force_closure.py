"""Force closure with certificates both ways."""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Callable, Optional, TypeVar, cast

import numpy as np
from numpy.typing import NDArray

from .. import backends
from .._blas import pinned
from ..cones import ConeSpec, Layout, build_layout, cone_margins
from ..formulations import force_closure_program
from ..formulations.force_closure import MarginProgram, kernel_form_smaller
from ..grasp import Grasp
from ..program import SOLVED_LIKE, ConicProgram, ConicSolution, Status
from . import _kernel_route
from .frame import normalise
from .scaling import scaled_program
from .common import (Attempts, CheckFailed, RankInfo, dual_certificate, project_kernel, rank_info,
                     resolve, solve_checked)

T = TypeVar("T")

ILL_CONDITIONED = 1e-3   # smallest / largest singular value of the basis below which the kernel form is used
_INFEASIBLE = (Status.PRIMAL_INFEASIBLE, Status.ALMOST_PRIMAL_INFEASIBLE)


@dataclass(frozen=True)
class ForceClosureResult:
    """Verdict of :func:`force_closure` (every field checked in numpy).

    Attributes
    ----------
    is_force_closure : bool
        ``margin > tol``.
    margin : float
        ``m * s*`` where ``s*`` is the largest ``s`` such that an internal
        force with unit total normal force has every contact force at least
        ``s`` inside its cone (``f_n - ||f_t||/mu >= s`` for point contacts).
        Scale-free, at most 1; 0 when ``rank G < D`` even if ``s* > 0``;
        ``-inf`` when no internal force with positive total normal force exists.
    on_boundary : bool
        ``|margin| <= tol``: the origin is on the boundary of the wrench cone.
    forces : ndarray (m, d) or None
        World-frame witness internal forces (unit total normal force), for yes.
    torsion_moments : ndarray (m,) or None
        Soft-finger torsional moments of the witness (N m per unit total normal force).
    certificate : ndarray (D,) or None
        For no: a unit wrench ``c`` (force, torque about the reference, SI)
        with ``c . w >= 0`` for every wrench ``w`` the contacts can apply, so
        the external wrench ``c`` cannot be resisted.
    rank : int
        Numerical rank of the grasp's wrench basis.
    """

    is_force_closure: bool
    margin: float
    on_boundary: bool
    forces: Optional[NDArray[np.float64]]
    torsion_moments: Optional[NDArray[np.float64]]
    certificate: Optional[NDArray[np.float64]]
    rank: int
    status: str
    backend: str
    solve_time: float
    solves: int
    cones: tuple[str, int]
    tol: float


class MarginEval:
    """A verified value of the margin program at one friction setting.

    ``s`` is ``s*`` (not multiplied by m; ``-inf`` when infeasible); ``x`` a
    verified witness with unit total normal force when ``m s > tol``; ``c`` a
    verified separating wrench (scaled basis) otherwise.  ``primal`` is the
    solver's raw local forces and ``dual`` the multiplier of the eliminated
    ``W x = 0`` (scaled basis rows, computed on first use), for sensitivities.
    """

    __slots__ = ("s", "x", "c", "primal", "_z", "_mp", "_ri", "_dual")
    s: float
    x: Optional[NDArray[np.float64]]
    c: Optional[NDArray[np.float64]]
    primal: Optional[NDArray[np.float64]]
    _z: Optional[NDArray[np.float64]]
    _mp: Optional[MarginProgram]
    _ri: Optional[RankInfo]
    _dual: Optional[NDArray[np.float64]]

    def __init__(self, s: float, x: NDArray[np.float64] | None = None, c: NDArray[np.float64] | None = None,
                 primal: NDArray[np.float64] | None = None, z: NDArray[np.float64] | None = None,
                 mp: MarginProgram | None = None, ri: RankInfo | None = None,
                 dual: NDArray[np.float64] | None = None) -> None:
        self.s, self.x, self.c, self.primal = s, x, c, primal
        self._z, self._mp, self._ri, self._dual = z, mp, ri, dual

    @property
    def dual(self) -> Optional[NDArray[np.float64]]:
        if self._dual is None and self._z is not None:
            # z is only stored together with mp and ri
            ri, mp = cast(RankInfo, self._ri), cast(MarginProgram, self._mp)
            self._dual = ri.transpose_solve(mp.wrench_residual(self._z))
        return self._dual


def evaluate_margin(layout: Layout, ri: RankInfo, nu: NDArray[np.float64] | None, backend: str, tol: float,
                    stats: Attempts) -> MarginEval:
    """Solve the margin program at ``nu`` and verify the answer either way.

    The program lives in ``ker W`` (:mod:`graspopt.formulations.force_closure`),
    so a witness balances to machine precision by construction; it is
    re-measured inside the cones here.  A "no" answer's wrench ``c`` is
    recovered from the cone multipliers and checked against every dual cone.
    Extreme friction coefficients and torsion lengths are solved in scaled
    variables (:mod:`graspopt.analysis.scaling`); both answers are checked
    in the original ones, the witness at the given ``nu``.
    """
    m = layout.m
    sp = scaled_program(layout, ri, nu)
    prog, pri, prog_nu, check_nu, cols = ((layout, ri, nu, nu, None) if sp is None else
                                          (sp.layout, sp.rank_info, sp.nu, sp.check_nu, sp.columns))
    if ri.kernel.shape[1] == 0:
        # no internal force but 0: W' is onto, so the normals (inside every dual cone) are W' c exactly
        stats.status, stats.backend = "no internal force", backend
        g = np.zeros(layout.n)
        g[layout.normal_idx] = 1.0
        c = dual_certificate(layout, ri.transpose_solve(g), 10 * tol, check_nu)
        return MarginEval(-np.inf, None, c)

    def check(sol: ConicSolution, mp: MarginProgram) -> MarginEval:
        if sol.status in SOLVED_LIKE:
            s = mp.margin(sol.x)
            x_raw = witness_forces(mp, pri, sol)
            if cols is not None:
                x_raw = cols * x_raw
            if m * s > tol:
                total = float(x_raw[layout.structure.normal_rows].sum())
                s_chk = float(cone_margins(layout, x_raw, nu).min()) / total if total > 0 else -np.inf
                if m * s_chk > tol:
                    return MarginEval(s_chk, x_raw / total, None, x_raw, sol.z, mp, pri)
                raise CheckFailed(f"witness margin {m * s_chk:.3e} not above tol {tol:.1e}")
            z_w = pri.transpose_solve(mp.wrench_residual(sol.z))
            c = dual_certificate(layout, z_w, 10 * tol, check_nu)
            return MarginEval(s, None, c, x_raw, dual=z_w)
        if sol.status in _INFEASIBLE:
            c = dual_certificate(layout, pri.transpose_solve(mp.wrench_residual(sol.z)), 10 * tol, check_nu)
            return MarginEval(-np.inf, None, c)
        raise CheckFailed("solver did not finish")

    # an ill-conditioned (or scaled) basis: the full form's equilibrium residual, projected out, would
    # come back divided by the small singular values; the kernel form balances exactly
    r = pri.rank
    ill = cols is not None or (r > 0 and pri.S[r - 1] < ILL_CONDITIONED * pri.S[0])
    return solve_margin(prog, pri, prog_nu, backend, check, stats, kernel_form=True if ill else None)


def witness_forces(mp: MarginProgram, ri: RankInfo, sol: ConicSolution) -> NDArray[np.float64]:
    """The solver's local forces, in ``ker W`` to machine precision.

    Kernel form: exact by construction; an ``almost_solved`` answer there is
    refused (CheckFailed) so that the retry solves the full form.  Full form:
    projected onto ``ker W``.
    """
    if mp.kernel is not None:
        if sol.status != "solved":
            raise CheckFailed(f"{sol.status} (kernel form)")
        return mp.forces(sol.x)
    return project_kernel(ri, mp.layout, mp.forces(sol.x))


def solve_margin(layout: Layout, ri: RankInfo, nu: NDArray[np.float64] | float | None, backend: str,
                 check: Callable[[ConicSolution, MarginProgram], T], stats: Attempts, *,
                 kernel_form: bool | None = None) -> T:
    """Solve the margin program until ``check(sol, mp)`` accepts (retries as :func:`solve_checked`).

    The kernel form is used where it is the smaller program
    (:func:`~graspopt.formulations.force_closure.kernel_form_smaller`), with
    the full form for the retries; otherwise the full form throughout.
    First-order backends (SCS, OSQP) always get the full form: their
    witnesses meet its diagonal cone rows to rounding but the dense
    kernel-form rows only to their tolerance (1e-6 off in the margin on the
    analytic suite).  ``kernel_form=True`` asks for the kernel form (first
    attempt) whatever its size: for a basis with small singular values (near-collinear
    contacts, or scaled programs (:mod:`graspopt.analysis.scaling`), where they are of
    order ``mu``) the full form's equilibrium residual, projected out, would come back
    divided by them.
    """
    if kernel_form is None:
        kernel_form = kernel_form_smaller(layout, ri.kernel.shape[1])
    if backends.info(backend).first_order or not kernel_form:
        full = force_closure_program(layout, None, nu)
        return solve_checked(full.program, backend, lambda sol: check(sol, full), stats)
    fast = force_closure_program(layout, ri.kernel, nu)

    def retry() -> tuple[ConicProgram, Callable[[ConicSolution], T]]:
        full = force_closure_program(layout, None, nu)
        return full.program, lambda sol: check(sol, full)

    return solve_checked(fast.program, backend, lambda sol: check(sol, fast), stats, retry=retry)


@pinned()
def force_closure(grasp: Grasp, *, cones: ConeSpec = "exact", backend: str | None = None,
                  tol: float | None = None) -> ForceClosureResult:
    """Decide force closure, with a checked certificate either way.

    Program (see :mod:`graspopt.formulations.force_closure`)::

        max s  s.t.  W x = 0,  sum f_n = 1,  every contact force at least s inside its cone

    The grasp is force closure iff ``s* > 0`` and ``rank W = D`` (``D = 6``
    spatial, 3 planar): then an internal force strictly inside every cone
    exists and, with full rank, any wrench is resisted.  The origin merely
    lying in the convex hull of the primitive contact wrenches is *not*
    enough: it must lie in the *interior*; grasps with the origin on the
    boundary of the hull are not force closure (``on_boundary``).

    Conventions: outward normals, pushing forces, SI units; the verdict and
    ``margin`` do not depend on the torque reference point, on rigid
    motions or on the scale of the grasp (torsion lengths scaling with it):
    the program is built in the grasp's normalised frame
    (:func:`graspopt.analysis.frame.normalise`), over the whole float range.
    ``margin`` is dimensionless (forces per unit total normal force).  The
    certificate's torque part is about ``grasp.reference``.  Friction
    coefficients below 0.1 and torsion lengths below a hundredth of the grasp
    size are solved in scaled variables, and ``mu > 1e9`` counts as infinite
    friction (:mod:`graspopt.analysis.scaling`); witnesses are measured at
    the given ``mu``.

    With the ``batch`` extra (numba) installed, the default backend and exact
    cones, a spatial grasp of at most 8 point, frictionless or soft contacts is
    first given to the compiled kernel of :mod:`graspopt.batch` (one barrier
    solve and an independent check of its witness or wrench;
    ``backend == "kernel"`` in the result); what it does not settle is solved
    by Clarabel as usual.  ``GRASPOPT_KERNEL=off`` turns that off.

    Parameters
    ----------
    grasp : Grasp
    cones : str or tuple, default "exact"
        ``"exact"``: exact Coulomb / soft-finger cones; ``("inner", k)`` or
        ``("outer", k)``: k-edge pyramids inscribed in or circumscribing them.
    backend : str, optional
        See :func:`graspopt.available_backends`; default Clarabel (after the compiled kernel, above).
    tol : float, optional
        Margin tolerance: ``|margin| <= tol`` is the boundary (not force
        closure).  Default 1e-6 (1e-4 for SCS).

    Returns
    -------
    ForceClosureResult
    """
    t0 = time.perf_counter()
    name, spec, tol = resolve(grasp, backend, cones, tol)
    if backend is None and spec[0] == "exact":
        k = _kernel_route.force_closure(grasp, tol)
        if k is not None:
            return ForceClosureResult(
                is_force_closure=k.is_force_closure, margin=k.margin, on_boundary=abs(k.margin) <= tol,
                forces=k.forces, torsion_moments=k.torsion_moments, certificate=k.certificate, rank=6,
                status=k.status, backend="kernel", solve_time=k.seconds, solves=1, cones=spec, tol=tol)
    frame = normalise(grasp)
    layout = build_layout(frame.grasp, spec)
    ri = rank_info(layout)
    stats = Attempts()
    ev = evaluate_margin(layout, ri, None, name, tol, stats)
    m, d = layout.m, layout.basis.shape[0]
    full_rank = ri.rank == d
    forces = moments = cert = None
    if ev.x is not None and full_rank:
        margin = m * ev.s
        forces = layout.world_forces(ev.x)
        moments = frame.torsion_to_world(layout.torsion_moments(ev.x)) if layout.has_torsion else None
    elif ev.x is not None:
        margin = 0.0
        cert = frame.dual_to_world(layout.unscale_wrench(cast("NDArray[np.float64]", ri.null_vector)))  # rank < D
    else:
        margin = min(m * ev.s, 0.0) if not full_rank else m * ev.s
        cert = frame.dual_to_world(layout.unscale_wrench(cast("NDArray[np.float64]", ev.c)))  # no witness
    is_fc = bool(margin > tol)
    return ForceClosureResult(
        is_force_closure=is_fc, margin=float(margin), on_boundary=bool(abs(margin) <= tol),
        forces=forces, torsion_moments=moments,
        certificate=cert, rank=ri.rank, status=stats.status, backend=stats.backend,
        solve_time=time.perf_counter() - t0, solves=stats.solves, cones=spec, tol=tol)
