"""Pose-level robust quality of a parallel-jaw grasp: the gripper pose perturbed, the jaws closed again.

:func:`robust_pose` is what a planner's gripper pose (a learned network's, a dataset's) is worth when
the pose, the friction and the object's mass properties are uncertain: the pose error is the one
that matters most for a parallel-jaw gripper (Dex-Net 2.0 samples gripper and object poses; Weisz and
Allen 2012, object poses), and a pose error does more than slide the contacts: the jaws may meet
another face, close on air, or collide.  Each sample therefore closes the jaws again on the mesh
(:func:`graspopt.close_jaws_batch`), and a sample whose closure is not ``"ok"`` counts as a failure.
The verdicts and the weight test are :func:`graspopt.quality.robust_quality`'s (exact cones, every
sample's verdict certified).
"""

from __future__ import annotations

import time
from typing import Any, Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.spatial.transform import Rotation

from .._numbers import as_float, as_int
from ..errors import GraspInputError
from ._robust_input import check_gravity, check_max_force, check_quantiles, check_sigma, checked_mass, closed_samples
from .robust import RobustQuality, _resolve_batch, decide_samples

F = NDArray[np.float64]
MIN_TORSION_MU = 1e-6   # a sample whose friction is clipped to 0 keeps a (negligible) positive torsion length

__all__ = ["robust_pose", "pose_samples"]


def pose_samples(pose: F, sigma_translation: float, sigma_rotation: float, samples: int,
                 rng: np.random.Generator) -> F:
    """``samples`` poses ``pose @ D_s`` (S, 4, 4): ``D_s`` a Gaussian rotation vector (radians per axis)
    and a Gaussian translation (metres per axis), both in the gripper frame."""
    z = rng.standard_normal((samples, 6))
    D = np.zeros((samples, 4, 4))
    D[:, :3, :3] = Rotation.from_rotvec(sigma_rotation * z[:, :3]).as_matrix()
    D[:, :3, 3] = sigma_translation * z[:, 3:]
    D[:, 3, 3] = 1.0
    out: F = pose[None] @ D
    return out


