"""Regenerate ``problems/analytic/*.toml``: grasp problems with closed-form answers.

Run from anywhere::

    python problems/analytic/make_analytic.py            # rewrite every file
    python problems/analytic/make_analytic.py --check    # exit 1 if a file would change

Every problem is written by :func:`graspopt.problemfile.dump_problem` with its
derivation as the comment header; every expected value carries
``source = "closed form"`` and a short derivation of its own.  The numbers
are computed here from the formulas (``np.tan(0.3)``, ...), never from a
solver.  Conventions: outward normals, fingers push along ``-n``, SI units,
torques about ``reference``; ``wrench`` is the external wrench (gravity).

Geometry used throughout: a sphere of radius ``R = 0.05`` m centred at the
origin (the reference point, also the centre of mass), contacts on rings of
latitude ``t`` (``t > 0``: above the equator, normals pointing up and out;
``t < 0``: below), a 0.2 kg object (``W = 0.2 * 9.81`` N).
"""

from __future__ import annotations

import argparse
import math
import os
import sys
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parents[1]))

from graspopt import Grasp  # noqa: E402
from graspopt.problemfile import AnalysisSpec, Expectation, Problem, dumps_problem  # noqa: E402

R = 0.05
W = 0.2 * 9.81
GRAVITY = (0.0, 0.0, -W, 0.0, 0.0, 0.0)
TILT = 0.3

# tolerances: what a converged interior-point solve delivers (graspopt verifies every answer in numpy)
VALUE_RTOL = 1e-6   # margins, objectives, resistances, mu*
ZERO_ATOL = 1e-6    # quantities whose exact value is 0 (boundary margins, mu* = 0+)

PROBLEMS: list[tuple[Problem, str]] = []


# ---------------------------------------------------------------- helpers
def ring(m: int, tilt: float, radius: float = R) -> tuple[np.ndarray, np.ndarray]:
    """``m`` contacts equally spaced on the ring of latitude ``tilt`` of a sphere; radial outward normals."""
    a = 2 * np.pi * np.arange(m) / m
    n = np.stack([np.cos(a) * np.cos(tilt), np.sin(a) * np.cos(tilt), np.full(m, np.sin(tilt))], axis=1)
    return radius * n, n


def cf(quantity: str, value, derivation: str, *, rtol: float | None = None, atol: float | None = None) -> Expectation:
    """A closed-form expectation (tolerances only for floats)."""
    if isinstance(value, (bool, int)) and not isinstance(value, float):
        return Expectation(quantity, value, None, None, "closed form", derivation=derivation)
    value = float(value)
    if rtol is None:
        rtol = VALUE_RTOL
    if atol is None:
        atol = ZERO_ATOL if value == 0 else 1e-9
    return Expectation(quantity, value, rtol, atol, "closed form", derivation=derivation)


def fc(*expect: Expectation, cones=("exact", 0), label: str = "") -> AnalysisSpec:
    return AnalysisSpec("force_closure", label=label, cones=cones, expect=tuple(expect))


def mf(*expect: Expectation, cones=("exact", 0), with_wrench: bool = False, label: str = "") -> AnalysisSpec:
    return AnalysisSpec("min_friction", label=label, cones=cones, with_wrench=with_wrench, expect=tuple(expect))


def dist(objective: str, *expect: Expectation, label: str = "") -> AnalysisSpec:
    return AnalysisSpec("distribute_forces", label=label, objective=objective, expect=tuple(expect))


def resist(direction, *expect: Expectation, label: str = "") -> AnalysisSpec:
    return AnalysisSpec("wrench_resistance", label=label, direction=tuple(float(x) for x in direction),
                        expect=tuple(expect))


def add(name: str, summary: str, derivation: str, points, normals, analyses, *, mu=0.5, model="point",
        torsion=0.0, reference=None, wrench=None, max_normal_force=None, hand_jacobian=None,
        joint_torque_limits=None, mu2=None, tangent=None) -> None:
    pts = np.asarray(points, dtype=float)
    if reference is None:
        reference = np.zeros(pts.shape[1])
    g = Grasp.from_arrays(pts, normals, mu=mu, model=model, torsion=torsion, reference=reference, mu2=mu2,
                          tangent=tangent)
    jac = None if hand_jacobian is None else tuple(tuple(float(x) for x in row) for row in hand_jacobian)
    p = Problem(grasp=g, analyses=tuple(analyses), name=name, description=summary,
                wrench=None if wrench is None else tuple(float(x) for x in wrench),
                max_normal_force=max_normal_force, hand_jacobian=jac,
                joint_torque_limits=None if joint_torque_limits is None else tuple(map(float, joint_torque_limits)))
    PROBLEMS.append((p, derivation.strip()))


def _renamed(p: Problem, name: str, summary: str, analyses) -> Problem:
    """The same grasp and loads under another name, with other analyses."""
    return Problem(grasp=p.grasp, analyses=tuple(analyses), name=name, description=summary, wrench=p.wrench,
                   max_normal_force=p.max_normal_force, hand_jacobian=p.hand_jacobian,
                   joint_torque_limits=p.joint_torque_limits)


FC_SYMMETRY = """\
Symmetry: the grasp is invariant under the rotations by 120 degrees about z,
and so are the contact frames (t1 = n x e_z / |n x e_z|).  The margin
program (max s over internal forces with unit total normal force) is a
concave maximisation, so averaging any optimum over the rotations gives a
symmetric optimum: each contact force is the rotated copy of f_0.  Zero net
vertical force forces f_0,z = 0; zero net torque about z forces the t1
(horizontal tangential) component to vanish.  So f_0 lies in the vertical
plane through the contact with f_0,z = 0: normal part 1/3 (unit total), and
tangential part of size tan(t)/3 along t2 (the vertical tangent)."""


