"""Task-wrench-space resistance: the largest scale of a set of task wrenches that a grasp resists.

The task wrenches are **external** wrenches on the object (force, torque
about ``grasp.reference``, SI), like the ``wrench`` of
:func:`graspopt.distribute_forces`.  A scale ``t`` is resisted when every
wrench of ``t * T`` is balanced (``G f = -t w``) by contact forces in their
cones with total normal force at most 1 (newton).  The largest such ``t`` is
in 1/N: the task set ``T`` itself needs total normal force ``1/t``.  It does
not depend on the torque scaling (only on the reference point).

* Polytope ``T = conv(v_1..v_p)``: one SOCP with one set of contact forces
  per vertex (:func:`graspopt.formulations.task.task_polytope_program`);
  resisting the vertices resists the polytope because the set of resisted
  wrenches is convex and contains 0.  Exact.
* Ellipsoid ``T = {c + A v : ||v|| <= 1}``: one SOCP with an affine force
  policy ``x(v) = x0 + X v`` (derived in
  :mod:`graspopt.formulations.task`): a certified **lower** bound.  The
  exact value is not an SOCP in general (for ``c = 0`` and ``A`` the scaled
  identity it is the Ferrari--Canny epsilon, see :func:`graspopt.quality.epsilon`).
  A second SOCP on the ``2r`` points ``c +- A e_k``, which lie in the
  ellipsoid, gives a certified upper bound.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Optional

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .._blas import pinned
from ..analysis.frame import NormalFrame, normalise
from ..analysis.common import Attempts, CheckFailed, RankInfo, project_kernel, rank_info, resolve, solve_checked
from ..certificates import duality_gap
from ..cones import ConeSpec, Layout, build_layout, cone_margins
from ..errors import GraspInputError
from ..formulations.task import ellipsoid_blocks, task_ellipsoid_program, task_polytope_program
from .._numbers import as_float_array
from ..grasp import Grasp
from ..program import SOLVED_LIKE, ConicSolution

GAP_TOL = 1e-6
FEAS_TOL = 1e-8


@dataclass(frozen=True)
class TaskEllipsoid:
    """An ellipsoid of task wrenches ``{center + matrix @ v : ||v|| <= 1}`` (external wrenches, SI).

    Parameters
    ----------
    center : array_like (D,)
        ``D = 6`` spatial (force, torque about ``grasp.reference``), 3 planar.
    matrix : array_like (D, r)
        ``r >= 1`` columns (semi-axes directions times lengths); may be rank-deficient.
    """

    center: NDArray[np.float64]
    matrix: NDArray[np.float64]

    def __init__(self, center: ArrayLike, matrix: ArrayLike):
        c = as_float_array(center, "TaskEllipsoid.center")
        A = as_float_array(matrix, "TaskEllipsoid.matrix")
        if c is center or c.base is not None:
            c = c.copy()  # frozen below: never the caller's array
        if A is matrix or A.base is not None:
            A = A.copy()
        if c.ndim != 1 or c.shape[0] not in (3, 6):
            raise GraspInputError(f"TaskEllipsoid.center: expected shape (6,) or (3,), got {c.shape}")
        if A.ndim != 2 or A.shape[0] != c.shape[0] or A.shape[1] < 1:
            raise GraspInputError(f"TaskEllipsoid.matrix: expected shape ({c.shape[0]}, r) with r >= 1, "
                                  f"got {A.shape}")
        if not (np.isfinite(c).all() and np.isfinite(A).all()):
            raise GraspInputError("TaskEllipsoid: center and matrix must be finite")
        if not (np.abs(c).max() > 0 or np.abs(A).max() > 0):
            raise GraspInputError("TaskEllipsoid: the ellipsoid is the single zero wrench")
        c.setflags(write=False)
        A.setflags(write=False)
        object.__setattr__(self, "center", c)
        object.__setattr__(self, "matrix", A)


@dataclass(frozen=True)
class TaskResult:
    """Largest resisted scale of a task wrench set (:func:`task_resistance`).

    Conventions: task wrenches are external wrenches (SI, torques about
    ``grasp.reference``); outward normals; forces on the object in world
    coordinates, per unit total normal force budget.

    Attributes
    ----------
    value : float
        Polytope: the largest ``t`` (1/N) such that every wrench of ``t * T``
        is balanced with total normal force <= 1, checked in numpy.
        Ellipsoid: a certified lower bound on it (affine force policy).
    upper : float
        Polytope: the dual bound of the SOCP (equal to ``value`` up to the
        duality gap).  Ellipsoid: a certified upper bound (the ``2r`` points
        ``c +- A e_k`` of the ellipsoid).
    kind : str
        ``"polytope"`` or ``"ellipsoid"``.
    forces : ndarray
        Polytope: (p, m, d) witness contact forces for ``value * v_j``.
        Ellipsoid: (m, d) forces for ``value * center``.
    force_gain : ndarray (m, d, r) or None
        Ellipsoid: the policy ``F(v) = forces + force_gain @ v`` balances
        ``value * (c + A v)`` for every ``||v|| <= 1``.
    torsion_moments, torsion_gain : ndarray or None
        The same for soft-finger torsional moments (N m), when there are soft contacts.
    status, backend : str
    solve_time : float
    cones : tuple
    """

    value: float
    upper: float
    kind: str
    forces: NDArray[np.float64]
    force_gain: Optional[NDArray[np.float64]]
    torsion_moments: Optional[NDArray[np.float64]]
    torsion_gain: Optional[NDArray[np.float64]]
    status: str
    backend: str
    solve_time: float
    cones: tuple[str, int]


def _world(layout: Layout, X: NDArray[np.float64]) -> NDArray[np.float64]:
    """World forces (..., m, d) of stacked local variables X (..., n)."""
    agg = np.zeros((layout.m, layout.n))
    agg[layout.contact_of, np.arange(layout.n)] = 1.0
    out: NDArray[np.float64] = np.einsum("mv,vd,...v->...md", agg, layout.directions, X)
    return out


def _torsion(layout: Layout, X: NDArray[np.float64], frame: NormalFrame) -> NDArray[np.float64]:
    """World torsional moments (..., m), N m, of stacked local variables X (..., n) of ``frame.grasp``."""
    sel = layout.structure.torsion_var
    out = np.zeros(X.shape[:-1] + (layout.m,))
    out[..., layout.contact_of[sel]] = X[..., sel]
    return frame.torsion_to_world(out)


def _to_frame(frame: NormalFrame, W: NDArray[np.float64], length: float) -> NDArray[np.float64]:
    """World wrenches (rows of ``W``) in the scaled basis of ``frame.grasp``'s layout (torques / ``length``).

    :meth:`~graspopt.analysis.frame.NormalFrame.wrench_to_frame` row by row, vectorised.
    """
    h = 3 if W.shape[1] == 6 else 2
    f, t = W[:, :h], W[:, h:]
    off = frame.offset
    arm = np.cross(off, f) if h == 3 else (off[0] * f[:, 1] - off[1] * f[:, 0])[:, None]
    out: NDArray[np.float64] = np.concatenate([f, np.ldexp(t + arm, -frame.exponent) / length], axis=1)
    return out


def _project(layout: Layout, ri: RankInfo, X: NDArray[np.float64], target: NDArray[np.float64]) -> NDArray[np.float64]:
    """Least-norm correction of every column of X (n, q) so that ``W X = target`` (D, q)."""
    if ri.rank < layout.basis.shape[0]:
        return X
    return project_kernel(ri, layout, X, target)


def solve_polytope(layout: Layout, V_scaled: NDArray[np.float64], backend: str,
                   stats: Attempts) -> tuple[float, NDArray[np.float64], float]:
    """Solve and check the polytope program; returns ``(t, X (p, n), dual bound)``."""
    program = task_polytope_program(layout, V_scaled)
    p = V_scaled.shape[0]
    n = layout.n
    ri = rank_info(layout)

    def check(sol: ConicSolution) -> tuple[float, NDArray[np.float64], float]:
        if sol.status not in SOLVED_LIKE:
            raise CheckFailed("solver did not finish")
        t = max(float(sol.x[p * n]), 0.0)
        X = _project(layout, ri, sol.x[:p * n].reshape(p, n).T, -t * V_scaled.T).T
        res = np.linalg.norm(layout.basis @ X.T + t * V_scaled.T, axis=0)
        if (res > FEAS_TOL * max(1.0, t * float(np.abs(V_scaled).max()))).any():
            raise CheckFailed(f"witness {int(np.argmax(res))} does not balance its task wrench")
        budget = X[:, layout.normal_idx].sum(axis=1)
        margins = np.array([cone_margins(layout, x).min() for x in X])
        if margins.min() < -FEAS_TOL or budget.max() > 1 + FEAS_TOL:
            raise CheckFailed("witness violates a cone or the force budget")
        gap = duality_gap(program, sol.x, sol.z)
        if gap["gap"] > GAP_TOL or gap["dual"] > GAP_TOL:
            raise CheckFailed(f"optimality not certified (gap {gap['gap']:.1e})")
        return t, X, float(program.b @ sol.z)

    return solve_checked(program, backend, check, stats)


def _solve_ellipsoid(layout: Layout, c_s: NDArray[np.float64], A_s: NDArray[np.float64], backend: str,
                     stats: Attempts) -> tuple[float, NDArray[np.float64], NDArray[np.float64]]:
    program = task_ellipsoid_program(layout, c_s, A_s)
    n = layout.n
    r = A_s.shape[1]
    ri = rank_info(layout)
    M = layout.cone_matrix()
    nn_rows, heads, sizes = ellipsoid_blocks(layout)
    a = np.zeros(n)
    a[layout.normal_idx] = 1.0

    def check(sol: ConicSolution) -> tuple[float, NDArray[np.float64], NDArray[np.float64]]:
        if sol.status not in SOLVED_LIKE:
            raise CheckFailed("solver did not finish")
        t = max(float(sol.x[n * (1 + r)]), 0.0)
        Y = np.column_stack([sol.x[:n], sol.x[n:n * (1 + r)].reshape(r, n).T])   # (n, 1 + r)
        Y = _project(layout, ri, Y, -t * np.column_stack([c_s, A_s]))
        res = np.linalg.norm(layout.basis @ Y + t * np.column_stack([c_s, A_s]))
        if res > FEAS_TOL * max(1.0, t * float(np.abs(np.column_stack([c_s, A_s])).max())):
            raise CheckFailed("policy does not balance the task ellipsoid")
        x0, X = Y[:, 0], Y[:, 1:]
        # every check with exact spectral norms: x0 + X v in the cones for all ||v|| <= 1
        if a @ x0 + np.linalg.norm(X.T @ a) > 1 + FEAS_TOL:
            raise CheckFailed("policy exceeds the force budget")
        My0, MY = M @ x0, M @ X
        if len(nn_rows) and (My0[nn_rows] - np.linalg.norm(MY[nn_rows], axis=1)).min() < -FEAS_TOL:
            raise CheckFailed("policy leaves a polyhedral cone")
        for h, nr in zip(heads, sizes):
            tail = slice(h + 1, h + nr)
            slack = (My0[h] - np.linalg.norm(MY[h]) - np.linalg.norm(My0[tail])
                     - np.linalg.norm(MY[tail], 2))
            if slack < -FEAS_TOL:
                raise CheckFailed(f"policy leaves the cone with head row {h}")
        gap = duality_gap(program, sol.x, sol.z)
        if gap["gap"] > GAP_TOL or gap["dual"] > GAP_TOL:
            raise CheckFailed(f"optimality not certified (gap {gap['gap']:.1e})")
        return t, x0, X

    return solve_checked(program, backend, check, stats)


def _task_array(task: ArrayLike, D: int) -> NDArray[np.float64]:
    V = as_float_array(task, "task")
    if V.ndim != 2 or V.shape[1] != D or V.shape[0] < 1:
        raise GraspInputError(f"task: expected task wrenches of shape (p, {D}) (one per row; "
                              f"force then torque), got shape {V.shape}")
    bad = ~np.isfinite(V).all(axis=1)
    if bad.any():
        raise GraspInputError(f"task[{int(np.flatnonzero(bad)[0])}]: contains NaN or inf")
    if not np.abs(V).max() > 0:
        raise GraspInputError("task: every task wrench is zero (the scale is unbounded)")
    return V


@pinned(0)
def task_resistance(grasp: Grasp, task: ArrayLike | TaskEllipsoid, *, cones: ConeSpec = "exact",
                    backend: str | None = None) -> TaskResult:
    """Largest scale ``t`` of the task wrench set that the grasp resists with total normal force <= 1.

    Parameters
    ----------
    grasp : Grasp
    task : array_like (p, D) or TaskEllipsoid
        Vertices of a polytope of external task wrenches (force, torque
        about ``grasp.reference``, SI; ``D = 6``, planar 3), or an ellipsoid.
    cones : str or tuple, default "exact"
        ``"exact"``, ``("inner", k)`` or ``("outer", k)``, as in
        :func:`graspopt.force_closure`.
    backend : str, optional

    Returns
    -------
    TaskResult
        ``value`` (1/N, see the module docstring), witness forces and bounds.

    Built in the grasp's normalised frame (:func:`graspopt.analysis.frame.normalise`,
    the task wrenches mapped in), so the value does not depend on rigid motions or on
    the scale of the grasp, for the correspondingly moved and scaled task wrenches.
    """
    t0 = time.perf_counter()
    name, spec, _ = resolve(grasp, backend, cones, None)
    frame = normalise(grasp)
    layout = build_layout(frame.grasp, spec)
    D = layout.basis.shape[0]
    stats = Attempts()
    soft = layout.has_torsion
    if isinstance(task, TaskEllipsoid):
        if task.center.shape[0] != D:
            raise GraspInputError(f"task: the ellipsoid has dimension {task.center.shape[0]}, the grasp's "
                                  f"wrenches {D}")
        c_s = _to_frame(frame, task.center[None, :], layout.length)[0]
        A_s = _to_frame(frame, task.matrix.T, layout.length).T
        t, x0, X = _solve_ellipsoid(layout, c_s, A_s, name, stats)
        Vin = np.vstack([c_s + A_s.T, c_s - A_s.T])
        t_up, _, _ = solve_polytope(layout, Vin, name, stats)
        gain = np.moveaxis(_world(layout, X.T), 0, -1)       # (m, d, r)
        return TaskResult(value=t, upper=max(t_up, t), kind="ellipsoid", forces=_world(layout, x0),
                          force_gain=gain, torsion_moments=_torsion(layout, x0, frame) if soft else None,
                          torsion_gain=_torsion(layout, X.T, frame).T if soft else None, status=stats.status,
                          backend=stats.backend, solve_time=time.perf_counter() - t0, cones=spec)
    V = _task_array(task, D)
    V_s = _to_frame(frame, V, layout.length)
    t, X, bound = solve_polytope(layout, V_s, name, stats)
    return TaskResult(value=t, upper=max(bound, t), kind="polytope", forces=_world(layout, X), force_gain=None,
                      torsion_moments=_torsion(layout, X, frame) if soft else None, torsion_gain=None,
                      status=stats.status, backend=stats.backend, solve_time=time.perf_counter() - t0, cones=spec)
