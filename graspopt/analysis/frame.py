"""The normalised frame of a grasp: contacts centred and scaled to unit size.

Floating point represents a grasp at any scale and position, but the
programs do not: a wrench basis built from contacts 5e-13 m apart, or
1e158 m apart (whose squared distances overflow), or with torques taken
about a point 1e9 m away, is numerically rank-deficient or not finite.
:func:`graspopt.force_closure`, :func:`graspopt.min_friction`,
:func:`graspopt.distribute_forces`, :func:`graspopt.wrench_resistance`,
:func:`graspopt.quality.task_resistance` and
:func:`graspopt.analysis.sensitivity.margin_gradient` therefore build their
programs for :func:`normalise`'s grasp:

* positions ``p' = (p - centre) / L`` with ``centre`` the midpoint of the
  contacts' bounding box and ``L`` the power of two with
  ``max |p - centre| / L`` in ``[1/2, 1)`` (so the map is exact in floating
  point for normal numbers), normals and friction coefficients bit for bit;
* soft-finger torsion lengths ``gamma' = gamma / L`` (they are lengths);
* torques about the origin of the new frame, i.e. about ``centre``.

Forces are unchanged; a torsional moment ``tau'`` is ``tau' * L`` N m.  A
wrench ``w = (f, t)`` with its torque about ``grasp.reference`` reads
``w' = (f, (t + (reference - centre) x f) / L)``; a separating (dual)
wrench ``c'`` with ``c' . w' >= 0`` for all contact wrenches maps back to
``c = (c'_f + (c'_t / L) x (reference - centre), c'_t / L)`` with
``c . w = c' . w'`` (:meth:`NormalFrame.dual_to_world`).

A grasp whose largest coordinate range is already within ``[1/128, 512]``
m and whose reference lies within four such ranges of every contact is
its own normalised grasp (``NormalFrame.grasp_is_world``): the
programs take torques about the reference divided by the largest lever
arm, which is as well conditioned, and the maps return their argument.

An analysis uses it as :func:`graspopt.force_closure` does: build the
layout of ``frame.grasp``, map external wrenches in with
:meth:`NormalFrame.wrench_to_frame`, and separating wrenches, torsional
moments and position gradients out with the ``*_to_world`` methods.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from ..errors import GraspInputError
from ..grasp import Grasp

_MIN_TORSION = 1e-300   # a normalised torsion length below this cannot be told from 0


class NormalFrame:
    """A grasp in its normalised frame (see the module docstring) and the maps back to the world.

    Attributes
    ----------
    grasp : Grasp
        The normalised grasp (reference at its origin unless ``grasp_is_world``).
    centre : ndarray (d,)
        World point at the origin of the normalised frame, metres.
    exponent : int
        ``L = 2**exponent`` metres is one normalised unit of length.
    offset : ndarray (d,)
        ``world.reference - centre``, metres.
    grasp_is_world : bool
        The normalised grasp is the world grasp itself (no map at all).
    """

    __slots__ = ("grasp", "centre", "exponent", "offset", "grasp_is_world", "_dual")
    grasp: Grasp
    centre: NDArray[np.float64]
    exponent: int
    offset: NDArray[np.float64]
    grasp_is_world: bool
    _dual: tuple[float, NDArray[np.float64], int] | None

    def __init__(self, grasp: Grasp, centre: NDArray[np.float64], exponent: int, offset: NDArray[np.float64],
                 grasp_is_world: bool = False) -> None:
        self.grasp, self.centre, self.exponent, self.offset = grasp, centre, exponent, offset
        self.grasp_is_world, self._dual = grasp_is_world, None

    @property
    def length(self) -> float:
        """``L`` in metres."""
        return float(np.ldexp(1.0, self.exponent))

    def dual_to_world(self, c: NDArray[np.float64]) -> NDArray[np.float64]:
        """A unit dual wrench ``c'`` of the normalised frame as a unit world wrench (torque about ``reference``).

        ``c = (c'_f + (c'_t / L) x offset, c'_t / L)`` up to a positive factor, computed
        as ``(c'_f L / s + c'_t x (offset / s), c'_t / s)`` with ``s = max(L, |offset|)``
        (a power of two) so that nothing overflows.
        """
        if self.grasp_is_world:
            return c
        if self._dual is None:
            self._dual = self._dual_map()
        lam, off, e = self._dual
        d = len(off)
        out = np.empty(len(c))
        if d == 3:
            out[0] = c[0] * lam + (c[4] * off[2] - c[5] * off[1])
            out[1] = c[1] * lam + (c[5] * off[0] - c[3] * off[2])
            out[2] = c[2] * lam + (c[3] * off[1] - c[4] * off[0])
        else:
            out[0] = c[0] * lam - c[2] * off[1]
            out[1] = c[1] * lam + c[2] * off[0]
        out[d:] = np.ldexp(c[d:], -e)
        scale = float(np.maximum.reduce(np.abs(out)))
        if not (scale > 0 and np.isfinite(scale)):
            raise GraspInputError("reference: the separating wrench about this point is not representable")
        out /= scale
        unit: NDArray[np.float64] = out / np.sqrt(out @ out)
        return unit

    def _dual_map(self) -> tuple[float, NDArray[np.float64], int]:
        """``(L / s, offset / s, log2 s)`` for :meth:`dual_to_world`."""
        big = float(np.maximum.reduce(np.abs(self.offset)))
        e = self.exponent if big < self.length else int(np.frexp(big)[1])
        return float(np.ldexp(1.0, self.exponent - e)), np.ldexp(self.offset, -e), e

    def wrench_to_frame(self, w: NDArray[np.float64]) -> NDArray[np.float64]:
        """A world wrench (torque about ``reference``) in the normalised frame: ``(f, (t + offset x f) / L)``."""
        if self.grasp_is_world:
            return np.asarray(w, dtype=float)
        d = len(self.centre)
        half = 3 if d == 3 else 2
        f, t = np.asarray(w[:half], dtype=float), np.asarray(w[half:], dtype=float)
        arm = np.cross(self.offset, f) if d == 3 else np.array([self.offset[0] * f[1] - self.offset[1] * f[0]])
        return np.concatenate([f, np.ldexp(t + arm, -self.exponent)])

    def torsion_to_world(self, tau: NDArray[np.float64]) -> NDArray[np.float64]:
        """Torsional moments of the normalised frame in N m (``tau' * L``)."""
        if self.grasp_is_world:
            return tau
        out: NDArray[np.float64] = np.ldexp(tau, self.exponent)
        return out

    def gradient_to_world(self, grad: NDArray[np.float64]) -> NDArray[np.float64]:
        """``d q / d p`` from ``d q / d p'`` for a scale-free quantity ``q`` (``grad' / L``, units 1/m)."""
        out: NDArray[np.float64] = np.ldexp(grad, -self.exponent)
        return out


def normalise(grasp: Grasp) -> NormalFrame:
    """``grasp`` in its normalised frame (module docstring; cached on the grasp, which is immutable).

    Raises
    ------
    GraspInputError
        ``torsion[i]`` when a soft finger's torsion length is too small next to
        the contact spread to be represented (``gamma / L < 1e-300``).
    """
    cache = grasp.layout_cache
    hit: NormalFrame | None = cache.get(_CACHE_KEY)
    if hit is None:
        hit = cache[_CACHE_KEY] = _normalise(grasp)   # idempotent: two threads build equal frames
    return hit


_CACHE_KEY = "normal frame"   # its entry in Grasp.layout_cache (layout keys are tuples)


_MODERATE = 2.0 ** 8   # coordinate ranges within [2/_MODERATE, 2 _MODERATE] m need no rescaling
_ZERO = tuple(np.zeros(d) for d in range(4))   # constant offsets of the identity frame, by dimension
for _z in _ZERO:
    _z.setflags(write=False)


def _normalise(grasp: Grasp) -> NormalFrame:
    # recorded by the grasp's own validation (m > 1): largest coordinate range, bound on max |p - reference|
    span, reach = grasp.__dict__.get("_span"), grasp.__dict__.get("_reach")
    if span is not None and reach is not None and 2.0 / _MODERATE <= span <= 2.0 * _MODERATE and reach <= 4.0 * span:
        # well scaled, torques about a point near the contacts: the grasp itself (exactly)
        return NormalFrame(grasp, grasp.reference, 0, _ZERO[grasp.dim], grasp_is_world=True)
    pts = grasp.points
    lo, hi = np.minimum.reduce(pts, axis=0), np.maximum.reduce(pts, axis=0)
    centre = lo * 0.5 + hi * 0.5                # no overflow, unlike (lo + hi) / 2
    rel = pts - centre                          # |rel| <= (hi - lo) / 2: finite
    spread = float(np.maximum.reduce(np.abs(rel), axis=None))
    exponent = int(np.frexp(spread)[1]) if spread > 0 else 0
    points = np.ldexp(rel, -exponent)
    torsion = np.ldexp(grasp.torsion, -exponent)
    bad = (grasp.torsion > 0) & (torsion < _MIN_TORSION)   # torsion is 0 for the models without it
    if bad.any():
        i = int(np.flatnonzero(bad)[0])
        raise GraspInputError(f"torsion[{i}]: {grasp.torsion[i]} m is too small next to the contact spread "
                              f"{spread:.3g} m to be represented")
    g = object.__new__(Grasp)
    g._set(points, grasp.normals, grasp.mu, grasp.models, torsion, np.zeros(grasp.dim), grasp.mu2, grasp.tangent)
    return NormalFrame(g, centre, exponent, grasp.reference - centre)
