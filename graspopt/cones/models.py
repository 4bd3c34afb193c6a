"""Contact models as data: the registry of user-facing models and of the effective cone kinds.

A :class:`ContactModel` is what a user names (``model="point"``): its
parameters, their validation, and which :class:`Kind` of cone a contact gets
in ``d`` dimensions with and without friction.  A :class:`ConeKind` is what
the analyses compute with: the local variables it has (:class:`Role`), its
cone rows (exact, inner or outer pyramid) and the cross-section of its cone
at unit normal force, from which the dual-cone checks, support functions and
closed-form roots of :mod:`graspopt.cones.duals` are derived.

Adding a model is one :data:`MODELS` entry (and, for a new cone shape, one
:data:`KINDS` entry).  The elliptic model needs no new cone: in the variables
``(f_n, f_t1, f_t2 * mu1/mu2)`` its cone is the isotropic point cone of
``mu1`` (the layout scales its second tangent column, see
:attr:`graspopt.cones.Layout.axis_scale`), so every point-contact fast path
and root applies to it unchanged.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import IntEnum
from typing import Callable, Mapping

import numpy as np
from numpy.typing import NDArray

from ..errors import GraspInputError
from .polytopes import Template, TemplateBuilder, cross_section_2d, cross_section_soft, template_exact, \
    template_pair, template_polygon, template_soft_polytope, template_single


class Kind(IntEnum):
    """Effective contact kind: the cone a contact gets once its friction is known."""

    FRICTIONLESS = 0   # f_n >= 0
    TORSION_ONLY = 1   # soft finger without friction: |tau| <= torsion f_n
    PLANAR_POINT = 2   # planar Coulomb: |f_t| <= mu f_n
    POINT = 3          # spatial Coulomb: ||f_t|| <= mu f_n
    SOFT = 4           # ||(f_t / mu, tau / torsion)|| <= f_n


class Role(IntEnum):
    """What a local variable is: its slot in the per-contact ``(f_n, f_t1, f_t2, tau_n)``."""

    NORMAL = 0
    TANGENT1 = 1
    TANGENT2 = 2
    TORSION = 3


@dataclass(frozen=True)
class ConeKind:
    """One effective cone kind.

    Attributes
    ----------
    kind : Kind
    roles : tuple of Role
        The contact's local variables, in order (the normal force first).
    exact : TemplateBuilder
        Cone rows of the exact cone.
    pyramid : TemplateBuilder
        Cone rows of the ``k``-edged inner/outer pyramid (the exact rows when
        the exact cone is already polyhedral).
    cross_section : callable or None
        ``(name, k) -> V (nv, t)``: extreme points of the pyramid's cross-section
        at unit normal force in ``z = (f_t / mu, tau / torsion)`` coordinates;
        ``None`` when the pyramid is the exact cone (the unit ball of ``z``).
    min_k : int
        Fewest pyramid edges/facets the kind accepts.
    """

    kind: Kind
    roles: tuple[Role, ...]
    exact: TemplateBuilder
    pyramid: TemplateBuilder
    cross_section: Callable[[str, int], NDArray[np.float64]] | None = None
    min_k: int = 3

    @property
    def frictional(self) -> bool:
        """Whether the cone has a ``nu = 1/mu`` part (tangential forces)."""
        return Role.TANGENT1 in self.roles

    @property
    def n_tangent(self) -> int:
        return sum(r in (Role.TANGENT1, Role.TANGENT2) for r in self.roles)

    @property
    def has_torsion(self) -> bool:
        return Role.TORSION in self.roles

    def template(self, cone: tuple[str, int]) -> Template:
        """Cone rows of one contact for the parsed ``cones=`` value."""
        if cone[0] == "exact" or self.cross_section is None:
            return self.exact(self.roles)
        if cone[1] < self.min_k:
            raise GraspInputError(f"cones: {self.kind.name.lower()} contacts need k >= {self.min_k} facets, "
                                  f"got {cone[1]}")
        return self.pyramid(self.roles, cone)


_N, _T1, _T2, _TAU = Role.NORMAL, Role.TANGENT1, Role.TANGENT2, Role.TORSION

KINDS: Mapping[Kind, ConeKind] = {
    Kind.FRICTIONLESS: ConeKind(Kind.FRICTIONLESS, (_N,), template_single, template_single),
    Kind.TORSION_ONLY: ConeKind(Kind.TORSION_ONLY, (_N, _TAU), template_pair, template_pair),
    Kind.PLANAR_POINT: ConeKind(Kind.PLANAR_POINT, (_N, _T1), template_pair, template_pair),
    Kind.POINT: ConeKind(Kind.POINT, (_N, _T1, _T2), template_exact, template_polygon, cross_section_2d),
    Kind.SOFT: ConeKind(Kind.SOFT, (_N, _T1, _T2, _TAU), template_exact, template_soft_polytope,
                        cross_section_soft, min_k=6),
}
FRICTIONAL_KINDS = tuple(k for k, spec in KINDS.items() if spec.frictional)


# ----------------------------------------------------------------------------- user-facing models

@dataclass(frozen=True)
class ContactModel:
    """A contact model users name in ``Grasp.from_arrays(..., model=name)``.

    Attributes
    ----------
    name : str
    parameters : tuple of str
        Per-contact :class:`~graspopt.Grasp` fields the model reads besides
        ``mu`` (``"torsion"``, ``"mu2"``, ``"tangent"``); the others are reset to
        their neutral value for its contacts (torsion 0, ``mu2 = mu``).  A
        model reading ``mu2`` has friction ``mu2`` along the second tangent:
        the layout scales that variable's wrench column by ``mu2 / mu``
        (:attr:`~graspopt.cones.Layout.axis_scale`), so its cone is the point
        cone of ``mu`` in the scaled variable.
    spatial : Kind
        Cone kind of a spatial contact with friction (``mu > 0``).
    spatial_frictionless : Kind
        ... and with ``mu = 0``.
    planar : Kind or None
        Cone kind of a planar contact with friction (None: spatial only); a
        planar contact with ``mu = 0`` is frictionless.
    check : callable or None
        ``check(fields, rows)`` raises GraspInputError for bad parameters of
        the contacts ``rows`` (int array) using the model; ``fields`` maps
        ``"mu"``, ``"mu2"``, ``"torsion"`` to (m,) arrays.
    """

    name: str
    parameters: tuple[str, ...]
    spatial: Kind
    spatial_frictionless: Kind
    planar: Kind | None
    check: Callable[[Mapping[str, NDArray[np.float64]], NDArray[np.int64]], None] | None = None

    def kind(self, dim: int, frictional: bool) -> Kind:
        """The effective kind of one of this model's contacts."""
        if dim == 2:
            return self.planar if (frictional and self.planar is not None) else Kind.FRICTIONLESS
        return self.spatial if frictional else self.spatial_frictionless

    @property
    def anisotropic(self) -> bool:
        """Whether the friction differs along the two tangents (a second coefficient ``mu2``)."""
        return "mu2" in self.parameters


