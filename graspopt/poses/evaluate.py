"""Labelling gripper poses from another planner with graspopt's scores (:func:`evaluate_poses`).

Each pose is closed on the object (:func:`graspopt.close_jaws_batch`); the poses that close (``status ==
"ok"``) are scored on their closed contacts: soft fingers with friction ``mu`` and torsion length
``mu * patch_radius`` (one contact per pad at its patch centroid), or every patch point as a soft contact.
The robust score (``"robust_contacts"``) perturbs the two pad contacts as
:func:`graspopt.quality.robust_contacts` does, every pose's samples decided in one batched call; the
pose-level robust scores (``"robust_pose"``) perturb the gripper pose, the friction and the mass properties
and close the jaws again per sample, as :func:`graspopt.quality.robust_pose` does (one call per pose).
Conventions: outward normals, SI units, torques about the object's centre of mass (uniform density).
"""

from __future__ import annotations

import csv
import io
import os
from dataclasses import dataclass
from typing import Any, Optional, Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .._numbers import as_float, as_int
from .._optional import available
from ..analysis.force_closure import force_closure
from ..analysis.min_friction import min_friction
from ..errors import GraspInputError
from ..grasp import Grasp
from ..mesh import ObjectMesh, as_object_mesh
from ..synthesis.gripper import ParallelJawGripper
from .closure import SQUARE_MEAN_RADIUS, JawClosureBatch, close_jaws_batch

F = NDArray[np.float64]

SCORES = ("force_closure", "min_friction", "epsilon", "robust_contacts", "robust_pose")
#: margin quantile levels of the ``"robust_pose"`` columns (those of :func:`graspopt.quality.robust_pose`)
POSE_QUANTILES = (0.05, 0.25)
CONTACTS = ("centroid", "patch")
#: default share of each pad contact's position variance common to both jaws (a gripper pose error moves them
#: together), as in the ``"robust"`` ranking of :func:`graspopt.synthesize_antipodal`
POSITION_CORRELATION = 0.5


