"""Batched input checks and wrench bases for :mod:`graspopt.batch` (vectorised numpy, no loop over grasps).

Every grasp is put in its normalised frame, as the single-grasp analyses do
(:mod:`graspopt.analysis.frame`): positions centred on the midpoint of the
contacts' bounding box and divided by the power of two ``L`` with
``max |p - centre| / L`` in ``[1/2, 1)``, torsion lengths divided by ``L``.
The local variables of contact ``i`` are ``y = (f_n, f_t / mu, [tau / gamma])``
in the frame ``(-n, t1, t2)`` of :func:`graspopt.grasp.tangent_basis`, so
that every cone is the standard second-order cone (``y = f_n`` alone for
the frictionless model); a point contact with ``mu = 0`` keeps its
tangential variables with zero wrench columns (its cone then holds them at
zero: the frictionless margin ``f_n``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from .._grasp_input import COINCIDENT_RTOL
from .._optional import available
from ..errors import GraspInputError

MODELS = ("point", "soft", "frictionless")
VARIABLES = {"point": 3, "soft": 4, "frictionless": 1}
MU_RANGE = (1e-3, 1e3)       # per-contact mu the kernel takes (0 also); others go to the single-grasp path
TORSION_RANGE = (1e-3, 1e3)  # normalised torsion lengths the kernel takes; others go to the single-grasp path


@dataclass(frozen=True, eq=False)
class Batch:
    """Checked arrays of one batch and their normalised-frame bases.

    Attributes
    ----------
    points, normals : ndarray (N, m, 3)
        World contact points (m) and unit outward normals.
    mu : ndarray (N, m)
        Friction coefficients (0 for frictionless contacts).
    torsion : ndarray (N, m)
        Torsion lengths in metres (soft model; 0 otherwise).
    model : str
    centre : ndarray (N, 3)
        World point at each normalised frame's origin.
    exponent : ndarray (N,)
        ``L = 2**exponent`` metres per normalised unit.
    frames : ndarray (N, m, 3, 3)
        Rows ``(-n, t1, t2)`` per contact.
    basis : ndarray (N, 6, n)
        Wrench basis of the *unscaled* local forces ``(f_n, f_t1, f_t2[, tau])`` (torques about
        the centre, in normalised units).
    scaled : ndarray (N, 6, n)
        ``basis`` with the tangential columns times ``mu`` and the torsion column times the
        normalised torsion length: the basis of ``y``.
    kernel_ok : ndarray (N,) of bool
        Every ``mu`` (and torsion length) in the range the kernel takes.
    """

    points: NDArray[np.float64]
    normals: NDArray[np.float64]
    mu: NDArray[np.float64]
    torsion: NDArray[np.float64]
    model: str
    centre: NDArray[np.float64]
    exponent: NDArray[np.int64]
    frames: NDArray[np.float64]
    basis: NDArray[np.float64]
    scaled: NDArray[np.float64]
    kernel_ok: NDArray[np.bool_]

    @property
    def d(self) -> int:
        """Variables per contact: 4 for soft fingers, 3 for point contacts, 1 for frictionless ones."""
        return VARIABLES[self.model]

    @property
    def scale(self) -> NDArray[np.float64]:
        """Per variable (N, n): the force per unit of ``y`` (``mu``, the normalised torsion length, or 1)."""
        return variable_scale(self.mu, np.ldexp(self.torsion, -self.exponent[:, None]), self.d)


def variable_scale(mu: NDArray[np.float64], gamma: NDArray[np.float64], d: int) -> NDArray[np.float64]:
    """(N, m d): 1 for normal forces, ``mu`` for tangential ones, ``gamma`` for torsional moments."""
    N, m = mu.shape
    out = np.ones((N, m, d))
    if d == 1:
        return out.reshape(N, m)
    out[:, :, 1:3] = mu[:, :, None]
    if d == 4:
        out[:, :, 3] = gamma
    return out.reshape(N, m * d)


def _gi(rows: NDArray[np.intp] | None, g: int) -> int:
    """The caller's index of grasp g (``rows`` maps a group of grasps back to the caller's list)."""
    return int(g if rows is None else rows[g])


def _per_grasp(name: str, value: object, N: int, m: int, rows: NDArray[np.intp] | None = None
               ) -> NDArray[np.float64]:
    arr = np.asarray(value, dtype=float)
    try:
        out = np.broadcast_to(arr if arr.ndim != 1 or arr.shape[0] != N else arr[:, None], (N, m))
    except ValueError:
        raise GraspInputError(f"{name}: shape {arr.shape} does not broadcast to (N, m) = ({N}, {m})") from None
    if not np.isfinite(out).all():
        i = np.argwhere(~np.isfinite(out))[0]
        raise GraspInputError(f"{name}[{_gi(rows, i[0])}, {i[1]}]: must be finite, got {out[tuple(i)]}")
    if (out < 0).any():
        i = np.argwhere(out < 0)[0]
        raise GraspInputError(f"{name}[{_gi(rows, i[0])}, {i[1]}]: must be >= 0, got {out[tuple(i)]}")
    return np.ascontiguousarray(out)


def _positions(points: object, normals: object, rows: NDArray[np.intp] | None = None
               ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    P = np.asarray(points, dtype=float)
    Nn = np.asarray(normals, dtype=float)
    if P.ndim != 3 or P.shape[2] != 3 or P.shape[1] < 2:
        raise GraspInputError(f"points: expected shape (N, m, 3) with m >= 2, got {P.shape}")
    if Nn.shape != P.shape:
        raise GraspInputError(f"normals: shape {Nn.shape} differs from points {P.shape}")
    if available("numba"):   # one compiled pass when every value is good; the checks below name a bad one
        from ._bases import unit_normals
        P, Nn = np.ascontiguousarray(P), np.ascontiguousarray(Nn)
        unit = np.empty_like(Nn)
        if unit_normals(P, Nn, unit):
            return P, unit
    for name, arr in (("points", P), ("normals", Nn)):
        if not np.isfinite(arr).all():
            g, i, _ = np.argwhere(~np.isfinite(arr))[0]
            raise GraspInputError(f"{name}[{_gi(rows, g)}, {i}]: must be finite")
    length = np.sqrt((Nn * Nn).sum(axis=2))
    if not (length > 0).all():
        g, i = np.argwhere(~(length > 0))[0]
        raise GraspInputError(f"normals[{_gi(rows, g)}, {i}]: zero vector")
    return P, Nn / length[:, :, None]


def checked_arrays(points: object, normals: object, mu: object, model: str, torsion: object | None,
                   rows: NDArray[np.intp] | None = None) -> tuple[NDArray[np.float64], NDArray[np.float64],
                                                                 NDArray[np.float64], NDArray[np.float64]]:
    """C-contiguous points, unit normals (N, m, 3), mu and torsion lengths (N, m; zeros where the model has
    none), checked (``GraspInputError`` naming the field; ``rows`` maps grasp indices back to the caller's)."""
    if model not in MODELS:
        raise GraspInputError(f"model: expected one of {MODELS}, got {model!r}")
    P, n = _positions(points, normals, rows)
    N, m, _ = P.shape
    mu_a = np.zeros((N, m)) if model == "frictionless" else _per_grasp("mu", mu, N, m, rows)
    if model == "soft":
        if torsion is None:
            raise GraspInputError("torsion: soft contacts need a torsion length (metres)")
        tor = _per_grasp("torsion", torsion, N, m, rows)
    else:
        tor = np.zeros((N, m))
    return np.ascontiguousarray(P), n, mu_a, tor


def raise_coincident(coincident: NDArray[np.int64], m: int, rows: NDArray[np.intp] | None = None) -> None:
    """``GraspInputError`` for the first grasp with a coincident pair (``i * m + j``, -1 for none)."""
    if (coincident >= 0).any():
        g = int(np.argmax(coincident >= 0))
        i, j = divmod(int(coincident[g]), m)
        g = _gi(rows, g)
        raise GraspInputError(f"points[{g}, {j}]: coincides with points[{g}, {i}] (closer than "
                              f"{COINCIDENT_RTOL:g} of the grasp's size)")


def prepare(points: object, normals: object, mu: object, model: str, torsion: object | None,
            rows: NDArray[np.intp] | None = None) -> Batch:
    """Check the inputs (``GraspInputError`` naming the field) and build the bases (module docstring;
    compiled in :mod:`graspopt.batch._bases`)."""
    P, n, mu_a, tor = checked_arrays(points, normals, mu, model, torsion, rows)
    N, m, _ = P.shape
    from ._bases import bases
    from ._launch import launch

    d = VARIABLES[model]
    with launch(N):
        centre, exponent, frames, basis, scaled, gamma, coincident = bases(P, n, mu_a, tor, d, COINCIDENT_RTOL)
    raise_coincident(coincident, m, rows)
    fr = mu_a > 0
    ok = np.all((mu_a == 0) | ((mu_a >= MU_RANGE[0]) & (mu_a <= MU_RANGE[1])), axis=1)
    if d == 4:
        ok &= np.all((gamma >= TORSION_RANGE[0]) & (gamma <= TORSION_RANGE[1]), axis=1) & fr.all(axis=1)
    return Batch(points=P, normals=n, mu=mu_a, torsion=tor, model=model, centre=centre, exponent=exponent,
                 frames=frames, basis=basis, scaled=scaled, kernel_ok=ok)


def world_forces(b: Batch, rows: NDArray[np.intp], local: NDArray[np.float64]) -> tuple[
        NDArray[np.float64], NDArray[np.float64] | None]:
    """World-frame forces (len(rows), m, 3) and, for soft fingers, torsional moments (N m) of the local
    forces ``local`` (len(rows), m, d) of the grasps ``rows``."""
    k = min(b.d, 3)
    forces = np.einsum("gmk,gmkj->gmj", local[:, :, :k], b.frames[rows][:, :, :k])
    moments = np.ldexp(local[:, :, 3], b.exponent[rows][:, None]) if b.d == 4 else None
    return forces, moments


def world_wrenches(b: Batch, rows: NDArray[np.intp], ref: NDArray[np.float64],
                   c: NDArray[np.float64]) -> NDArray[np.float64]:
    """Normalised-frame dual wrenches ``c`` of the grasps ``rows`` as unit world wrenches with torques
    about ``ref`` (per row): ``(c_f + (c_t / L) x (ref - centre), c_t / L)``, scaled to order 1 before
    squaring (torques over a tiny ``L`` would overflow)."""
    L = np.ldexp(1.0, b.exponent[rows])[:, None]
    ct = c[:, 3:] / L
    w = np.concatenate([c[:, :3] + np.cross(ct, ref - b.centre[rows]), ct], axis=1)
    w /= np.abs(w).max(axis=1, keepdims=True)
    out: NDArray[np.float64] = w / np.sqrt((w * w).sum(axis=1))[:, None]
    return out
