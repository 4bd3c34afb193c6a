"""The common-case path of ``Grasp.from_arrays`` (graspopt._grasp_fast) against the per-field checks.

For valid input both must return the same fields bit for bit (values, signs of zeros, dtype, memory
layout, the scales seeded into the grasp); for bad input the public call must raise exactly the
error of the per-field checks.  The fast path must also really be taken in the common cases.
"""

from __future__ import annotations

import numpy as np
import pytest

import graspopt as go
from graspopt._grasp_fast import fast_fields
from graspopt._grasp_input import checked_fields

KEYS = ("mu", "model", "torsion", "reference", "mu2", "tangent")


def sphere(rng: np.random.Generator, m: int, d: int = 3, noise: float = 0.4, scale: float = 0.05):
    p = rng.normal(size=(m, d))
    p *= scale / np.linalg.norm(p, axis=1, keepdims=True)
    return p, p / scale + noise * rng.normal(size=(m, d))


def call(points, normals, **kw):
    args = {"mu": 0.5, "model": "point", "torsion": 0.0, "reference": None, "mu2": None, "tangent": None}
    args.update(kw)
    return [points, normals] + [args[k] for k in KEYS]


def same_array(a, b) -> bool:
    if a is None or b is None:
        return a is None and b is None
    return (a.dtype == b.dtype and a.shape == b.shape and a.tobytes() == b.tobytes()
            and a.flags.c_contiguous == b.flags.c_contiguous and a.flags.f_contiguous == b.flags.f_contiguous)


def assert_same(fast, slow) -> None:
    for name in ("points", "normals", "mu", "torsion", "reference", "mu2", "tangent"):
        assert same_array(getattr(fast, name), getattr(slow, name)), name
    assert fast.models == slow.models
    assert (fast.mu2 is fast.mu) == (slow.mu2 is slow.mu)
    for name in ("extent", "span", "reach"):
        a, b = getattr(fast, name), getattr(slow, name)
        assert (a is None and b is None) or (type(a) is float and a == b and np.signbit(a) == np.signbit(b)), name


def check_both(points, normals, must_be_fast: bool = True, **kw):
    """Fast and per-field paths on fresh copies of the same input; returns the fast fields."""
    import copy
    fast = fast_fields(*call(copy.deepcopy(points), copy.deepcopy(normals), **copy.deepcopy(kw)))
    slow = checked_fields(*call(copy.deepcopy(points), copy.deepcopy(normals), **copy.deepcopy(kw)))
    if must_be_fast:
        assert fast is not None
    if fast is not None:
        assert_same(fast, slow)
    g = go.Grasp.from_arrays(points, normals, **kw)
    assert_same(type(slow)(g.points, g.normals, g.mu, g.models, g.torsion, g.reference, g.mu2, g.tangent,
                           g.extent, g.__dict__.get("_span"), g.__dict__.get("_reach")), slow)
    return fast


@pytest.mark.parametrize("d", [3, 2])
@pytest.mark.parametrize("m", [1, 2, 3, 4, 6, 8, 20])
def test_random_grasps_bit_for_bit(m, d):
    rng = np.random.default_rng(100 * m + d)
    for _ in range(40):
        p, n = sphere(rng, m, d, noise=rng.choice([0.0, 1e-17, 0.4]), scale=10.0 ** rng.uniform(-6, 6))
        mu = rng.choice([0.0, 1e-12, 0.3, 2.0], size=m) if rng.random() < 0.3 else rng.uniform(0.2, 1.0, m)
        check_both(p, n, mu=mu)
        check_both(p, n, mu=float(mu[0]))
        if d == 3:
            check_both(p, n, mu=mu, model="soft", torsion=rng.uniform(1e-4, 1e-2, m))
            check_both(p, n, mu=mu, model="frictionless", torsion=0.003)


def test_unit_normals_are_kept_and_grasps_rebuild_exactly():
    rng = np.random.default_rng(1)
    p, n = sphere(rng, 5)
    g = go.Grasp.from_arrays(p, n, mu=0.4)
    fast = check_both(g.points, g.normals, mu=g.mu)   # unit normals: kept bit for bit
    assert fast.normals.tobytes() == g.normals.tobytes()
    h = g.with_mu(0.7)
    assert h.points.tobytes() == g.points.tobytes() and h.normals.tobytes() == g.normals.tobytes()
    one_ulp = np.nextafter(g.normals, 2.0)     # within 1e-15 of unit: kept as given
    check_both(g.points, one_ulp)


