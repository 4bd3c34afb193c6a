"""Contact force variables, their cones (exact or polyhedral) and the wrench basis.

Every analysis works on the *local* force coordinates of the contacts,
stacked contact by contact: ``f_n`` (normal, pushing), then ``f_t1, f_t2``
(tangential, in the frame of :meth:`graspopt.Grasp.frames`) for frictional
contacts, then ``tau_n`` (torsional moment about the inward normal) for soft
fingers (:class:`Role`).  For an elliptic contact the second tangential
variable is ``f_t2 * mu / mu2`` (see :attr:`Layout.axis_scale`), which makes
its cone the point cone of ``mu``.  :class:`Layout` holds

* ``basis``: the wrench basis ``W`` with ``W @ x`` the object wrench
  (torque rows about ``grasp.reference``, divided by ``length`` for
  conditioning -- see :attr:`Layout.length`);
* the cone rows ``M(nu) = M0 + nu * M1`` with ``nu = 1/mu``: the contact
  forces are admissible iff ``M x`` lies in the product cone ``cones``.
  ``M`` is built so that ``M @ a = h`` where ``a`` picks the normal
  components; ``M (x - s a) in K`` then reads "every contact force is at
  least ``s`` inside its cone" (:func:`cone_margins`).

Exact cones are second-order cones (``("soc", 3)`` point and elliptic,
``("soc", 4)`` soft).  Planar friction cones are exactly two half-planes.
The polyhedral pyramids with ``k`` edges (``3 <= k <= 4096``, see
:func:`parse_cones`):

* ``("inner", k)``: the edges lie on the exact cone surface (the k-gon is
  inscribed in the friction circle, or ellipse) -- a subset of the exact
  cone, so it misses some force-closure grasps;
* ``("outer", k)``: the k-gon circumscribes the friction circle (ellipse) --
  a superset, so it accepts some grasps that are not force closure.

For soft fingers the polyhedral cross-section of the unit ball in
``(f_t/mu, tau/torsion)`` space has ``k`` facets with Fibonacci-sphere
normals (``k >= 6``), scaled to be inscribed (inner) or circumscribed
(outer).

The contact models and cone kinds are data (:mod:`graspopt.cones.models`);
the modules: ``models`` and ``polytopes`` (what each model's cone is),
``spec`` (``cones=``), ``structure`` and ``layout`` (variables, basis and
rows of a grasp), ``margins`` (primal margins and roots), ``duals`` (dual
margins and roots), ``certificates`` (the friction of a separating wrench).
"""

from .certificates import certificate_root, certificate_root_estimate
from .duals import DUAL_ZERO_RTOL, contact_abs_max, dual_margins, dual_roots, idle_contacts
from .layout import Layout, build_layout, contact_kinds
from .margins import cone_margins, margin_roots
from .models import FRICTIONAL_KINDS, KINDS, MODEL_NAMES, MODELS, ConeKind, ContactModel, Kind, Role, has_torsion
from .polytopes import Scale, soft_polytope
from .spec import MAX_PYRAMID_EDGES, MIN_PYRAMID_EDGES, ConeSpec, parse_cones
from .structure import Block, Structure

# names other modules import from before the package split
_soft_polytope = soft_polytope
FRICTIONLESS, TORSION_ONLY, PLANAR_POINT, POINT, SOFT = (Kind.FRICTIONLESS, Kind.TORSION_ONLY, Kind.PLANAR_POINT,
                                                         Kind.POINT, Kind.SOFT)

__all__ = ["Block", "ConeKind", "ConeSpec", "ContactModel", "DUAL_ZERO_RTOL", "FRICTIONAL_KINDS", "FRICTIONLESS",
           "KINDS", "Kind", "Layout", "MAX_PYRAMID_EDGES", "MIN_PYRAMID_EDGES", "MODELS", "MODEL_NAMES", "PLANAR_POINT",
           "POINT", "Role", "SOFT", "Scale", "Structure", "TORSION_ONLY", "build_layout", "certificate_root",
           "certificate_root_estimate", "cone_margins", "contact_abs_max", "contact_kinds", "dual_margins",
           "dual_roots", "has_torsion", "idle_contacts", "margin_roots", "parse_cones", "soft_polytope"]