def robust_pose(obj: Any, pose: ArrayLike, gripper: Any = None, mu: float = 0.5, *,
                sigma_translation: float = 0.002, sigma_rotation: float = 0.035, sigma_mu: float = 0.1,
                sigma_com: float = 0.0025, sigma_mass: float = 0.0, mass: float | None = None,
                density: float = 1000.0, max_force: float | None = None, gravity: ArrayLike = (0.0, 0.0, -1.0),
                samples: int = 100, seed: int = 0, quantiles: Sequence[float] = (0.05, 0.25),
                rays_per_side: int = 5, patch_depth: float | None = None,
                use_batch: bool | None = None) -> RobustQuality:
    """Robust quality of one parallel-jaw gripper pose on a mesh.

    Per sample (``samples`` of them, drawn from ``numpy.random.default_rng(seed)`` in a fixed order):

    * the gripper pose ``pose @ D`` with ``D`` a rotation by a Gaussian rotation vector
      (``sigma_rotation`` radians per axis) and a Gaussian translation (``sigma_translation`` metres
      per axis), both in the gripper frame (so moving object, pose and gravity together changes
      nothing); the jaws close again from full opening (:func:`graspopt.close_jaws_batch`): one soft
      contact per pad at its patch centroid, outward normals from the mesh, torsion length the sample's
      ``mu`` times the patch's mean radius (at least a ray cell's); a sample that collides, closes on air or below ``min_width``
      is a failure;
    * friction ``mu + sigma_mu z`` (one draw per sample, both pads), clipped at 0;
    * centre of mass: the mesh's (uniform density) plus a Gaussian of ``sigma_com`` metres per axis;
    * mass: ``mass`` or ``density`` times the mesh volume, times ``exp(sigma_mass z - sigma_mass^2 / 2)``.

    Then :func:`graspopt.quality.robust_quality` decides force closure (certified per sample) and, with
    ``max_force``, whether the pads hold the weight: gravity along ``gravity`` (object frame, unit
    direction, ``g = 9.80665 m/s^2``) acting at the sample's centre of mass, each pad's normal force at
    most ``max_force`` newtons.

    Parameters
    ----------
    obj : ObjectMesh, trimesh.Trimesh or str
    pose : array_like (4, 4)
        Gripper frame -> object frame (graspopt's gripper convention: origin midway between the pads,
        ``x`` the closing axis, ``z`` the approach; see :mod:`graspopt.poses.conventions` for others).
    gripper : ParallelJawGripper, optional
    mu : float
        Nominal pad-object friction coefficient.
    sigma_translation, sigma_rotation, sigma_mu, sigma_com, sigma_mass : float
        Standard deviations, ``>= 0`` (metres, radians, friction, metres, log of the mass).
    mass, density, max_force, gravity, quantiles, use_batch
        As in :func:`graspopt.quality.robust_contacts`; ``max_force=None`` skips the weight test.
    samples : int
        ``>= 1``.
    seed : int
        ``>= 0``.
    rays_per_side : int
        Ray grid per pad (:func:`graspopt.close_jaws_batch`).
    patch_depth : float, optional
        Contact patch depth of :func:`graspopt.close_jaws_batch` (default ``gripper.pad_compliance``).

    Returns
    -------
    RobustQuality
        ``valid`` counts the samples whose jaws closed (``"ok"``); ``timings`` adds ``"closing"`` and its
        parts ``"closing_rays"`` (the pad rays and contacts) and ``"closing_collision"`` (the swept boxes).

    Raises
    ------
    GraspInputError
        A bad argument, named in the message.
    """
    from ..mesh import as_object_mesh
    from .._optional import require
    from ..poses.closure import FCL_NEED, SQUARE_MEAN_RADIUS, close_checked_poses, patch_depth_of
    from ..poses._validate import as_gripper, as_poses, as_resolution

    t0 = time.perf_counter()
    T = as_poses(pose, "pose")
    if len(T) != 1 or np.ndim(pose) != 2:
        raise GraspInputError(f"pose: expected one 4x4 pose, got shape {np.shape(pose)}")
    mu0 = as_float(mu, "mu")
    if not (np.isfinite(mu0) and mu0 >= 0):
        raise GraspInputError(f"mu: must be finite and >= 0, got {mu!r}")
    st, sr = check_sigma(sigma_translation, "sigma_translation"), check_sigma(sigma_rotation, "sigma_rotation")
    smu, scom, smass = check_sigma(sigma_mu, "sigma_mu"), check_sigma(sigma_com, "sigma_com"), check_sigma(
        sigma_mass, "sigma_mass")
    S, seed = as_int(samples, "samples", 1), as_int(seed, "seed", 0)
    g = check_gravity(gravity)
    fmax, qs, batched = check_max_force(max_force), check_quantiles(quantiles), _resolve_batch(use_batch)
    grip, rays = as_gripper(gripper), as_resolution(rays_per_side)
    depth = patch_depth_of(patch_depth, grip)
    require(*FCL_NEED, verb="needs")
    mesh = as_object_mesh(obj)
    com0, M = checked_mass(mesh, mass, density)
    rng = np.random.default_rng(seed)
    poses = pose_samples(T[0], st, sr, S, rng)
    mus = np.maximum(mu0 + smu * rng.standard_normal(S), 0.0)
    com = com0[None] + scom * np.einsum("ij,sj->si", T[0, :3, :3], rng.standard_normal((S, 3)))
    masses = M * np.exp(smass * rng.standard_normal(S) - 0.5 * smass ** 2)
    t1 = time.perf_counter()
    # the sampled poses are rigid by construction (products of the checked pose and rotations)
    closed = close_checked_poses(mesh, poses, grip, rays, depth)
    t2 = time.perf_counter()
    ok = np.asarray(closed.ok)
    # a patch of one ray hit is smaller than the ray cell: its radius is taken as the cell's mean radius
    radius = np.maximum(np.nan_to_num(closed.patch_radius), SQUARE_MEAN_RADIUS * closed.cell)
    torsion = np.where(ok[:, None], radius * np.maximum(mus, MIN_TORSION_MU)[:, None], 1.0)
    times = {"sampling": t1 - t0, "closing": t2 - t1, "closing_rays": closed.timings["rays"],
             "closing_collision": closed.timings["collision"]}
    # the samples are graspopt's own, of known shapes and ranges: not checked again field by field
    s = closed_samples(closed.points, closed.normals, ok, np.repeat(mus[:, None], 2, axis=1), torsion, com, masses)
    return decide_samples(s, g, fmax, qs, seed, 1e-6, batched, times, t2)
