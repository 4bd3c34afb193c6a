"""Seeded random contact sets shared by the sweep tests."""

import numpy as np


def box_or_sphere(rng: np.random.Generator, m: int):
    """``m`` contacts on a 5 cm sphere (radial normals) or a 8 x 6 x 4 cm box (face normals), with
    point / soft / mixed models: ``(points, outward normals, model)``."""
    if rng.random() < 0.5:
        p = rng.normal(size=(m, 3))
        p /= np.linalg.norm(p, axis=1, keepdims=True)
        points, normals = 0.05 * p, p
    else:
        half = np.array([0.04, 0.03, 0.02])
        face, sign = rng.integers(0, 3, size=m), rng.choice([-1.0, 1.0], size=m)
        points = rng.uniform(-1, 1, size=(m, 3)) * half
        points[np.arange(m), face] = sign * half[face]
        normals = np.zeros((m, 3))
        normals[np.arange(m), face] = sign
    kind = rng.choice(["point", "soft", "mixed"])
    model = kind if kind != "mixed" else list(rng.choice(["point", "soft", "frictionless"], size=m))
    if kind == "mixed" and all(k == "frictionless" for k in model):
        model[0] = "point"
    return points, normals, model