# ================================================================ spatial, point contacts
def spatial_point() -> None:
    p, n = ring(3, 0.0)
    add("point_ring3_equator", "three hard fingers at 120 deg on the equator of a 5 cm sphere, mu = 0.5",
        """
Three point contacts on the equator, normals radial (sum n_i = 0).  The
internal force f_i = -(1/3) n_i has unit total normal force, no tangential
part and no torque (all lines pass through the centre), so every contact is
1/3 inside its cone: s* >= 1/3, and s* <= min f_n <= mean f_n = 1/3.
margin = m s* = 1.  Three non-collinear contacts with full 3-D forces give
rank G = 6, so the grasp is force closure for every mu > 0.  Without
friction the rank drops to 2: mu* = 0 is an infimum, not attained.""",
        p, n, [fc(cf("is_force_closure", True, "internal normal squeeze strictly inside the cones, rank 6"),
                  cf("margin", 1.0, "f_n = 1/3 at every contact, f_t = 0: s* = 1/3, margin = 3 s* = 1"),
                  cf("rank", 6, "three non-collinear contacts with 3-D forces span all wrenches")),
               mf(cf("mu_star", 0.0, "force closure for every mu > 0, not at mu = 0 (rank 2): mu* = 0+"))])

    p, n = ring(3, TILT)
    t = TILT
    for name, mu, extra in (("point_ring3_tilt03", 0.5, ""),
                            ("point_ring3_tilt03_boundary", math.tan(t), " (= tan 0.3: on the boundary)"),
                            ("point_ring3_tilt03_mu02", 0.2, " (below tan 0.3)")):
        margin = 1.0 - math.tan(t) / mu
        exps = [cf("is_force_closure", mu > math.tan(t) * (1 + 1e-12),
                   "force closure iff the symmetric internal force is strictly inside the cones: mu > tan t"),
                cf("margin", margin, "symmetric optimum: s* = (1/3)(1 - tan(t)/mu), margin = 1 - tan(t)/mu")]
        if name.endswith("boundary"):
            exps = [cf("is_force_closure", False, "mu = tan t: the only candidate internal force is on the cone "
                       "boundary (margin 0): not force closure"),
                    cf("on_boundary", True, "margin = 1 - tan(t)/mu = 0"),
                    cf("margin", 0.0, "1 - tan(t)/mu = 0 at mu = tan t")]
        add(name, f"three hard fingers on the ring 0.3 rad above the equator, mu = {mu:.6g}{extra}",
            FC_SYMMETRY + f"""

With unit total normal force the contact margins are (1/3)(1 - tan(t)/mu),
so margin = m s* = 1 - tan(t)/mu (negative below mu = tan t; the symmetric
point is still the maximiser).  Rank G = 6 (three non-collinear contacts),
hence force closure iff mu > tan t and mu* = tan(0.3) = {math.tan(t)!r}.
Here mu = {mu!r}: margin = {margin!r}.""",
            p, n, [fc(*exps), mf(cf("mu_star", math.tan(t), "mu* = tan t (the tangential/normal ratio of the "
                                    "unique symmetric internal force)"))], mu=mu)

    tt = math.tan(t)
    add("point_ring3_tilt03_pyramids", "the tilted three-finger ring with inscribed and circumscribed pyramids",
        FC_SYMMETRY + """

The symmetric argument holds for any pyramid that rotates with the contact
frames, and the required tangential direction is +-t2 (90 and 270 degrees in
the (t1, t2) tangent plane).  graspopt's k-edge pyramids have their edges at
angles 2 pi j / k from t1 (facet normals half-way between); the inner pyramid
has its edges on the friction circle (radius mu), the outer one its facets
tangent to it (edges at radius mu / cos(pi/k)).
* k = 4 or 8: +-t2 is an edge direction.  inner: reach mu, so mu* = tan t;
  outer: reach mu / cos(pi/k), so mu* = tan(t) cos(pi/k).
* k = 6: +-t2 is a facet normal.  inner: reach mu cos(pi/6), so
  mu* = tan(t) / cos(pi/6); outer: reach mu, so mu* = tan t.""",
        p, n, [mf(cf("mu_star", tt, "edge along t2, on the circle: mu* = tan t"), cones=("inner", 4)),
               mf(cf("mu_star", tt, "edge along t2, on the circle: mu* = tan t"), cones=("inner", 8)),
               mf(cf("mu_star", tt / math.cos(math.pi / 6), "facet normal along t2 at distance mu cos(pi/6): "
                     "mu* = tan(t)/cos(pi/6)"), cones=("inner", 6)),
               mf(cf("mu_star", tt * math.cos(math.pi / 4), "edge along t2 at radius mu/cos(pi/4): "
                     "mu* = tan(t) cos(pi/4)"), cones=("outer", 4)),
               mf(cf("mu_star", tt * math.cos(math.pi / 8), "edge along t2 at radius mu/cos(pi/8): "
                     "mu* = tan(t) cos(pi/8)"), cones=("outer", 8)),
               mf(cf("mu_star", tt, "facet tangent to the circle along t2: mu* = tan t"), cones=("outer", 6)),
               mf(cf("mu_star", tt, "exact cone: mu* = tan t"))], mu=0.5)

    p, n = ring(4, 0.0)
    add("point_ring4_equator", "four hard fingers at 90 deg on the equator, mu = 0.2",
        """
Opposite contacts are antipodal.  The internal squeeze f_i = -(1/4) n_i has
unit total normal force, no tangential part and no torque: s* = 1/4 (and
s* <= mean f_n = 1/4), margin = 4 s* = 1.  Four coplanar contacts with 3-D
forces give rank 6, so the grasp is force closure for every mu > 0; without
friction the rank is 2: mu* = 0+.""",
        p, n, [fc(cf("is_force_closure", True, "normal squeeze strictly inside the cones, rank 6"),
                  cf("margin", 1.0, "f_n = 1/4 each, f_t = 0: margin = 4 * 1/4 = 1")),
               mf(cf("mu_star", 0.0, "force closure for every mu > 0 but not at mu = 0: mu* = 0+"))], mu=0.2)

    v = np.array([[1, 1, 1], [1, -1, -1], [-1, 1, -1], [-1, -1, 1]], dtype=float) / math.sqrt(3)
    add("point_tetrahedron4", "four hard fingers at the vertices of a regular tetrahedron on the sphere, mu = 0.3",
        """
The four radial normals of a regular tetrahedron sum to zero, so the
squeeze f_i = -(1/4) n_i balances with no torque (lines through the centre)
and no tangential part: s* = 1/4, margin = 1.  Four non-coplanar contacts
give rank 6: force closure for every mu > 0.  Frictionless, all wrenches
are pure forces through the centre (rank 3): mu* = 0+.""",
        R * v, v, [fc(cf("is_force_closure", True, "normal squeeze strictly inside the cones, rank 6"),
                      cf("margin", 1.0, "f_n = 1/4 each, f_t = 0: margin = 1")),
                   mf(cf("mu_star", 0.0, "force closure for every mu > 0, rank 3 at mu = 0: mu* = 0+"))], mu=0.3)

    add("point_pair_antipodal", "two hard fingers, perfectly antipodal, mu = 0.5",
        """
Every force applied at p1 or p2 has zero moment about the line p1p2, so the
contact wrenches span a 5-D subspace (rank 5) whatever mu is: never force
closure, mu* = inf.  The squeeze along the line is strictly inside both
cones (s* > 0), and graspopt reports margin = 0 for rank-deficient grasps
with s* > 0, hence on_boundary.""",
        [[R, 0, 0], [-R, 0, 0]], [[1, 0, 0], [-1, 0, 0]],
        [fc(cf("is_force_closure", False, "no moment about the contact line: rank 5"),
            cf("rank", 5, "two point contacts span 6 - 1 wrench dimensions"),
            cf("on_boundary", True, "s* > 0 but rank < 6: graspopt's margin is 0"),
            cf("margin", 0.0, "rank-deficient with s* > 0: margin reported as 0")),
         mf(cf("mu_star", math.inf, "rank 5 for every mu: no friction suffices"))], mu=0.5)

    add("point_pair_skew", "two hard fingers with skew normals, mu = 2",
        """
Two point contacts never resist a torque about the line through them
(every force at p1 or p2 has zero moment about it): rank 5, not force
closure and mu* = inf, whatever the normals and mu.""",
        [[R, 0, 0], [-R, 0.01, 0.02]], [[1, 0.2, -0.1], [-1, 0.3, 0.4]],
        [fc(cf("is_force_closure", False, "rank 5: no moment about the contact line"),
            cf("rank", 5, "two point contacts")),
         mf(cf("mu_star", math.inf, "rank 5 for every mu"))], mu=2.0)

    add("point_single", "one hard finger", """
A single point contact only applies forces through one point: rank 3.""",
        [[R, 0, 0]], [[1, 0, 0]],
        [fc(cf("is_force_closure", False, "rank 3"), cf("rank", 3, "forces through one point span 3 dimensions")),
         mf(cf("mu_star", math.inf, "rank 3 for every mu"))], mu=0.5)

    # ---------------- holding a weight
    t = TILT
    mu = 0.5
    p, n = ring(3, -t)
    den = math.sin(t) + mu * math.cos(t)
    phi = math.atan(mu)
    hold = f"""
Three hard fingers on the ring {t} rad below the equator of the sphere hold
the weight W = 0.2 * 9.81 N (external wrench (0, 0, -W, 0, 0, 0) about the
centre).  Each pushing direction -n_i points up and in at angle t above
the horizontal.  By symmetry (convex program, symmetric data) there is a
symmetric optimum: every contact force lies in the vertical plane through
its contact (a horizontal tangential part would give a net torque about z)
and carries W/3 vertically:  f_n sin t + f_v cos t = W/3, |f_v| <= mu f_n.
* min_total_normal: take f_v = mu f_n: f_n = W / (3 (sin t + mu cos t)),
  total W / (sin t + mu cos t) = {W / den!r}.
* min_max_normal: max f_n >= total/3, attained by the symmetric solution:
  W / (3 (sin t + mu cos t)) = {W / den / 3!r}.
* min_norm: minimise |f|^2 per contact with f_z = W/3 inside the cone: the
  vertical is outside the cone (cot t > mu), so f lies on the cone edge
  closest to the vertical, at angle pi/2 - t - atan(mu) from it:
  |f| = (W/3) / sin(t + atan mu), objective 3 |f|^2 = W^2 / (3 sin^2(t + atan mu))
  = {W ** 2 / (3 * math.sin(t + phi) ** 2)!r}.
* wrench_resistance along (0, 0, -1, 0, 0, 0) with unit total normal force:
  each contact with f_n = 1/3 lifts at most (sin t + mu cos t)/3, so the
  value is sin t + mu cos t = {den!r}."""
    add("point_ring3_below_weight", "three hard fingers below the equator holding 200 g, mu = 0.5", hold, p, n,
        [dist("min_total_normal", cf("feasible", True, "normal forces alone can lift (sin t > 0)"),
              cf("objective_value", W / den, "sum f_n = W / (sin t + mu cos t)")),
         dist("min_max_normal", cf("objective_value", W / den / 3, "max f_n = W / (3 (sin t + mu cos t))")),
         dist("min_norm", cf("objective_value", W ** 2 / (3 * math.sin(t + phi) ** 2),
                             "sum |f_i|^2 = W^2 / (3 sin^2(t + atan mu)): each force on the cone edge nearest the "
                             "vertical")),
         resist((0, 0, -1, 0, 0, 0), cf("resistance", den, "each contact lifts (sin t + mu cos t) f_n, "
                                        "sum f_n = 1"))],
        mu=mu, wrench=GRAVITY)

    fn = W / den / 3
    add("point_ring3_below_weight_limit_ok", "the three-finger ring holding 200 g with f_n <= 1 N",
        hold + f"""

With limits.max_normal_force = 1 N >= W / (3 (sin t + mu cos t)) = {fn!r} N
the symmetric minimum-total solution respects the limit: the optimum is
unchanged.""", p, n,
        [dist("min_total_normal", cf("feasible", True, f"the unlimited optimum has f_n = {fn:.6g} <= 1"),
              cf("objective_value", W / den, "sum f_n = W / (sin t + mu cos t), limit inactive"))],
        mu=mu, wrench=GRAVITY, max_normal_force=1.0)

    add("point_ring3_below_weight_limit_low", "the three-finger ring holding 200 g with f_n <= 0.8 N (too little)",
        hold + f"""

The smallest possible largest normal force is W / (3 (sin t + mu cos t)) =
{fn!r} N > 0.8 N, so no admissible forces exist: infeasible.""", p, n,
        [dist("min_total_normal", cf("feasible", False, f"min max f_n = {fn:.6g} N exceeds the 0.8 N limit"))],
        mu=mu, wrench=GRAVITY, max_normal_force=0.8)

    fmax = 2.0
    mm = fmax - abs(W / 3 - fmax * math.sin(t)) / (mu * math.cos(t))
    add("point_ring3_below_weight_max_margin", "the three-finger ring holding 200 g, most robust forces "
        "(f_n <= 2 N)", hold + f"""

max_margin maximises min_i (f_n - |f_t|/mu) with f_n <= 2 N.  In the
symmetric solution f_v = (W/3 - f_n sin t)/cos t; the margin
f_n - |f_v|/mu grows with f_n (slope 1 + tan(t)/mu while f_v > 0, and
1 - tan(t)/mu > 0 after, as mu > tan t), so f_n = 2 N and the optimum is
2 - |W/3 - 2 sin t| / (mu cos t) = {mm!r} N.""", p, n,
        [dist("max_margin", cf("objective_value", mm, "f_n = f_max: margin = f_max - |W/3 - f_max sin t|/(mu cos t)"))],
        mu=mu, wrench=GRAVITY, max_normal_force=fmax)

    p, n = ring(3, t)
    up = mu * math.cos(t) - math.sin(t)
    add("point_ring3_above_weight", "three hard fingers above the equator holding 200 g, mu = 0.5",
        f"""
Three hard fingers on the ring {t} rad above the equator: each pushes down
and in, at angle t below the horizontal, so only friction can lift.  By
symmetry every force lies in the vertical plane through its contact and
carries W/3:  f_v cos t - f_n sin t = W/3 with f_v <= mu f_n.  This needs
mu > tan t; with mu = 0.5 the least normal force has f_v = mu f_n:
f_n = W / (3 (mu cos t - sin t)), total W / (mu cos t - sin t) = {W / up!r}.
Resistance along (0, 0, -1, 0, 0, 0) with unit total normal force:
mu cos t - sin t = {up!r}.""", p, n,
        [dist("min_total_normal", cf("feasible", True, "mu = 0.5 > tan t"),
              cf("objective_value", W / up, "sum f_n = W / (mu cos t - sin t)")),
         resist((0, 0, -1, 0, 0, 0), cf("resistance", up, "each contact lifts (mu cos t - sin t) f_n, sum f_n = 1"))],
        mu=mu, wrench=GRAVITY)

    add("point_ring3_above_weight_min_friction", "least friction for the above-equator ring to hold 200 g",
        f"""
As in point_ring3_above_weight: holding the weight needs f_v cos t - f_n sin t
= W/3 with f_v <= mu f_n at every contact, possible (with large enough
normal forces) iff mu cos t > sin t.  mu* = tan t = {math.tan(t)!r}.""", p, n,
        [mf(cf("mu_star", math.tan(t), "lifting by friction needs mu cos t > sin t: mu* = tan t"),
            with_wrench=True)], mu=mu, wrench=GRAVITY)

    add("point_ring3_below_weight_min_friction", "least friction for the below-equator ring to hold 200 g",
        """
On the ring below the equator the pushing directions already point up: the
normal forces alone (f_v = 0, f_n = W / (3 sin t)) hold the weight, so no
friction is needed: mu* = 0.""", *ring(3, -t),
        [mf(cf("mu_star", 0.0, "frictionless normal forces hold the weight: mu* = 0"), with_wrench=True)],
        mu=mu, wrench=GRAVITY)

    p, n = ring(3, 0.0)
    add("point_ring3_equator_weight", "three hard fingers on the equator holding 200 g, mu = 0.5", f"""
On the equator the pushing directions are horizontal; only friction lifts.
Resistance along (0, 0, -1, 0, 0, 0) with unit total normal force: the
horizontal balance forces f_n = 1/3 at every contact, each lifts at most
mu f_n: value mu = 0.5.  Holding a given weight needs f_v = W/3 <= mu f_n,
which large enough normal forces satisfy for every mu > 0: mu* = 0+
(not attained: at mu = 0 nothing lifts).""", p, n,
        [resist((0, 0, -1, 0, 0, 0), cf("resistance", mu, "sum of mu f_n with sum f_n = 1"))],
        mu=mu, wrench=GRAVITY)
    PROBLEMS.append((_renamed(PROBLEMS[-1][0], "point_ring3_equator_weight_min_friction",
                              "least friction for the equator ring to hold 200 g",
                              [mf(cf("mu_star", 0.0, "any mu > 0 with large enough squeeze: mu* = 0+"),
                                  with_wrench=True)]), PROBLEMS[-1][1]))

    # ---------------- on a slope
    a = TILT
    Ry = np.array([[math.cos(a), 0, math.sin(a)], [0, 1, 0], [-math.sin(a), 0, math.cos(a)]])
    nrm = Ry @ np.array([0.0, 0.0, -1.0])
    add("point_slope_single", "one hard contact under a weight on a 0.3 rad slope", f"""
The object rests on one point of a plane inclined by alpha = {a} rad (the
contact is at the reference point, so no torques arise).  Its outward
normal at the contact is R_y(alpha) (0, 0, -1).  The contact force must be
exactly (0, 0, W): normal part W cos alpha, tangential part W sin alpha.
It lies in the cone iff mu >= tan alpha: mu* = tan alpha = {math.tan(a)!r}
(min_friction for the wrench).  With mu = 1, min_total_normal = W cos alpha
= {W * math.cos(a)!r} (the only admissible force).""",
        [[0.0, 0.0, 0.0]], [nrm],
        [dist("min_total_normal", cf("objective_value", W * math.cos(a), "the unique force (0, 0, W) has normal part "
                                     "W cos alpha"))],
        mu=1.0, wrench=GRAVITY)
    PROBLEMS.append((_renamed(PROBLEMS[-1][0], "point_slope_single_min_friction",
                              "least friction for one hard contact under a weight on a 0.3 rad slope",
                              [mf(cf("mu_star", math.tan(a), "tangential/normal = tan alpha"), with_wrench=True)]),
                     PROBLEMS[-1][1]))

    b, h = 0.03, 0.02
    corners = np.array([[b, b, -h], [b, -b, -h], [-b, b, -h], [-b, -b, -h]])
    box_pts = corners @ Ry.T
    box_nrm = np.tile(nrm, (4, 1))
    n_down = W * (math.cos(a) + h / b * math.sin(a)) / 4
    box = f"""
A box rests on four corner contacts on a plane inclined by alpha = {a} rad.
In the plane frame (x downhill, z out of the plane; world = R_y(alpha) plane)
the contacts are at (+-b, +-b, -h), b = {b}, h = {h}, relative to the centre
of mass (the reference), all with outward normal -z.  Gravity has components
W sin alpha downhill and W cos alpha into the plane.
* Balance along the plane normal fixes sum f_n = W cos alpha for every
  admissible distribution: min_total_normal = {W * math.cos(a)!r}.
* Moment balance about the plane's y axis: the friction (total W sin alpha,
  uphill, acting h below the centre of mass) is balanced by the normal
  forces: b (N_down - N_up) = h W sin alpha with N_down (N_up) the sum over
  the two downhill (uphill) contacts.  So N_down = W (cos alpha + (h/b)
  sin alpha)/2 and the largest normal force is at least half of it,
  attained by the symmetric split (friction shared in proportion to the
  normal forces, ratio tan alpha < mu = 0.8):
  min_max_normal = W (cos alpha + (h/b) sin alpha)/4 = {n_down!r}.
* Each contact carries friction/normal = tan alpha at best: mu* = tan alpha
  = {math.tan(a)!r} (min_friction for the wrench)."""
    add("point_box_on_slope", "a box on four corner contacts on a 0.3 rad slope, mu = 0.8", box, box_pts, box_nrm,
        [dist("min_total_normal", cf("objective_value", W * math.cos(a), "normal balance: sum f_n = W cos alpha")),
         dist("min_max_normal", cf("objective_value", n_down, "downhill pair carries W (cos a + (h/b) sin a)/2"))],
        mu=0.8, wrench=GRAVITY)
    add("point_box_on_slope_min_friction", "least friction for a box on four corners on a 0.3 rad slope",
        box, box_pts, box_nrm,
        [mf(cf("mu_star", math.tan(a), "total friction / total normal = tan alpha, shared proportionally"),
            with_wrench=True)], mu=0.8, wrench=GRAVITY)


