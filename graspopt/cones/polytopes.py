"""Cone rows of one contact (exact cones and polyhedral pyramids) and the pyramids' cross-sections.

A template is ``(cone kind, rows, row, col, coeff, scale)``: the COO entries
of one contact's block of ``M(nu)``, with ``col`` the position among the
contact's variables and ``scale`` saying what multiplies ``coeff``
(:class:`Scale`).  Normal coefficients are constants, so ``M a = h`` picks
them (see :func:`graspopt.cones.cone_margins`).

Pyramids with ``k`` edges: the ``k``-gon of a point contact is inscribed in
the unit friction circle (inner: facets at ``cos(pi/k)``) or circumscribes it
(outer); the soft finger's polytope in ``(f_t / mu, tau / torsion)`` has ``k``
facets with Fibonacci-sphere normals, scaled to be inscribed or circumscribed.
"""

from __future__ import annotations

from enum import IntEnum
from typing import Any, Callable, Sequence, Tuple

import numpy as np
from numpy.typing import NDArray

from .._caches import lru
from ..errors import GraspInputError

# (cone kind, rows, row, col, coefficient, scale) of one contact's block
Template = Tuple[str, int, NDArray[np.int64], NDArray[np.int64], NDArray[np.float64], NDArray[np.int64]]
TemplateBuilder = Callable[..., Template]

_TORSION_ROLE = 3   # Role.TORSION (models.py imports this module)


class Scale(IntEnum):
    """What multiplies a cone-row coefficient."""

    CONST = 0   # 1
    NU = 1      # nu = 1/mu of the contact
    GAMMA = 2   # 1/torsion of the contact


def _scale_of(role: int) -> Scale:
    return Scale.CONST if role == 0 else Scale.GAMMA if role == _TORSION_ROLE else Scale.NU


def _template(cone: str, rows: int, r: Sequence[int] | NDArray[Any], c: Sequence[int] | NDArray[Any],
              v: Sequence[float] | NDArray[Any], s: Sequence[int] | NDArray[Any]) -> Template:
    return (cone, rows, np.asarray(r, dtype=np.int64), np.asarray(c, dtype=np.int64), np.asarray(v, dtype=float),
            np.asarray(s, dtype=np.int64))


def template_single(roles: Sequence[int], cone: tuple[str, int] | None = None) -> Template:
    """``f_n >= 0``."""
    return _template("nonneg", 1, [0], [0], [1.0], [Scale.CONST])


def template_pair(roles: Sequence[int], cone: tuple[str, int] | None = None) -> Template:
    """``f_n >= |s y|`` as two half-planes (exact: the planar and torsion-only cones are polyhedral)."""
    sc = _scale_of(roles[1])
    return _template("nonneg", 2, [0, 0, 1, 1], [0, 1, 0, 1], [1.0, -1.0, 1.0, 1.0],
                     [Scale.CONST, sc, Scale.CONST, sc])


def template_exact(roles: Sequence[int], cone: tuple[str, int] | None = None) -> Template:
    """The second-order cone ``f_n >= ||(nu f_t, tau / torsion)||`` (diagonal rows)."""
    j = np.arange(len(roles))
    return _template("soc", len(roles), j, j, np.ones(len(roles)), [_scale_of(r) for r in roles])


def template_polygon(roles: Sequence[int], cone: tuple[str, int]) -> Template:
    """The inner/outer ``k``-gon pyramid of a point contact: ``c f_n - nu (cos t, sin t) . f_t >= 0``."""
    name, k = cone
    theta = 2 * np.pi * (np.arange(k) + 0.5) / k
    c = np.cos(np.pi / k) if name == "inner" else 1.0
    coeff = np.stack([np.full(k, c), -np.cos(theta), -np.sin(theta)], axis=1)
    return _template("nonneg", k, np.repeat(np.arange(k), 3), np.tile([0, 1, 2], k), coeff.ravel(),
                     np.tile([Scale.CONST, Scale.NU, Scale.NU], k))


def template_soft_polytope(roles: Sequence[int], cone: tuple[str, int]) -> Template:
    """The inner/outer ``k``-facet pyramid of a soft finger."""
    name, k = cone
    normals, r_in, _ = soft_polytope(k)
    c = r_in if name == "inner" else 1.0
    coeff = np.column_stack([np.full(k, c), -normals])
    return _template("nonneg", k, np.repeat(np.arange(k), 4), np.tile([0, 1, 2, 3], k), coeff.ravel(),
                     np.tile([Scale.CONST, Scale.NU, Scale.NU, Scale.GAMMA], k))


def cross_section_2d(name: str, k: int) -> NDArray[np.float64]:
    """Vertices (k, 2) of the point pyramid's cross-section in ``f_t / (mu f_n)``."""
    theta = 2 * np.pi * np.arange(k) / k
    rad = 1.0 if name == "inner" else 1.0 / np.cos(np.pi / k)
    out: NDArray[np.float64] = rad * np.stack([np.cos(theta), np.sin(theta)], axis=1)
    return out


def cross_section_soft(name: str, k: int) -> NDArray[np.float64]:
    """Vertices (nv, 3) of the soft pyramid's cross-section in ``(f_t / mu, tau / torsion) / f_n``."""
    _, r_in, verts = soft_polytope(k)
    return verts * (r_in if name == "inner" else 1.0)


def _fibonacci(k: int) -> NDArray[np.float64]:
    i = np.arange(k) + 0.5
    z = 1.0 - 2.0 * i / k
    r = np.sqrt(1.0 - z * z)
    phi = np.pi * (3.0 - np.sqrt(5.0)) * i
    return np.stack([r * np.cos(phi), r * np.sin(phi), z], axis=1)


@lru("soft-finger polytopes", 64)
def soft_polytope(k: int) -> tuple[NDArray[np.float64], float, NDArray[np.float64]]:
    """Facet normals, inscribed offset and unit-offset vertices of the soft polytope."""
    from scipy.spatial import HalfspaceIntersection

    if k < 6:
        raise GraspInputError(f"cones: soft contacts need k >= 6 facets, got {k}")
    normals = _fibonacci(k)
    hs = np.hstack([normals, -np.ones((k, 1))])
    verts = HalfspaceIntersection(hs, np.zeros(3)).intersections
    radius = float(np.linalg.norm(verts, axis=1).max())
    return normals, 1.0 / radius, verts
