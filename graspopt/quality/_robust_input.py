"""Checks of the sampled contact sets given to :func:`graspopt.quality.robust_quality`.

Every field is checked here once, vectorised, with :class:`~graspopt.errors.GraspInputError` naming it
(and the first bad sample and contact).  Rows of invalid samples are not read: they may hold NaN.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Optional, Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .._grasp_input import COINCIDENT_RTOL, per_contact
from .._numbers import as_float, as_float_array
from ..errors import GraspInputError
from ..mesh import ObjectMesh
from ._robust_sampling import Perturbation, mass_properties

F = NDArray[np.float64]
MODELS = ("point", "soft", "frictionless")
#: two contacts of a sample closer than this share of the sample's size make it degenerate (a failure)
DEGENERATE_RTOL = 1e3 * COINCIDENT_RTOL


@dataclass(frozen=True, eq=False)
class Samples:
    """Checked sample arrays (S samples of m contacts), invalid rows zeroed."""

    points: F                  # (S, m, 3)
    normals: F                 # (S, m, 3), unit
    valid: NDArray[np.bool_]   # (S,) given valid and not degenerate
    degenerate: int            # valid as given, but two contacts coincide
    mu: F                      # (S, m)
    torsion: Optional[F]       # (S, m), soft fingers only
    com: Optional[F]           # (S, 3)
    mass: Optional[F]          # (S,)
    model: str


def _first(mask: NDArray[np.bool_]) -> tuple[int, ...]:
    return tuple(int(i) for i in np.argwhere(mask)[0])


def _where(name: str, idx: tuple[int, ...]) -> str:
    return f"{name}[{', '.join(str(i) for i in idx)}]"


def _valid(valid: ArrayLike | None, S: int) -> NDArray[np.bool_]:
    if valid is None:
        return np.ones(S, dtype=bool)
    v = np.asarray(valid)
    if v.dtype != np.bool_:
        raise GraspInputError(f"valid: expected an array of booleans, got dtype {v.dtype}")
    if v.shape != (S,):
        raise GraspInputError(f"valid: expected shape ({S},) like the samples, got {v.shape}")
    out: NDArray[np.bool_] = v.copy()
    return out


def _contacts(points: ArrayLike, normals: ArrayLike, valid: ArrayLike | None
              ) -> tuple[F, F, NDArray[np.bool_]]:
    P = as_float_array(points, "points")
    N = as_float_array(normals, "normals")
    if P.ndim != 3 or P.shape[2] != 3 or P.shape[0] < 1 or P.shape[1] < 2:
        raise GraspInputError(f"points: expected shape (S, m, 3) with S >= 1 samples of m >= 2 contacts, "
                              f"got {P.shape}")
    if N.shape != P.shape:
        raise GraspInputError(f"normals: expected shape {P.shape} like points, got {N.shape}")
    ok = _valid(valid, P.shape[0])
    P, N = np.where(ok[:, None, None], P, 0.0), np.where(ok[:, None, None], N, 0.0)
    for name, arr in (("points", P), ("normals", N)):
        bad = ~np.isfinite(arr)
        if bad.any():
            raise GraspInputError(f"{_where(name, _first(bad)[:2])}: must be finite in a valid sample "
                                  "(mark the sample invalid instead)")
    length = np.sqrt((N * N).sum(axis=2))
    bad = ok[:, None] & ~(length > 0)
    if bad.any():
        raise GraspInputError(f"{_where('normals', _first(bad))}: zero vector")
    N = N / np.where(length > 0, length, 1.0)[:, :, None]
    return P, N, ok


def _per_sample(value: ArrayLike, S: int, m: int, name: str, positive: bool) -> F:
    """A scalar, (S,) or (S, m) array broadcast to (S, m), finite and >= 0 (> 0 if ``positive``)."""
    arr = as_float_array(value, name)
    if arr.ndim == 1 and arr.shape[0] == S:
        arr = arr[:, None]
    elif not (arr.ndim == 0 or arr.shape == (S, m)):
        raise GraspInputError(f"{name}: expected a number, shape ({S},) or ({S}, {m}), got {arr.shape}")
    out = np.ascontiguousarray(np.broadcast_to(arr, (S, m)), dtype=float)
    bad = ~np.isfinite(out) | ((out <= 0) if positive else (out < 0))
    if bad.any():
        idx = _first(bad)
        rule = "positive" if positive else ">= 0"
        raise GraspInputError(f"{_where(name, idx)}: must be finite and {rule}, got {out[idx]}")
    return out


def _com_mass(com: ArrayLike | None, mass: ArrayLike | None, S: int) -> tuple[F, F]:
    if com is None or mass is None:
        name = "com" if com is None else "mass"
        raise GraspInputError(f"{name}: required with max_force (the weight test needs each sample's centre "
                              "of mass and mass)")
    c = as_float_array(com, "com")
    if c.shape not in ((3,), (S, 3)):
        raise GraspInputError(f"com: expected shape (3,) or ({S}, 3), got {c.shape}")
    c = np.ascontiguousarray(np.broadcast_to(c, (S, 3)), dtype=float)
    if not np.isfinite(c).all():
        raise GraspInputError(f"{_where('com', _first(~np.isfinite(c))[:1])}: must be finite")
    ms = as_float_array(mass, "mass")
    if ms.shape not in ((), (S,)):
        raise GraspInputError(f"mass: expected a number or shape ({S},), got {ms.shape}")
    ms = np.ascontiguousarray(np.broadcast_to(ms, (S,)), dtype=float)
    bad = ~(np.isfinite(ms) & (ms > 0))
    if bad.any():
        i = int(np.flatnonzero(bad)[0])
        raise GraspInputError(f"mass[{i}]: must be positive and finite (kg), got {ms[i]}")
    return c, ms


def degenerate_samples(P: F) -> NDArray[np.bool_]:
    """(S,) whether two contacts of a sample lie within :data:`DEGENERATE_RTOL` of its size of each other."""
    S, m, _ = P.shape
    centre = P.mean(axis=1, keepdims=True)
    size = np.abs(P - centre).max(axis=(1, 2))
    diff = P[:, :, None, :] - P[:, None, :, :]
    dist = np.sqrt((diff * diff).sum(axis=3))
    dist[:, np.arange(m), np.arange(m)] = np.inf
    out: NDArray[np.bool_] = dist.min(axis=(1, 2)) <= DEGENERATE_RTOL * np.maximum(size, 1e-300)
    return out


def check_samples(points: ArrayLike, normals: ArrayLike, valid: ArrayLike | None, mu: ArrayLike,
                  com: ArrayLike | None, mass: ArrayLike | None, model: str, torsion: ArrayLike | None,
                  weight: bool) -> Samples:
    """All sample fields checked; ``weight``: the weight test runs, so ``com`` and ``mass`` are needed."""
    if model not in MODELS:
        raise GraspInputError(f"model: expected one of {MODELS}, got {model!r}")
    P, N, ok = _contacts(points, normals, valid)
    S, m, _ = P.shape
    mus = np.zeros((S, m)) if model == "frictionless" else _per_sample(mu, S, m, "mu", positive=False)
    tor = None
    if model == "soft":
        if torsion is None:
            raise GraspInputError("torsion: soft contacts need a torsion length (metres)")
        tor = _per_sample(torsion, S, m, "torsion", positive=True)
    c, ms = _com_mass(com, mass, S) if weight else (None, None)
    degenerate = ok & degenerate_samples(P)
    return Samples(points=P, normals=N, valid=ok & ~degenerate, degenerate=int(degenerate.sum()), mu=mus,
                   torsion=tor, com=c, mass=ms, model=model)


def closed_samples(points: F, normals: F, valid: NDArray[np.bool_], mu: F, torsion: F, com: F, mass: F) -> Samples:
    """:class:`Samples` of soft contacts built by graspopt itself (``robust_pose``'s closed jaws): every
    field already has its shape, finite where ``valid``, ``mu >= 0``, ``torsion > 0``, ``mass > 0``, so only
    what :func:`check_samples` would change is done (invalid rows zeroed, normals rescaled to unit length in
    the same operations, degenerate samples found)."""
    P, N = np.where(valid[:, None, None], points, 0.0), np.where(valid[:, None, None], normals, 0.0)
    length = np.sqrt((N * N).sum(axis=2))
    N = N / np.where(length > 0, length, 1.0)[:, :, None]
    degenerate = valid & degenerate_samples(P)
    return Samples(points=P, normals=N, valid=valid & ~degenerate, degenerate=int(degenerate.sum()),
                   mu=np.ascontiguousarray(mu, dtype=float), torsion=np.ascontiguousarray(torsion, dtype=float),
                   com=np.ascontiguousarray(com, dtype=float), mass=np.ascontiguousarray(mass, dtype=float),
                   model="soft")


def check_gravity(gravity: ArrayLike) -> F:
    """The unit gravity direction (object frame) from a finite nonzero 3-vector."""
    g = as_float_array(gravity, "gravity")
    if g.shape != (3,) or not np.isfinite(g).all():
        raise GraspInputError(f"gravity: expected a finite direction of shape (3,), got {np.asarray(g).tolist()}")
    norm = math.hypot(*g.tolist())
    if not norm > 0:
        raise GraspInputError("gravity: zero direction")
    out: F = g / norm
    return out


def check_max_force(max_force: object) -> Optional[float]:
    if max_force is None:
        return None
    f = as_float(max_force, "max_force")
    if not (math.isfinite(f) and f > 0):
        raise GraspInputError(f"max_force: must be positive and finite (newtons per contact), got {max_force!r}")
    return f


def check_quantiles(quantiles: Sequence[float]) -> tuple[float, ...]:
    q = as_float_array(quantiles, "quantiles")
    if q.ndim != 1 or not len(q):
        raise GraspInputError(f"quantiles: expected a non-empty sequence of numbers, got {q.shape}")
    bad = ~((q > 0) & (q < 1))
    if bad.any():
        i = int(np.flatnonzero(bad)[0])
        raise GraspInputError(f"quantiles[{i}]: must lie strictly between 0 and 1, got {q[i]}")
    return tuple(float(v) for v in q)


#: given contacts farther than this share of the object's size from its surface are refused
ON_SURFACE_RTOL = 0.01


def check_contacts(points: ArrayLike, normals: ArrayLike, mu: ArrayLike) -> tuple[F, F, F]:
    """The given contacts (m, 3), unit normals and per-contact friction (m,), checked."""
    P, N = as_float_array(points, "points"), as_float_array(normals, "normals")
    if P.ndim != 2 or P.shape[1] != 3 or P.shape[0] < 2:
        raise GraspInputError(f"points: expected shape (m, 3) with m >= 2 contacts, got {P.shape}")
    if N.shape != P.shape:
        raise GraspInputError(f"normals: expected shape {P.shape} like points, got {N.shape}")
    for name, arr in (("points", P), ("normals", N)):
        if not np.isfinite(arr).all():
            raise GraspInputError(f"{name}[{int(np.argwhere(~np.isfinite(arr))[0, 0])}]: must be finite")
    length = np.sqrt((N * N).sum(axis=1))
    if not (length > 0).all():
        raise GraspInputError(f"normals[{int(np.flatnonzero(~(length > 0))[0])}]: zero vector")
    mus = per_contact(mu, len(P), "mu")
    if not (mus >= 0).all():
        raise GraspInputError(f"mu[{int(np.flatnonzero(~(mus >= 0))[0])}]: must be >= 0, got {mus[~(mus >= 0)][0]}")
    return P, N / length[:, None], mus


def check_sigma(value: object, name: str) -> float:
    """A finite number >= 0 (a standard deviation, a density)."""
    v = as_float(value, name)
    if not (math.isfinite(v) and v >= 0):
        raise GraspInputError(f"{name}: must be finite and >= 0, got {value!r}")
    return v


def check_on_surface(P: F, N: F, q_normals: F,
                      dist: F, size: float) -> None:
    """Refuse contacts off the surface (another frame or units?) or with inward normals."""
    far = dist > ON_SURFACE_RTOL * size
    if far.any():
        i = int(np.flatnonzero(far)[0])
        raise GraspInputError(f"points[{i}]: {dist[i]:.3g} m from the object's surface (object is {size:.3g} m "
                              "across): contacts must lie on the mesh, in its frame and units")
    inward = (N * q_normals).sum(axis=1) < -0.5
    if inward.any():
        i = int(np.flatnonzero(inward)[0])
        raise GraspInputError(f"normals[{i}]: points into the object; graspopt takes outward surface normals")


def torsion_rows(torsion: ArrayLike | None, S: int, m: int) -> F | None:
    """The torsion lengths of the given contacts (a number or (m,)) for every sample, (S, m)."""
    if torsion is None:
        return None
    t = as_float_array(torsion, "torsion")
    if t.shape not in ((), (m,)):
        raise GraspInputError(f"torsion: expected a number or shape ({m},), got {t.shape}")
    out: F = np.broadcast_to(t, (S, m))
    return out


def check_perturbation(position: object, correlation: object, mu: object, com: object, mass: object) -> Perturbation:
    """The standard deviations of :func:`graspopt.quality.robust_contacts`, each finite and >= 0."""
    rho = check_sigma(correlation, "position_correlation")
    if rho > 1:
        raise GraspInputError(f"position_correlation: must lie in [0, 1], got {correlation!r}")
    return Perturbation(position=check_sigma(position, "sigma_position"), correlation=rho,
                        mu=check_sigma(mu, "sigma_mu"), com=check_sigma(com, "sigma_com"),
                        mass=check_sigma(mass, "sigma_mass"))


def checked_mass(obj: ObjectMesh, mass: object, density: object) -> tuple[F, float]:
    """``(centre of mass, mass)`` of the object (:func:`~graspopt.quality._robust_sampling.mass_properties`)."""
    rho = check_sigma(density, "density")
    given = None if mass is None else as_float(mass, "mass")
    com, M = mass_properties(obj, given, rho)
    if not (math.isfinite(M) and M > 0):
        name = "mass" if mass is not None else "density"
        raise GraspInputError(f"{name}: the object's mass must be positive and finite (kg), got {M!r}")
    return com, M