# ================================================================ spatial, frictionless
def spatial_frictionless() -> None:
    b = 0.05
    P8 = np.array([[b, .5 * b, 0], [-b, -.5 * b, 0], [.5 * b, b, 0], [-.5 * b, -b, 0],
                   [.5 * b, 0, -b], [-.5 * b, 0, -b], [0, .5 * b, b], [0, -.5 * b, b]])
    N8 = np.array([[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, -1], [0, 0, -1], [0, 0, 1], [0, 0, 1]],
                  dtype=float)
    add("frictionless_cube8", "eight frictionless contacts on a 10 cm cube (two decoupled pinwheels)", """
Cube [-b, b]^3, b = 0.05.  Four side contacts at z = 0 form a planar
pinwheel: pushes -x at (b, b/2, 0) and +x at (-b, -b/2, 0) make a couple +b f
about z, pushes -y at (b/2, b, 0) and +y at (-b/2, -b, 0) a couple -b g; they
only act on (f_x, f_y, tau_z).  Four top/bottom contacts push +z at
(+-b/2, 0, -b) and -z at (0, +-b/2, b); they only act on (f_z, tau_x, tau_y).
Each subsystem has a one-dimensional internal force, all four weights equal,
and full rank 3, so the grasp is force closure with the internal force 1/8
at every contact: s* = 1/8 (<= mean), margin = 8/8 = 1.  No friction is
needed: mu* = 0.""", P8, N8,
        [fc(cf("is_force_closure", True, "positive internal force, rank 6"),
            cf("margin", 1.0, "equal normal forces 1/8: margin = 8 * 1/8"), cf("rank", 6, "two rank-3 blocks")),
         mf(cf("mu_star", 0.0, "force closure without friction: mu* = 0"))], mu=0.0, model="frictionless")

    u = 1.0
    P7 = b * np.array([[1, .5, .5], [-1, -.5, -.5], [.5, 1, .5], [-.5, -1, -.5], [-.5, 0, -1], [0, -.5, -1],
                       [0, 0, 1]]) * u
    N7 = np.array([[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, -1], [0, 0, -1], [0, 0, 1]], dtype=float)
    add("frictionless_cube7", "seven frictionless contacts on a 10 cm cube (form closure)", """
Cube [-b, b]^3, b = 0.05; contacts (in units of b) and pushing forces:
  1 (1, .5, .5) -x    2 (-1, -.5, -.5) +x    3 (.5, 1, .5) -y
  4 (-.5, -1, -.5) +y 5 (-.5, 0, -1) +z      6 (0, -.5, -1) +z   7 (0, 0, 1) -z
With weights lambda_i the six balance equations read (forces) l1 = l2,
l3 = l4, l5 + l6 = l7; (torques, units of b) tau_x: l3 - l6/2 = 0,
tau_y: -l1 + l5/2 = 0, tau_z: l1 - l3 = 0.  The kernel of the 6 x 7 grasp
map is one-dimensional: lambda = (1, 1, 1, 1, 2, 2, 4), all positive, and
the map has rank 6, so the grasp is force closure without friction.  The
internal force with unit total normal force is lambda / 12: s* = 1/12,
margin = 7/12.  mu* = 0.""", P7, N7,
        [fc(cf("is_force_closure", True, "strictly positive one-dimensional kernel, rank 6"),
            cf("margin", 7 / 12, "kernel (1,1,1,1,2,2,4)/12: margin = 7 * min = 7/12"),
            cf("rank", 6, "six independent wrenches among the seven")),
         mf(cf("mu_star", 0.0, "force closure without friction: mu* = 0"))], mu=0.0, model="frictionless")

    P7b = np.delete(P8, 3, axis=0)
    N7b = np.delete(N8, 3, axis=0)
    add("frictionless_cube7_boundary", "seven frictionless contacts: the 8-contact cube minus one side contact",
        """
frictionless_cube8 without the +y push at (-b/2, -b, 0).  The side block
keeps three contacts acting on (f_x, f_y, tau_z); their three wrenches are
independent, so in any internal force their weights are zero, while the
top/bottom block still has its positive internal force.  Hence s* = 0
exactly (s = 0 attained with the top/bottom squeeze, s > 0 impossible):
margin 0, on the boundary, not force closure.  Frictionless contacts stay
frictionless in min_friction, so no friction helps: mu* = inf.""", P7b, N7b,
        [fc(cf("is_force_closure", False, "side contacts carry zero internal force: s* = 0"),
            cf("on_boundary", True, "s* = 0 exactly"), cf("margin", 0.0, "s* = 0")),
         mf(cf("mu_star", math.inf, "frictionless contacts: friction cannot be added"))], mu=0.0, model="frictionless")

    p, n = ring(3, 0.0)
    add("frictionless_ring3", "three frictionless contacts on the equator of a sphere", """
Radial normals: every contact wrench is a force through the centre in the
equatorial plane, so rank G = 2 < 6: not force closure (graspopt reports
margin 0 when the rank is deficient and the squeeze exists).  Frictionless
contacts stay frictionless: mu* = inf.""", p, n,
        [fc(cf("is_force_closure", False, "rank 2"), cf("rank", 2, "planar forces through one point"),
            cf("margin", 0.0, "rank-deficient with a positive squeeze: margin reported as 0")),
         mf(cf("mu_star", math.inf, "frictionless contacts stay frictionless"))], mu=0.0, model="frictionless")


