"""Every fast path of the cone functions equals the general path on the same data.

``cone_margins``, ``margin_roots``, ``dual_margins``, ``dual_roots`` and
``certificate_root_estimate`` have shortcuts for exact point contacts, diagonal
cone rows and single-block layouts; ``general=True`` forces the blockwise code.
Seeded random sweeps over models, friction (including zero), pyramids and
degenerate data (negative normal forces, zero tangential parts, idle contacts).
"""

from __future__ import annotations

import numpy as np
import pytest

import graspopt as go
from graspopt.cones import (Kind, Role, build_layout, certificate_root_estimate, cone_margins, dual_margins,
                            dual_roots, margin_roots)


def _grasp(rng, m, model, dim=3, mu_zero=False):
    P = rng.normal(size=(m, dim))
    N = P + 0.4 * rng.normal(size=(m, dim))
    mu = rng.uniform(0.2, 1.0, size=m)
    if mu_zero:
        mu[rng.integers(m)] = 0.0
    kw = {}
    if model == "elliptic":
        kw = dict(mu2=mu * rng.uniform(0.3, 3.0, size=m), tangent=rng.normal(size=(m, 3)))
    return go.Grasp.from_arrays(P, N, mu=mu, model=model, torsion=0.02, **kw)


CASES = [  # (model, dim, mu_zero, common_friction, cones)
    ("point", 3, False, False, "exact"),
    ("point", 3, True, False, "exact"),
    ("point", 3, True, True, "exact"),
    ("point", 3, False, False, ("inner", 7)),
    ("point", 3, False, False, ("outer", 5)),
    ("elliptic", 3, False, False, "exact"),
    ("elliptic", 3, False, True, ("outer", 6)),
    ("soft", 3, False, False, "exact"),
    ("soft", 3, True, False, "exact"),
    ("soft", 3, False, False, ("inner", 12)),
    (["point", "soft", "frictionless", "point"], 3, False, False, "exact"),
    (["point", "soft", "frictionless", "point"], 3, True, False, ("outer", 8)),
    (["frictionless", "point", "point", "soft"], 3, False, False, "exact"),   # diagonal, three blocks
    ("point", 2, False, False, "exact"),
    ("point", 2, True, False, "exact"),
    (["point", "frictionless", "point", "point"], 2, False, True, ("inner", 4)),
]


def _layout(rng, case):
    model, dim, mu_zero, common, cones = case
    m = len(model) if isinstance(model, list) else int(rng.integers(2, 6))
    return build_layout(_grasp(rng, m, model, dim, mu_zero), cones, common_friction=common)


def _forces(rng, lay):
    """Random local forces with the degenerate cases mixed in."""
    x = rng.normal(size=lay.n)
    x[lay.normal_idx] = np.abs(x[lay.normal_idx]) * rng.choice([1.0, 1.0, 1.0, -1.0], size=lay.m)
    kill = rng.random(lay.n) < 0.15   # zero tangential / torsional parts
    kill[lay.normal_idx] = False
    x[kill] = 0.0
    return x


def _dual(rng, lay):
    """A wrench direction and its ``g = W' c``, with some contacts idle or near idle."""
    c = rng.normal(size=lay.basis.shape[0])
    g = c @ lay.basis
    if rng.random() < 0.5:
        idle = rng.random(lay.m) < 0.3
        g = np.where(idle[lay.contact_of], rng.choice([0.0, 1e-14]) * g, g)
    return c, g


def _same(a, b):
    np.testing.assert_allclose(a, b, rtol=1e-12, atol=1e-14)


@pytest.mark.parametrize("case", CASES, ids=[f"{i}" for i in range(len(CASES))])
@pytest.mark.parametrize("seed", range(4))
def test_primal_fast_paths(case, seed):
    rng = np.random.default_rng(1000 * seed + CASES.index(case))
    lay = _layout(rng, case)
    own = bool(np.isfinite(lay.nu).all())   # common-friction layouts keep nu = inf for mu = 0 until given one
    for _ in range(25):
        x = _forces(rng, lay)
        if own:
            _same(cone_margins(lay, x), cone_margins(lay, x, general=True))
        nu = float(rng.uniform(0.5, 3.0))
        _same(cone_margins(lay, x, nu), cone_margins(lay, x, nu, general=True))
        _same(margin_roots(lay, x), margin_roots(lay, x, general=True))


@pytest.mark.parametrize("case", CASES, ids=[f"{i}" for i in range(len(CASES))])
@pytest.mark.parametrize("seed", range(4))
def test_dual_fast_paths(case, seed):
    rng = np.random.default_rng(2000 * seed + CASES.index(case))
    lay = _layout(rng, case)
    for _ in range(25):
        c, g = _dual(rng, lay)
        general = dual_margins(lay, c, general=True)
        _same(dual_margins(lay, c), general)
        _same(dual_margins(lay, c, lay.nu.copy()), general)   # the exact-cone formula path (nu given)
        nu = np.where(lay.structure.frictional, rng.uniform(0.5, 3.0, size=lay.m), 0.0)
        _same(dual_margins(lay, c, nu), dual_margins(lay, c, nu, general=True))
        _same(dual_roots(lay, None, g), dual_roots(lay, None, g, general=True))
        _same(dual_roots(lay, c), dual_roots(lay, c, general=True))
        r_fast, e_fast = certificate_root_estimate(lay, g)
        r_gen, e_gen = certificate_root_estimate(lay, g, general=True)
        assert e_fast == e_gen
        _same(r_fast, r_gen)


def test_cases_cover_every_fast_path():
    """The sweep reaches each shortcut: point_exact, diagonal single block (point, soft) and the plain dual path."""
    rng = np.random.default_rng(0)
    lays = [_layout(rng, case) for case in CASES]
    st = [lay.structure for lay in lays]
    assert any(s.point_exact for s in st)
    assert any(s.diagonal and len(s.blocks) == 1 and not s.point_exact for s in st)      # soft, exact
    assert any(s.diagonal and len(s.blocks) > 1 for s in st)                              # exact, mixed
    assert any(lay.axis_scale is not None and lay.structure.point_exact for lay in lays)  # elliptic
    assert any(s.plain and s.all_frictional and lay.dim == 3 for s, lay in zip(st, lays))
    assert {int(k) for s in st for k in s.kinds} == {int(k) for k in Kind}
    assert any((s.role == Role.TORSION).any() for s in st)


def test_roots_are_where_the_margins_change_sign():
    """The general roots themselves: the margins at 0.999 / 1.001 times the root have opposite signs."""
    rng = np.random.default_rng(5)
    for model, dim, mu_zero, _, cones in CASES:
        lay = _layout(rng, (model, dim, mu_zero, True, cones))
        for _ in range(10):
            x = _forces(rng, lay)
            x[lay.normal_idx] = np.abs(x[lay.normal_idx]) + 0.1
            r = margin_roots(lay, x, general=True)
            fin = np.isfinite(r) & (r > 0)
            fr = lay.structure.frictional
            for f, sign in ((0.999, 1), (1.001, -1)):
                nu = np.where(fr, np.where(fin, f * r, 1.0), 0.0)
                mar = cone_margins(lay, x, nu, general=True)
                assert np.all(sign * mar[fin] >= -1e-12)