@pytest.mark.parametrize("kind", ["list", "tuple", "int", "float32", "fortran", "strided", "big-endian", "readonly"])
def test_other_array_kinds(kind):
    rng = np.random.default_rng(2)
    p, n = sphere(rng, 4)
    p, n = np.round(p * 1000), np.round(n * 10)
    conv = {
        "list": lambda a: a.tolist(), "tuple": lambda a: tuple(map(tuple, a)) if a.ndim == 2 else tuple(a.tolist()), "int": lambda a: a.astype(np.int64),
        "float32": lambda a: a.astype(np.float32), "fortran": np.asfortranarray,
        "strided": lambda a: np.repeat(a, 2, axis=0)[::2], "big-endian": lambda a: a.astype(">f8"),
        "readonly": lambda a: np.require(a, requirements="O"),
    }[kind]
    pts, nrm = conv(p), conv(n)
    if kind == "readonly":
        pts.setflags(write=False)
    check_both(pts, nrm, mu=conv(np.array([0.5, 0.2, 1.0, 0.7])))
    check_both(pts, nrm, mu=0.5, model="soft", torsion=conv(np.array([1.0, 2.0, 3.0, 4.0])))


@pytest.mark.parametrize("mu", [0.5, 1, np.float64(0.3), np.float32(0.3), np.array(0.25), [0.5, 0.2, 1.0],
                                (0.0, 1e-10, 0.5), np.array([-0.0, 0.5, 2.0]), -0.0, 0.0, 1e-10, 1e300,
                                np.array([1, 2, 3]), [0, 1, 2]])
def test_friction_forms(mu):
    p, n = sphere(np.random.default_rng(3), 3)
    check_both(p, n, mu=mu)


@pytest.mark.parametrize("model", ["point", "frictionless", "soft", ["soft"] * 3, ("point",) * 3])
@pytest.mark.parametrize("torsion", [0.01, [0.01, 0.02, 0.03], np.array([0.01, 0.02, 0.03]), 1])
def test_models_and_torsion(model, torsion):
    p, n = sphere(np.random.default_rng(4), 3)
    check_both(p, n, mu=[0.5, 0.0, 0.3], model=model, torsion=torsion)


def test_reference_tangent_and_elliptic():
    rng = np.random.default_rng(5)
    p, n = sphere(rng, 4)
    t = rng.normal(size=(4, 3))
    check_both(p, n, reference=[0.01, 0.02, -0.03])
    check_both(p, n, reference=np.array([1e3, 0.0, 0.0]), tangent=t)
    check_both(p, n, model="elliptic", tangent=t, mu=[0.5, 0.0, 0.3, 0.2])
    g = go.Grasp.from_arrays(p, n, tangent=t)
    check_both(g.points, g.normals, tangent=g.tangent)


def test_edge_scales_and_near_coincident_points():
    p, n = sphere(np.random.default_rng(6), 3)
    check_both(p * 1e-300, n)          # tiny coordinates
    check_both(p * 1e290, n * 1e-6)    # huge coordinates, short normals
    check_both(np.zeros((1, 3)), [[0.0, 0.0, 1.0]])   # one contact at the origin
    close = p.copy()
    close[1] = close[0] + 1.2e-9 * 0.1   # just outside the coincidence threshold: decided exactly
    check_both(close, n, must_be_fast=False)
    check_both(p * 1e305, n, must_be_fast=False)   # the centroid's sum may overflow: the per-field path
    check_both(p, n * 1e200, must_be_fast=False)   # |n|^2 overflows


def test_mixed_models_and_mu2_take_the_per_field_path():
    p, n = sphere(np.random.default_rng(7), 3)
    assert fast_fields(*call(p, n, model=["point", "soft", "point"], torsion=0.01)) is None
    assert fast_fields(*call(p, n, mu2=0.5)) is None
    check_both(p, n, must_be_fast=False, model=["point", "soft", "frictionless"], torsion=0.01)
    check_both(p, n, must_be_fast=False, model="elliptic", mu2=[0.4, 0.2, 0.1])


def test_the_grasp_owns_its_arrays():
    p, n = sphere(np.random.default_rng(8), 3)
    mu, tor, ref = np.array([0.5, 0.5, 0.5]), np.array([0.01, 0.02, 0.03]), np.zeros(3)
    u = n / np.linalg.norm(n, axis=1, keepdims=True)
    g = go.Grasp.from_arrays(p, u, mu=mu, model="soft", torsion=tor, reference=ref)
    for given, field in ((p, g.points), (u, g.normals), (mu, g.mu), (tor, g.torsion), (ref, g.reference)):
        assert not np.shares_memory(given, field)
        assert given.flags.writeable and not field.flags.writeable