# ================================================================ soft and mixed
def soft_and_mixed() -> None:
    gamma = 0.01

    def soft_pair(t1: float, t2: float):
        n1 = [math.cos(t1), math.sin(t1), 0.0]
        n2 = [-math.cos(t2), math.sin(t2), 0.0]
        return [[R, 0, 0], [-R, 0, 0]], [n1, n2]

    p, n = soft_pair(0.0, 0.0)
    add("soft_pair_antipodal", "two soft fingers, antipodal, torsion 1 cm, mu = 0.5", f"""
Soft contacts at (+-R, 0, 0) with normals +-x.  The squeeze f_n = 1/2 at
both, no tangential force and no torsion, is 1/2 inside both cones:
s* = 1/2 (<= mean), margin = 2 s* = 1.  Torsion supplies the moment about
the contact line, so rank 6: force closure for every mu > 0 (mu* = 0+; at
mu = 0 only normal forces and torsion remain, rank 2).
Resistance to a pure torque about x: force balance along x makes
f_n,1 = f_n,2, tangential forces at points on the x axis have no x moment,
and |tau_i| <= torsion * f_n,i (with f_t = 0), so with sum f_n <= 1 the
largest torque is the torsional length: {gamma} N m per N.""", p, n,
        [fc(cf("is_force_closure", True, "squeeze strictly inside, torsion gives rank 6"),
            cf("margin", 1.0, "f_n = 1/2, no tangential load: margin = 1"), cf("rank", 6, "soft pair")),
         mf(cf("mu_star", 0.0, "force closure for every mu > 0: mu* = 0+")),
         resist((0, 0, 0, 1, 0, 0), cf("resistance", gamma, "sum of torsion * f_n = torsion"))],
        mu=0.5, model="soft", torsion=gamma)

    t1, t2 = 0.3, 0.2
    p, n = soft_pair(t1, t2)
    mu = 0.5
    marg = 2 * min(math.cos(t1) - math.sin(t1) / mu, math.cos(t2) - math.sin(t2) / mu) / (math.cos(t1) + math.cos(t2))
    pair = f"""
Soft fingers at (+-R, 0, 0) with normals in the xy-plane tilted by
t1 = {t1} and t2 = {t2} rad from the contact line (x axis).  Internal
forces are f1 = -f2 = f with (p1 - p2) x f balanced by the torsional
moments tau_1 n1 + tau_2 n2, which lie in the xy-plane; the z component of
the left side, 2R f_y, must vanish, so f = alpha d + f_z e_z.  f_z is
tangential at both contacts (orthogonal to their in-plane tangential part)
and needs torsion to balance its moment, so it only adds load: the optimum
has f = alpha d, tau = 0.  Unit total normal force: alpha (cos t1 + cos t2)
= 1; contact i is alpha (cos t_i - sin t_i / mu) inside its cone.  Hence
force closure iff mu > max(tan t1, tan t2) (torsion gives rank 6):
mu* = tan {max(t1, t2)} = {math.tan(max(t1, t2))!r}, and
margin = 2 min_i (cos t_i - sin t_i/mu) / (cos t1 + cos t2) = {marg!r}."""
    add("soft_pair_tilted", "two soft fingers with normals tilted 0.3 and 0.2 rad in one plane, mu = 0.5", pair, p, n,
        [fc(cf("is_force_closure", True, "mu = 0.5 > tan 0.3"),
            cf("margin", marg, "margin = 2 min_i(cos t_i - sin t_i/mu)/(cos t1 + cos t2)")),
         mf(cf("mu_star", math.tan(max(t1, t2)), "coplanar soft pair: mu* = max(tan t1, tan t2)"))],
        mu=mu, model="soft", torsion=gamma)

    p, n = soft_pair(TILT, TILT)
    add("soft_pair_tilted_boundary", "two soft fingers tilted 0.3 rad in one plane, mu = tan 0.3 (boundary)",
        pair.replace(f"t1 = {t1} and t2 = {t2}", f"t1 = t2 = {TILT}") + """

Here t1 = t2 = 0.3 and mu = tan 0.3: the best internal force touches both
cone boundaries, margin = 1 - tan(t)/mu = 0: on the boundary, not force
closure.""", p, n,
        [fc(cf("is_force_closure", False, "margin 1 - tan(t)/mu = 0"), cf("on_boundary", True, "margin 0"),
            cf("margin", 0.0, "1 - tan t / mu = 0"))],
        mu=math.tan(TILT), model="soft", torsion=gamma)

    add("soft_single", "one soft finger", """
One soft contact applies a force through one point and a moment about its
normal: rank 4 < 6, never force closure; mu* = inf.""", [[R, 0, 0]], [[1, 0, 0]],
        [fc(cf("is_force_closure", False, "rank 4"), cf("rank", 4, "3 force + 1 torsion dimensions")),
         mf(cf("mu_star", math.inf, "rank 4 for every mu"))], mu=0.5, model="soft", torsion=gamma)

    p, n = ring(3, 0.0)
    add("soft_ring3_equator", "three soft fingers on the equator, mu = 0.5", """
As point_ring3_equator: the squeeze f_n = 1/3 with no tangential force and
no torsion gives s* = 1/3, margin = 1, and rank 6 for any mu > 0
(mu* = 0+).""", p, n,
        [fc(cf("is_force_closure", True, "normal squeeze strictly inside, rank 6"),
            cf("margin", 1.0, "f_n = 1/3 each: margin = 1")),
         mf(cf("mu_star", 0.0, "force closure for every mu > 0: mu* = 0+"))], mu=0.5, model="soft", torsion=0.005)

    t = TILT
    mu = 0.5
    den = math.sin(t) + mu * math.cos(t)
    p, n = ring(3, -t)
    add("soft_ring3_below_weight", "three soft fingers below the equator holding 200 g, mu = 0.5", f"""
As point_ring3_below_weight.  The torsional moments (about the inward
normals) cannot lift, and the elliptic soft cone ||(f_t/mu, tau/torsion)||
<= f_n is loosest with tau = 0, so the soft optimum equals the point one:
min_total_normal = W / (sin t + mu cos t) = {W / den!r}, resistance along
(0, 0, -1, 0, 0, 0) = sin t + mu cos t = {den!r}.""", p, n,
        [dist("min_total_normal", cf("objective_value", W / den, "sum f_n = W / (sin t + mu cos t), tau = 0")),
         resist((0, 0, -1, 0, 0, 0), cf("resistance", den, "sin t + mu cos t per unit total normal force"))],
        mu=mu, model="soft", torsion=0.005, wrench=GRAVITY)

    add("mixed_soft_pair_plus_frictionless", "two antipodal soft fingers plus one frictionless contact", """
Soft fingers at (+-R, 0, 0) (normals +-x, torsion 1 cm, mu = 0.5) and a
frictionless contact at (0, R, 0) (normal +y).  The soft pair alone is force
closure for every mu > 0 (soft_pair_antipodal); adding a contact keeps an
internal force strictly inside every cone (add a small multiple of the new
contact's push to a strictly interior internal force of the pair, balanced
by the pair) and the full rank.  So force closure, mu* = 0+ (at mu = 0:
normal forces along x and y plus torsion about x, rank 4).""",
        [[R, 0, 0], [-R, 0, 0], [0, R, 0]], [[1, 0, 0], [-1, 0, 0], [0, 1, 0]],
        [fc(cf("is_force_closure", True, "superset of a force-closure grasp")),
         mf(cf("mu_star", 0.0, "force closure for every mu > 0: mu* = 0+"))],
        mu=[0.5, 0.5, 0.0], model=["soft", "soft", "frictionless"], torsion=[0.01, 0.01, 0.0])

    p, n = ring(4, 0.0)
    add("mixed_ring4_point_frictionless", "two hard and two frictionless contacts on the equator", """
Hard fingers at (+-R, 0, 0), frictionless contacts at (0, +-R, 0), radial
normals.  No contact produces a moment about the x axis (the hard fingers
sit on it; the frictionless pushes are along y through it): rank 5 for
every mu, never force closure, mu* = inf.  The squeeze exists with every
contact strictly inside its cone, so graspopt's margin is 0.""", p, n,
        [fc(cf("is_force_closure", False, "no moment about x: rank 5"), cf("rank", 5, "tau_x missing"),
            cf("margin", 0.0, "rank-deficient with a positive squeeze"), cf("on_boundary", True, "margin 0")),
         mf(cf("mu_star", math.inf, "rank 5 for every mu"))],
        mu=[0.5, 0.0, 0.5, 0.0], model=["point", "frictionless", "point", "frictionless"])


