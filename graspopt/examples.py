"""Built-in example grasps (used by ``graspopt demo``, the docs and the benchmarks).

Every example is a small, hand-checkable configuration on a 5 cm sphere or
box, with the answer a reader can derive (given in ``expected``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .grasp import Grasp

R = 0.05  # metres


@dataclass(frozen=True)
class Example:
    name: str
    grasp: Grasp
    expected: str


def _ring(m: int, tilt: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    ang = 2 * np.pi * np.arange(m) / m
    n = np.stack([np.cos(ang) * np.cos(tilt), np.sin(ang) * np.cos(tilt), np.full(m, np.sin(tilt))], axis=1)
    return R * n, n


def examples() -> list[Example]:
    """The demo set."""
    out = []
    p, n = _ring(3)
    out.append(Example("3 point fingers, equator (mu=0.5)", Grasp.from_arrays(p, n, mu=0.5),
                       "force closure; mu* = 0+ (normal forces alone balance, frictionless is not FC)"))
    p, n = _ring(3, tilt=0.3)
    out.append(Example("3 point fingers, 0.3 rad above equator", Grasp.from_arrays(p, n, mu=0.5),
                       "force closure; mu* = tan(0.3) = 0.3093"))
    p, n = _ring(2)
    out.append(Example("2 point fingers, antipodal", Grasp.from_arrays(p, n, mu=0.5),
                       "not force closure (no torque about the contact line); mu* = inf"))
    out.append(Example("2 soft fingers, antipodal (torsion 5 mm)",
                       Grasp.from_arrays(p, n, mu=0.5, model="soft", torsion=0.005),
                       "force closure; mu* = 0+"))
    t1, t2 = 0.3, 0.2
    n2 = np.array([[np.cos(t1), np.sin(t1), 0.0], [-np.cos(t2), np.sin(t2), 0.0]])
    out.append(Example("2 soft fingers, normals tilted 0.3/0.2 rad in plane",
                       Grasp.from_arrays([[R, 0, 0], [-R, 0, 0]], n2, mu=0.5, model="soft", torsion=0.005),
                       "force closure; mu* = max(tan 0.3, tan 0.2) = 0.3093"))
    p, n = _ring(4)
    out.append(Example("4 point fingers, equator (mu=0.2)", Grasp.from_arrays(p, n, mu=0.2),
                       "force closure; mu* = 0+"))
    out.append(Example("planar: 2 fingers, segment 14 deg off normal",
                       Grasp.from_arrays([[R, 0], [-R, 0.5 * R]], [[1, 0], [-1, 0]], mu=0.3),
                       "force closure (atan 0.25 < atan 0.3); mu* = 0.25"))
    box = 0.5 * R
    pts = [[box, 0.5 * box], [-box, -0.5 * box], [0.5 * box, box], [-0.5 * box, -box]]
    nrm = [[1, 0], [-1, 0], [0, 1], [0, -1]]
    out.append(Example("planar: 4 frictionless contacts, pinwheel on a square",
                       Grasp.from_arrays(pts, nrm, mu=0.0, model="frictionless"),
                       "force closure with no friction (x pair turns +, y pair turns -); mu* = 0"))
    return out


def bottle_mesh() -> str:
    """Path of the built-in mesh: a 21 cm plastic bottle scan (metres, 1000 faces; trimesh's
    ``fuze.obj``, MIT licence), the object of ``graspopt demo``."""
    from importlib import resources

    return str(resources.files("graspopt") / "data" / "meshes" / "tm_fuze.obj")