@dataclass(frozen=True, eq=False)
class PoseScores:
    """graspopt's labels for ``N`` poses, one row per pose (NaN where a score was not asked for or the pose did
    not close).

    Attributes
    ----------
    status : ndarray (N,) of str
        Closure outcome (:mod:`graspopt.poses.closure`): ``"ok"``, ``"no_contact"``, ``"collision"``,
        ``"too_narrow"``.
    width : ndarray (N,)
        Closed width (metres): distance between the pads' first touches (NaN for ``"collision"`` and
        ``"no_contact"``; below ``min_width`` for ``"too_narrow"``).
    antipodal_angle : ndarray (N,)
        ``max(angle(-n1, d), angle(-n2, -d))`` (radians), ``d`` the unit vector from contact 1 to 2.
    force_closure : ndarray (N,) of bool
        Certified force-closure verdict (False where not closed or not asked).
    margin : ndarray (N,)
        Force-closure margin (:attr:`graspopt.ForceClosureResult.margin`).
    mu_star : ndarray (N,)
        Smallest friction coefficient for force closure, the torsion lengths held fixed
        (:func:`graspopt.min_friction`).
    epsilon : ndarray (N,)
        Ferrari-Canny epsilon, L1, exact cones (:func:`graspopt.quality.epsilon`).
    robust_force_closure : ndarray (N,)
        Probability of force closure of the two pad contacts when they slide along the surface and the
        friction varies (:attr:`graspopt.quality.RobustQuality.p_force_closure` of
        :func:`graspopt.quality.robust_contacts`).
    robust_pose_force_closure, robust_pose_hold : ndarray (N,)
        :func:`graspopt.quality.robust_pose` on the pose (gripper pose, friction, centre of mass and mass
        perturbed, the jaws closed again per sample): ``p_force_closure`` and ``p_hold`` of its
        :class:`~graspopt.quality.RobustQuality` (``p_hold`` NaN without ``max_force``).
    robust_pose_margin_q05, robust_pose_margin_q25 : ndarray (N,)
        Its margin quantiles at levels 0.05 and 0.25 (:attr:`~graspopt.quality.RobustQuality.margin_quantiles`;
        a sample not in force closure counts as margin 0).
    scores : tuple of str
        The scores computed.
    mu : float
    closure : ~graspopt.poses.closure.JawClosureBatch
        The closures themselves (contacts, patches, timings).
    """

    status: NDArray[np.str_]
    width: F
    antipodal_angle: F
    force_closure: NDArray[np.bool_]
    margin: F
    mu_star: F
    epsilon: F
    robust_force_closure: F
    robust_pose_force_closure: F
    robust_pose_hold: F
    robust_pose_margin_q05: F
    robust_pose_margin_q25: F
    scores: tuple[str, ...]
    mu: float
    closure: JawClosureBatch

    #: the per-pose columns of :meth:`to_rows`, in order
    COLUMNS = ("status", "width", "antipodal_angle", "force_closure", "margin", "mu_star", "epsilon",
               "robust_force_closure", "robust_pose_force_closure", "robust_pose_hold", "robust_pose_margin_q05",
               "robust_pose_margin_q25")

    def __len__(self) -> int:
        return len(self.status)

    def to_rows(self) -> list[dict[str, Any]]:
        """One dict per pose: ``index`` and :attr:`COLUMNS` (plain Python values, NaN as ``None``)."""
        cols = [getattr(self, c) for c in self.COLUMNS]
        rows = []
        for i in range(len(self)):
            row: dict[str, Any] = {"index": i}
            for name, col in zip(self.COLUMNS, cols):
                v = col[i].item()
                row[name] = None if isinstance(v, float) and np.isnan(v) else v
            rows.append(row)
        return rows

    def to_csv(self, path: Optional[str | os.PathLike[str]] = None) -> str:
        """The rows as CSV text (header ``index,status,...``; empty cells for missing values); also written
        to ``path`` if given."""
        buf = io.StringIO()
        w = csv.DictWriter(buf, fieldnames=("index",) + self.COLUMNS, lineterminator="\n")
        w.writeheader()
        for row in self.to_rows():
            w.writerow({k: ("" if v is None else (repr(v) if isinstance(v, float) else v)) for k, v in row.items()})
        text = buf.getvalue()
        if path is not None:
            with open(path, "w", encoding="utf-8", newline="") as fh:
                fh.write(text)
        return text


def _scores(scores: Any) -> tuple[str, ...]:
    if isinstance(scores, str):
        scores = (scores,)
    try:
        out = tuple(scores)
    except TypeError:
        raise GraspInputError(f"scores: expected a sequence of names from {SCORES}, got {scores!r}") from None
    for s in out:
        if s not in SCORES:
            raise GraspInputError(f"scores: unknown {s!r}; use any of {SCORES}")
    return out


def _antipodal(points: F, normals: F) -> F:
    d = points[:, 1] - points[:, 0]
    d = d / np.linalg.norm(d, axis=1, keepdims=True)
    a1 = np.arccos(np.clip(-(normals[:, 0] * d).sum(axis=1), -1.0, 1.0))
    a2 = np.arccos(np.clip((normals[:, 1] * d).sum(axis=1), -1.0, 1.0))
    out: F = np.maximum(a1, a2)
    return out


def _grasps(c: JawClosureBatch, rows: NDArray[np.int64], mu: float, contacts: str, ref: F) -> list[Grasp]:
    """The closed contacts of ``rows`` as soft-finger grasps (torques about ``ref``)."""
    return [c[int(i)].grasp(mu, contacts=contacts, reference=ref) for i in rows]