# ================================================================ planar
def planar() -> None:
    s = 0.0625  # powers of two keep the geometry exact in floating point
    pts = [[s, 0.0], [-s, s / 2]]
    nrm = [[1.0, 0.0], [-1.0, 0.0]]
    nguyen = """
Planar pair at p1 = (1/16, 0) and p2 = (-1/16, 1/32) m with normals +x and
-x.  Nguyen (1988, "Constructing force-closure grasps", IJRR 7(3)): two
planar frictional fingers are force closure iff the segment p1p2 lies
strictly inside both friction cones.  The segment makes angle
theta = atan((1/32)/(1/8)) = atan(0.25) with both pushing directions, so
mu* = tan theta = 0.25.  The internal force is along the segment: with unit
total normal force each contact has f_n = 1/2 and |f_t| = 0.25/2, margin
m s* = 2 (1/2)(1 - 0.25/mu) = 1 - 0.25/mu."""
    for name, mu, summary in (("planar_pair_nguyen", 0.3, "mu = 0.3"),
                              ("planar_pair_boundary", 0.25, "mu = 0.25 = tan theta (boundary)"),
                              ("planar_pair_low_friction", 0.2, "mu = 0.2 (too little)")):
        marg = 1 - 0.25 / mu
        exps = [cf("is_force_closure", mu > 0.25, "Nguyen: segment strictly inside both cones iff mu > 0.25"),
                cf("margin", marg, "margin = 1 - tan(theta)/mu")]
        if mu == 0.25:
            exps.append(cf("on_boundary", True, "the segment is on both cone edges: margin 0"))
        add(name, f"planar two-finger grasp, segment atan(0.25) off the normals, {summary}", nguyen, pts, nrm,
            [fc(*exps), mf(cf("mu_star", 0.25, "mu* = tan theta = 0.25 (Nguyen's condition)"))], mu=mu)

    add("planar_pair_frictionless", "planar pair, opposed frictionless fingers", """
Two opposed frictionless fingers on the x axis: the wrenches are
(-1, 0, 0) and (1, 0, 0) (the pushes pass through the reference line, no
moment), so they span 1 of the 3 planar wrench dimensions.  The squeeze
exists: not force closure, margin reported 0, on the boundary; frictionless
contacts stay frictionless: mu* = inf.""", [[s, 0.0], [-s, 0.0]], nrm,
        [fc(cf("is_force_closure", False, "rank 1 < 3"), cf("rank", 1, "two opposite pure forces"),
            cf("on_boundary", True, "positive squeeze, deficient rank: margin 0")),
         mf(cf("mu_star", math.inf, "frictionless contacts stay frictionless"))], mu=0.0, model="frictionless")

    p = R
    sq = [[p, p / 2], [-p, -p / 2], [p / 2, p], [-p / 2, -p]]
    sqn = [[1, 0], [-1, 0], [0, 1], [0, -1]]
    add("planar_pinwheel_frictionless", "four frictionless contacts in a pinwheel on a 10 cm square", f"""
Square [-b, b]^2, b = {p}.  Pushes -x at (b, b/2) and +x at (-b, -b/2) give
a couple +b f about z (f each, equal by x balance); pushes -y at (b/2, b)
and +y at (-b/2, -b) a couple -b g.  Internal: f = g; with unit total
normal force all four are 1/4: s* = 1/4, margin 1, rank 3: force closure
without friction (mu* = 0).  Largest torque about z with sum f_n <= 1: put
all the normal force on one pair (the other pair, pushing the other way,
only subtracts), f = 1/2 each: couple b f = b/2 = {p / 2!r}, in either
direction.""", sq, sqn,
        [fc(cf("is_force_closure", True, "positive internal force, rank 3"),
            cf("margin", 1.0, "all four normal forces 1/4: margin 1")),
         mf(cf("mu_star", 0.0, "force closure without friction")),
         resist((0, 0, 1), cf("resistance", p / 2, "one pair with f = 1/2 each: torque b/2")),
         resist((0, 0, -1), cf("resistance", p / 2, "the other pair: torque b/2"))],
        mu=0.0, model="frictionless")

    a = np.deg2rad([90.0, 210.0, 330.0])
    c = np.stack([np.cos(a), np.sin(a)], axis=1)
    add("planar_ring3_frictionless", "three frictionless contacts at 120 deg on a disc", """
Radial normals: every wrench is a force through the centre, rank 2 < 3,
not force closure (margin reported 0: the squeeze exists); mu* = inf.""", R * c, c,
        [fc(cf("is_force_closure", False, "rank 2"), cf("rank", 2, "forces through the centre"),
            cf("margin", 0.0, "positive squeeze, deficient rank")),
         mf(cf("mu_star", math.inf, "frictionless contacts stay frictionless"))], mu=0.0, model="frictionless")
    add("planar_ring3_point", "three frictional fingers at 120 deg on a disc, mu = 0.3", """
The squeeze f_n = 1/3 balances (sum n_i = 0) with no tangential force:
s* = 1/3, margin 1.  Any mu > 0 adds the tangential directions: rank 3,
force closure; mu* = 0+.""", R * c, c,
        [fc(cf("is_force_closure", True, "squeeze strictly inside, rank 3"), cf("margin", 1.0, "f_n = 1/3 each")),
         mf(cf("mu_star", 0.0, "force closure for every mu > 0: mu* = 0+"))], mu=0.3)

    al = 0.4
    nn = [math.sin(al), -math.cos(al)]
    for name, mass in (("planar_slope_1kg", 1.0), ("planar_slope_200g", 0.2)):
        Wp = 9.81 * mass
        add(name, f"planar block on one contact on a {al} rad slope, {mass:g} kg", f"""
One planar contact at the reference point on a line inclined by alpha =
{al} rad (outward normal (sin alpha, -cos alpha)); external wrench
(0, -W, 0), W = {Wp!r} N.  The contact force must be (0, W): normal part
W cos alpha, tangential W sin alpha; admissible iff mu >= tan alpha:
mu* = tan alpha = {math.tan(al)!r}, independent of W.  With mu = 1 the
minimum total normal force is W cos alpha = {Wp * math.cos(al)!r}.""",
            [[0.0, 0.0]], [nn],
            [dist("min_total_normal", cf("objective_value", Wp * math.cos(al), "the unique force (0, W)"))],
            mu=1.0, wrench=(0.0, -Wp, 0.0))
        PROBLEMS.append((_renamed(PROBLEMS[-1][0], name + "_min_friction",
                                  f"least friction for a planar block on a {al} rad slope, {mass:g} kg",
                                  [mf(cf("mu_star", math.tan(al), "tangential/normal = tan alpha, for any W"),
                                      with_wrench=True)]), PROBLEMS[-1][1]))

    mu = 0.5
    pinch = f"""
Planar pinch: fingers at (+-R, 0), normals +-x, mu = {mu}, holding the
weight (0, -W, 0), W = {W!r} N.  Hand Jacobian J = I (4 x 4): each joint
torque is one world force component of one fingertip (a Cartesian fingertip
actuator with unit lever arm), limits |tau_j| <= L.
Balance: f_y1 + f_y2 = W and the moment R f_y1 - R f_y2 = 0, so f_y = W/2
at both; friction |f_y| <= mu f_n gives f_n >= W / (2 mu); x balance gives
f_n1 = f_n2.  min_total_normal = W / mu = {W / mu!r}, feasible iff
L >= max(W/2, W/(2 mu)) = {W / (2 * mu)!r}."""
    for name, L in (("planar_pinch_joint_limits", 3.0), ("planar_pinch_joint_limits_low", 1.5)):
        ok = L >= W / (2 * mu)
        exps = [cf("feasible", ok, f"L = {L} {'>=' if ok else '<'} W/(2 mu) = {W / (2 * mu):.6g}")]
        if ok:
            exps.append(cf("objective_value", W / mu, "sum f_n = 2 * W/(2 mu)"))
        add(name, f"planar pinch holding 200 g with joint-torque limits {L} N", pinch, [[R, 0.0], [-R, 0.0]], nrm,
            [dist("min_total_normal", *exps)], mu=mu, wrench=(0.0, -W, 0.0), hand_jacobian=np.eye(4),
            joint_torque_limits=[L] * 4)

    add("planar_pair_resist_shear", "planar antipodal pinch resisting a force along y, mu = 0.5", """
Fingers at (+-R, 0) with normals +-x.  A force along y with unit total
normal force: x balance gives f_n = 1/2 at both, the moment balance equal
tangential forces, each at most mu/2: value mu = 0.5.""", [[R, 0.0], [-R, 0.0]], nrm,
        [resist((0, 1, 0), cf("resistance", 0.5, "mu * sum f_n"))], mu=0.5)