def _check_soft(fields: Mapping[str, NDArray[np.float64]], rows: NDArray[np.int64]) -> None:
    tors = fields["torsion"][rows]
    bad = tors <= 0
    if bad.any():
        raise GraspInputError(f"torsion[{int(rows[bad][0])}]: soft contacts need torsion > 0 (metres), "
                              f"got {tors[bad][0]}")


def _check_elliptic(fields: Mapping[str, NDArray[np.float64]], rows: NDArray[np.int64]) -> None:
    mu, mu2 = fields["mu"][rows], fields["mu2"][rows]
    # one axis without friction would make the cone flat: not an elliptic cone, rejected
    bad = (mu > 0) != (mu2 > 0)
    if bad.any():
        i = int(np.flatnonzero(bad)[0])
        raise GraspInputError(f"mu2[{int(rows[i])}]: an elliptic contact needs mu and mu2 both > 0 or both 0, "
                              f"got mu = {mu[i]}, mu2 = {mu2[i]}")


MODELS: Mapping[str, ContactModel] = {
    "frictionless": ContactModel("frictionless", (), Kind.FRICTIONLESS, Kind.FRICTIONLESS, Kind.FRICTIONLESS),
    "point": ContactModel("point", (), Kind.POINT, Kind.FRICTIONLESS, Kind.PLANAR_POINT),
    "soft": ContactModel("soft", ("torsion",), Kind.SOFT, Kind.TORSION_ONLY, None, _check_soft),
    "elliptic": ContactModel("elliptic", ("mu2", "tangent"), Kind.POINT, Kind.FRICTIONLESS, None,
                             _check_elliptic),
}
MODEL_NAMES = tuple(MODELS)


def effective_kind(model: str, dim: int, frictional: bool) -> Kind:
    """The :class:`Kind` of a contact of ``model`` (a registered name)."""
    return MODELS[model].kind(dim, frictional)


def has_torsion(models: tuple[str, ...]) -> bool:
    """Whether any of ``models`` has a torsional moment variable (whatever its friction)."""
    return any(KINDS[MODELS[m].spatial].has_torsion or KINDS[MODELS[m].spatial_frictionless].has_torsion
               for m in set(models))


__all__ = ["ConeKind", "ContactModel", "FRICTIONAL_KINDS", "KINDS", "Kind", "MODELS", "MODEL_NAMES", "Role",
           "Template", "effective_kind", "has_torsion"]