def _force_closure(c: JawClosureBatch, rows: NDArray[np.int64], mu: float, contacts: str,
                   ref: F) -> tuple[NDArray[np.bool_], F]:
    """Certified verdicts and margins of ``rows``: the batch solver when numba is installed, else one by one."""
    if len(rows) == 0:
        return np.zeros(0, dtype=bool), np.zeros(0)
    if not available("numba"):
        res = [force_closure(g) for g in _grasps(c, rows, mu, contacts, ref)]
        return np.array([r.is_force_closure for r in res]), np.array([r.margin for r in res])
    from .. import batch

    if contacts == "centroid":
        b = batch.force_closure(c.points[rows], c.normals[rows], mu, model="soft", torsion=c.torsion(mu)[rows],
                                reference=ref)
    else:
        patches = [c.patch(int(i)) for i in rows]
        pts, nrm = [p for p, _ in patches], [n for _, n in patches]
        b = batch.force_closure_mixed(pts, nrm, mu, model="soft", torsion=mu * SQUARE_MEAN_RADIUS * c.cell,
                                      reference=ref)
    return b.is_force_closure, b.margin


@dataclass(frozen=True)
class _Robust:
    """The checked arguments of the ``"robust_contacts"`` and ``"robust_pose"`` scores."""

    samples: int
    seed: int
    sigma_position: float
    position_correlation: float
    sigma_mu: float
    sigma_translation: float
    sigma_rotation: float
    max_force: Optional[float]
    mass: Optional[float]


def _robust_arguments(samples: Any, seed: Any, sigma_position: Any, position_correlation: Any, sigma_mu: Any,
                      sigma_translation: Any, sigma_rotation: Any, max_force: Any, mass: Any) -> _Robust:
    from ..quality._robust_input import check_max_force, check_perturbation, check_sigma

    sig = check_perturbation(sigma_position, position_correlation, sigma_mu, 0.0, 0.0)
    return _Robust(samples=as_int(samples, "robust_samples", 1), seed=as_int(seed, "seed", 0),
                   sigma_position=sig.position, position_correlation=sig.correlation, sigma_mu=sig.mu,
                   sigma_translation=check_sigma(sigma_translation, "sigma_translation"),
                   sigma_rotation=check_sigma(sigma_rotation, "sigma_rotation"),
                   max_force=check_max_force(max_force), mass=mass)


def _robust_pose_scores(obj: ObjectMesh, c: JawClosureBatch, rows: NDArray[np.int64], mu: float,
                        rays_per_side: int, r: _Robust) -> F:
    """(4, len(rows)): P(force closure), P(hold), margin quantiles 0.05 and 0.25 of
    :func:`graspopt.quality.robust_pose` on each pose of ``rows`` (every pose on the same seed)."""
    from ..quality.robust_pose import robust_pose

    out = np.full((4, len(rows)), np.nan)
    for k, i in enumerate(rows):   # one call per pose: each is already a batch of closures and verdicts
        q = robust_pose(obj, c.poses[i], c.gripper, mu, sigma_translation=r.sigma_translation,
                        sigma_rotation=r.sigma_rotation, sigma_mu=r.sigma_mu, mass=r.mass, max_force=r.max_force,
                        samples=r.samples, seed=r.seed, quantiles=POSE_QUANTILES,
                        rays_per_side=rays_per_side, patch_depth=c.patch_depth)
        out[:, k] = [q.p_force_closure, q.p_hold, q.margin_quantiles[0][1], q.margin_quantiles[1][1]]
    return out


def _robust_force_closure(obj: ObjectMesh, c: JawClosureBatch, rows: NDArray[np.int64], mu: float, r: _Robust) -> F:
    """Probability of force closure of the two pad contacts of ``rows`` (torsion ``mu * patch_radius``, fixed
    over the samples): every pose's samples in one batched call, all poses on the same draws (common random
    numbers: poses are compared on the same perturbations, and a pose's value does not depend on the others)."""
    if len(rows) == 0:
        return np.zeros(0)
    from ..quality._robust_candidates import robust_force_closure_many

    p, _ = robust_force_closure_many(obj, c.points[rows], c.normals[rows], mu, model="soft",
                                     torsion=c.torsion(mu)[rows], sigma_position=r.sigma_position,
                                     position_correlation=r.position_correlation, sigma_mu=r.sigma_mu,
                                     samples=r.samples, seed=r.seed)
    return p