# ================================================================ spatial, elliptic contacts
def elliptic() -> None:
    mu1, mu2, phi = 0.8, 0.4, 0.5
    t1 = [0.0, math.sin(phi), math.cos(phi)]
    n_total = W * math.hypot(math.cos(phi) / mu1, math.sin(phi) / mu2)
    add("elliptic_pads_weight", "two opposed elliptic pads holding a weight, t1 at 0.5 rad to gravity, "
        "mu = 0.8 along t1, mu2 = 0.4 across", f"""
Elliptic contacts (||(f_t1/mu, f_t2/mu2)|| <= f_n, t2 = (-n) x t1) at
(+-R, 0, 0) with normals +-x, both with first tangent axis
t1 = (0, sin phi, cos phi), phi = {phi} rad from the vertical; mu = {mu1}
along t1, mu2 = {mu2} along t2 = +-(0, cos phi, -sin phi).  Gravity W = {W!r} N
along -z acts at the reference (the origin).
* Force balance along x: f_n,1 = f_n,2 = N.  Torque about the origin:
  R e_x x (f_t,1 - f_t,2) = 0 with f_t,i in the y-z plane, so f_t,1 = f_t,2;
  force balance then gives f_t,i = (0, 0, W/2): components (W/2) cos phi
  along t1 and -+(W/2) sin phi along t2.  Every admissible distribution is
  this one with N >= (W/2) hypot(cos phi/mu, sin phi/mu2):
  min_total_normal = W hypot(cos phi/mu, sin phi/mu2) = {n_total!r},
  min_max_normal = half of it = {n_total / 2!r}.
* Two contacts without torsion cannot resist a torque about the line
  through them (the x axis): rank 5, not force closure, mu* = inf.""",
        [[R, 0.0, 0.0], [-R, 0.0, 0.0]], [[1.0, 0.0, 0.0], [-1.0, 0.0, 0.0]],
        [dist("min_total_normal", cf("objective_value", n_total, "W hypot(cos phi/mu, sin phi/mu2)")),
         dist("min_max_normal", cf("objective_value", n_total / 2, "(W/2) hypot(cos phi/mu, sin phi/mu2)")),
         fc(cf("is_force_closure", False, "no torque about the contact line"), cf("rank", 5, "two pads")),
         mf(cf("mu_star", math.inf, "rank 5 for every mu"))],
        model="elliptic", mu=mu1, mu2=mu2, tangent=[t1, t1], wrench=GRAVITY)

    a, q, psi = TILT, 0.5, 0.5
    nrm = np.array([-math.sin(a), 0.0, -math.cos(a)])              # R_y(alpha) (0, 0, -1)
    uphill = np.array([-math.cos(a), 0.0, math.sin(a)])            # friction direction, in the tangent plane
    t1 = math.cos(psi) * uphill + math.sin(psi) * np.array([0.0, 1.0, 0.0])
    mu_star = math.tan(a) * math.hypot(math.cos(psi), math.sin(psi) / q)
    add("elliptic_slope_single_min_friction", "least friction for one elliptic contact under a weight on a 0.3 rad "
        "slope, t1 at 0.5 rad to the slope line, mu2/mu = 0.5", f"""
The object rests on one elliptic contact at the reference point of a plane
inclined by alpha = {a} rad; outward normal n = R_y(alpha) (0, 0, -1) =
(-sin alpha, 0, -cos alpha).  The contact force must be exactly (0, 0, W):
normal part W cos alpha, tangential part W sin alpha along
u = (-cos alpha, 0, sin alpha) (up the slope line).  The first tangent axis
is t1 = cos psi u + sin psi e_y, psi = {psi} rad, so the tangential force has
components W sin alpha cos psi along t1 and -+W sin alpha sin psi along
t2 = (-n) x t1.  With mu2 = q mu, q = {q} (min_friction keeps the ratio
and reports mu along t1), the force lies in the cone iff
tan alpha hypot(cos psi/mu, sin psi/(q mu)) <= 1:
mu* = tan alpha hypot(cos psi, sin psi/q) = {mu_star!r}.  With mu = 1
(mu2 = {q}) the force is admissible, and the only one:
min_total_normal = W cos alpha = {W * math.cos(a)!r}.""",
        [[0.0, 0.0, 0.0]], [nrm],
        [mf(cf("mu_star", mu_star, "tan alpha hypot(cos psi, sin psi/q)"), with_wrench=True),
         dist("min_total_normal", cf("objective_value", W * math.cos(a), "the unique force (0, 0, W): W cos alpha"))],
        model="elliptic", mu=1.0, mu2=q, tangent=[t1], wrench=GRAVITY)