def test_torsion_array_of_the_caller_is_not_frozen_by_the_per_field_path():
    """The per-field path returned the caller's torsion array for soft contacts (and froze it)."""
    p, n = sphere(np.random.default_rng(9), 3)
    tor = np.array([0.01, 0.02, 0.03])
    f = checked_fields(*call(p, n, model="soft", torsion=tor))
    assert f.torsion is not tor and not np.shares_memory(f.torsion, tor)
    go.Grasp.from_arrays(p, n, model=["soft", "soft", "point"], torsion=tor)
    assert tor.flags.writeable


def _bad_inputs():
    p, n = sphere(np.random.default_rng(10), 3)
    nanrow = p.copy()
    nanrow[1, 2] = np.nan
    infn = n.copy()
    infn[2, 0] = -np.inf
    zero = n.copy()
    zero[1] = 0.0
    short = n.copy()
    short[0] = [1e-13, 0.0, 0.0]
    dup = p.copy()
    dup[2] = dup[0]
    yield (nanrow, n), {}
    yield (p, infn), {}
    yield (p, zero), {}
    yield (p, short), {}
    yield (dup, n), {}
    yield (np.zeros((3, 3)), n), {}
    yield (p[:2], n), {}
    yield (p[:, :1], n[:, :1]), {}
    yield (np.zeros((0, 3)), np.zeros((0, 3))), {}
    yield (p.ravel(), n.ravel()), {}
    yield ("abc", n), {}
    yield (p, [[True, 0.0, 1.0]] * 3), {}
    for mu in (-0.1, np.nan, np.inf, [0.5, -1e-300, 0.2], [0.5, np.nan, 0.2], [0.5, np.inf, 0.2], [0.5, 0.5],
               "0.5", True, [0.5, True, 0.2], None, np.array([[0.5] * 3]), 1 + 1j):
        yield (p, n), {"mu": mu}
    for tor in (-0.01, np.nan, [0.1, -0.1, 0.1], [0.1, np.inf, 0.1], [0.1, 0.1], "x"):
        yield (p, n), {"torsion": tor}
        yield (p, n), {"torsion": tor, "model": "soft"}
    yield (p, n), {"torsion": 0.0, "model": "soft"}
    yield (p, n), {"torsion": [0.1, 0.0, 0.1], "model": "soft"}
    yield (p, n), {"model": "hard"}
    yield (p, n), {"model": ["point", "point"]}
    yield (p, n), {"model": ["point", 3, "point"]}
    yield (p, n), {"model": 7}
    yield (p[:, :2], n[:, :2]), {"model": "soft", "torsion": 0.1}
    yield (p, n), {"reference": [0.0, 0.0]}
    yield (p, n), {"reference": [0.0, np.nan, 0.0]}
    yield (p, n), {"reference": "origin"}
    yield (p, n), {"tangent": n}
    yield (p, n), {"tangent": np.ones((2, 3))}
    yield (p, n), {"tangent": np.full((3, 3), np.nan)}
    yield (p, n), {"model": "hard", "mu": -1.0}      # the first bad field is named, as before
    yield (nanrow, n), {"model": "hard", "mu": "x"}
    yield (dup, n), {"reference": [0.0, np.nan, 0.0]}


@pytest.mark.parametrize("case", list(_bad_inputs()), ids=lambda c: str(sorted(c[1])))
def test_bad_input_raises_exactly_the_per_field_error(case):
    (p, n), kw = case
    with pytest.raises(go.GraspInputError) as slow:
        checked_fields(*call(p, n, **kw))
    with pytest.raises(go.GraspInputError) as public:
        go.Grasp.from_arrays(p, n, **kw)
    assert str(public.value) == str(slow.value)


def test_normals_whose_squared_length_overflows_are_normalised():
    """|n|^2 overflowing made the normals 0 (n / inf), silently."""
    p, n = sphere(np.random.default_rng(11), 3)
    big = n.copy()
    big[1] *= 1e200
    g = go.Grasp.from_arrays(p, big)
    expect = n / np.linalg.norm(n, axis=1, keepdims=True)
    np.testing.assert_allclose(g.normals, expect, rtol=1e-15, atol=1e-16)
    np.testing.assert_array_equal(g.normals[[0, 2]], (n / np.sqrt(np.add.reduce(n * n, axis=1))[:, None])[[0, 2]])
    h = go.Grasp.from_arrays(p, n * 1e300)
    np.testing.assert_allclose(h.normals, expect, rtol=1e-15, atol=1e-16)