def _per_grasp(c: JawClosureBatch, rows: NDArray[np.int64], mu: float, contacts: str, ref: F, names: tuple[str, ...],
               batched_mu: bool, mu_star: F, eps: F) -> None:
    """The per-grasp programs of ``rows``: ``mu_star`` (unless batched) and ``eps``, filled in place."""
    if not (("min_friction" in names and not batched_mu) or "epsilon" in names):
        return
    from ..quality import epsilon

    for i, g in zip(rows, _grasps(c, rows, mu, contacts, ref)):
        if "min_friction" in names and not batched_mu:
            mu_star[i] = min_friction(g).mu
        if "epsilon" in names:
            eps[i] = epsilon(g).value


def evaluate_poses(obj: ObjectMesh | Any, poses: ArrayLike, gripper: ParallelJawGripper | None = None,
                   mu: float = 0.5, *, scores: Sequence[str] = ("force_closure",), contacts: str = "centroid",
                   rays_per_side: int = 5, patch_depth: float | None = None, robust_samples: int = 32, seed: int = 0,
                   sigma_position: float = 0.002, sigma_mu: float = 0.1,
                   position_correlation: float = POSITION_CORRELATION, sigma_translation: float = 0.002,
                   sigma_rotation: float = 0.035, max_force: float | None = None,
                   mass: float | None = None) -> PoseScores:
    """Label ``N`` gripper poses with graspopt's scores (see :mod:`graspopt.poses.evaluate`).

    Parameters
    ----------
    obj : ObjectMesh, trimesh.Trimesh or str
    poses : array_like (N, 4, 4)
        graspopt's gripper frame -> object frame (:func:`graspopt.close_jaws_batch`; other conventions
        through :mod:`graspopt.poses.conventions`).
    gripper : ParallelJawGripper, optional
    mu : float
        Friction coefficient between pads and object.
    scores : sequence of {"force_closure", "min_friction", "epsilon", "robust_contacts", "robust_pose"}
        What to compute besides the closure (status, width, antipodal angle), only on poses that close.
        ``"force_closure"`` uses :func:`graspopt.batch.force_closure` when numba is installed (every verdict
        certified there too), else :func:`graspopt.force_closure`; ``"min_friction"`` likewise uses
        :func:`graspopt.batch.min_friction` (one soft contact per pad, the torsion length at ``mu``) and
        :func:`graspopt.min_friction` otherwise; ``"epsilon"`` runs per pose.  ``"robust_contacts"``: the
        probability of force closure of :func:`graspopt.quality.robust_contacts` on the two pad contacts
        (soft, torsion ``mu * patch_radius``, whatever ``contacts``): each contact slides along the surface
        (``sigma_position``, ``position_correlation``), the friction varies (``sigma_mu``); ``robust_samples``
        samples per pose, the same draws for every pose, all decided in one batched call (about
        ``robust_samples`` times the cost of ``"force_closure"``).  ``"robust_pose"``: the four
        ``robust_pose_*`` columns of :func:`graspopt.quality.robust_pose` on each pose that closes
        (``robust_samples`` samples, ``seed``; the gripper pose perturbed by ``sigma_translation`` and
        ``sigma_rotation`` in the gripper frame, friction by ``sigma_mu``, the centre of mass by robust_pose's
        default 2.5 mm; the jaws closed again per sample with this call's ``gripper``, ``rays_per_side`` and
        ``patch_depth``); ``P(hold)`` needs ``max_force``.
    contacts : {"centroid", "patch"}
        One soft contact per pad at its patch centroid, or every patch point as a soft contact.
    rays_per_side, patch_depth
        As in :func:`graspopt.close_jaws_batch`.
    robust_samples : int
        Samples per pose of ``"robust_contacts"`` and ``"robust_pose"``, ``>= 1``.
    seed : int
        Seed of the ``"robust_contacts"`` and ``"robust_pose"`` draws, ``>= 0`` (same seed, same values; every
        pose gets the same draws).
    sigma_position, sigma_mu, position_correlation : float
        The perturbations of ``"robust_contacts"`` as in :func:`graspopt.quality.robust_contacts`
        (metres, friction coefficient; the share of the position variance common to both pads, in
        ``[0, 1]``).  All zero: the probability is the force-closure verdict of the pad contacts, 0 or 1.
    sigma_translation, sigma_rotation : float
        ``"robust_pose"``: standard deviations of the gripper pose error per axis (metres, radians), ``>= 0``.
    max_force : float, optional
        ``"robust_pose"``: each pad's largest normal force (newtons) in the weight test; without it
        ``robust_pose_hold`` is NaN.
    mass : float, optional
        ``"robust_pose"``: the object's mass in kg (default 1000 kg/m^3 times the mesh volume).

    Returns
    -------
    PoseScores

    Raises
    ------
    GraspInputError
        A bad pose, score name or value (named in the message).
    """
    names = _scores(scores)
    mu = as_float(mu, "mu")
    if not (np.isfinite(mu) and mu > 0):
        raise GraspInputError(f"mu: must be a positive finite number, got {mu!r}")
    if contacts not in CONTACTS:
        raise GraspInputError(f"contacts: unknown {contacts!r}; use one of {CONTACTS}")
    robust = _robust_arguments(robust_samples, seed, sigma_position, position_correlation, sigma_mu,
                               sigma_translation, sigma_rotation, max_force, mass)
    obj = as_object_mesh(obj)
    c = close_jaws_batch(obj, poses, gripper, rays_per_side=rays_per_side, patch_depth=patch_depth)
    N = len(c)
    rows = np.flatnonzero(c.ok)
    ref = obj.center_mass
    angle = np.full(N, np.nan)
    angle[rows] = _antipodal(c.points[rows], c.normals[rows])
    fc, margin = np.zeros(N, dtype=bool), np.full(N, np.nan)
    mu_star, eps, p_robust = np.full(N, np.nan), np.full(N, np.nan), np.full(N, np.nan)
    if "force_closure" in names:
        fc[rows], margin[rows] = _force_closure(c, rows, mu, contacts, ref)
    batched_mu = bool("min_friction" in names and contacts == "centroid" and available("numba") and len(rows))
    if batched_mu:
        from .. import batch

        mu_star[rows] = batch.min_friction(c.points[rows], c.normals[rows], model="soft",
                                           torsion=c.torsion(mu)[rows]).mu
    _per_grasp(c, rows, mu, contacts, ref, names, batched_mu, mu_star, eps)
    if "robust_contacts" in names:
        p_robust[rows] = _robust_force_closure(obj, c, rows, mu, robust)
    pose_cols = np.full((4, N), np.nan)
    if "robust_pose" in names:
        pose_cols[:, rows] = _robust_pose_scores(obj, c, rows, mu, rays_per_side, robust)
    return PoseScores(status=c.status, width=c.width, antipodal_angle=angle, force_closure=fc, margin=margin,
                      mu_star=mu_star, epsilon=eps, robust_force_closure=p_robust,
                      robust_pose_force_closure=pose_cols[0], robust_pose_hold=pose_cols[1],
                      robust_pose_margin_q05=pose_cols[2], robust_pose_margin_q25=pose_cols[3], scores=names, mu=mu,
                      closure=c)


__all__ = ["PoseScores", "evaluate_poses", "SCORES"]