def build() -> list[tuple[Problem, str]]:
    PROBLEMS.clear()
    spatial_point()
    spatial_frictionless()
    soft_and_mixed()
    elliptic()
    planar()
    names = [p.name for p, _ in PROBLEMS]
    assert len(names) == len(set(names)), "duplicate problem names"
    return list(PROBLEMS)


def header(p: Problem, derivation: str) -> str:
    return (f"{p.name}: {p.description}\n"
            "Generated by problems/analytic/make_analytic.py (edit that script, not this file).\n"
            "Every expected value below is a closed form; derivation:\n\n" + derivation)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--check", action="store_true", help="only report files that would change")
    ap.add_argument("--out-dir", default=str(HERE))
    args = ap.parse_args(argv)
    changed = []
    keep = set()
    for p, deriv in build():
        path = os.path.join(args.out_dir, f"{p.name}.toml")
        keep.add(os.path.basename(path))
        text = dumps_problem(p, header(p, deriv))
        old = open(path, encoding="utf-8").read() if os.path.exists(path) else None
        if old != text:
            changed.append(path)
            if not args.check:
                with open(path, "w", encoding="utf-8") as fh:
                    fh.write(text)
    stale = sorted(f for f in os.listdir(args.out_dir) if f.endswith(".toml") and f not in keep)
    for f in stale:
        print(f"stale file (not generated): {f}")
    print(f"{len(keep)} problems; {len(changed)} file(s) {'would change' if args.check else 'written'}")
    return 1 if (args.check and (changed or stale)) else 0


if __name__ == "__main__":
    sys.exit(main())
