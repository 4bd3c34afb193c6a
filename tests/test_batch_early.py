"""Verdict-only mode of graspopt.batch.force_closure: torques about the line through two contacts,
tried before the margin program."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("numba")
import graspopt.batch as gb  # noqa: E402

from test_batch import TOL, random_batch, single  # noqa: E402


def _rotation(rng: np.random.Generator) -> np.ndarray:
    q, r = np.linalg.qr(rng.normal(size=(3, 3)))
    return q * np.sign(np.diag(r))


def _squeeze_and_a_side_push(rng: np.random.Generator, size: float) -> tuple[np.ndarray, np.ndarray]:
    """Two antipodal contacts on the x axis and a third at (0, 1, 0) pushing along -z, rotated and moved:
    the pair squeezes strictly inside its cones, nothing but the third contact resists a torque about the
    pair's line, so the margin is exactly 0 and that torque is the only separating wrench."""
    p = np.array([[-1.0, 0, 0], [1, 0, 0], [0, 1, 0]])
    n = np.array([[-1.0, 0, 0], [1, 0, 0], [0, 0, 1]])
    R = _rotation(rng)
    return size * p @ R.T + rng.normal(size=3), n @ R.T


def test_a_torque_about_a_pair_line_decides_a_zero_margin_grasp():
    """The exact margin is 0 (single path); verdict only: not force closure with margin 0 and, as the
    certificate, the unit torque about the line through the two squeezing contacts (zero pairing
    velocity at both, torque along the line), under rigid motions and scale."""
    rng = np.random.default_rng(3)
    for size in (1e-3, 0.05, 20.0):
        p, n = _squeeze_and_a_side_push(rng, size)
        mu = np.full(3, 0.5)
        assert abs(single(p, n, mu, "point").margin) < 1e-6
        r = gb.force_closure(p[None], n[None], mu, margin_tol=np.inf)
        assert not r.is_force_closure[0] and r.status[0] == "kernel" and r.margin[0] == 0.0
        c = r.certificate[0]
        ref = p.mean(axis=0)
        v = c[:3] + np.cross(c[3:], p - ref)     # the pairing velocity of each contact's force
        scale = np.abs(c).max() * max(1.0, size)
        assert np.abs(v[:2]).max() < 1e-12 * scale
        axis = (p[1] - p[0]) / np.linalg.norm(p[1] - p[0])
        assert np.linalg.norm(np.cross(c[3:] / np.linalg.norm(c[3:]), axis)) < 1e-12
        assert -n[2] @ v[2] > 0.9 * np.linalg.norm(v[2])   # strictly inside the third dual cone


def test_verdicts_with_and_without_the_early_torques_agree():
    """Random three- and four-contact grasps (most of those not force closure settled by a pair-line
    torque in verdict-only mode): the verdicts equal the exact mode's outside the tolerance band; every
    margin-0 "no" carries a certificate whose pairing velocity vanishes at two contacts."""
    for m in (3, 4):
        p, n, mu = random_batch(400, m, seed=40 + m)
        quick = gb.force_closure(p, n, mu, margin_tol=np.inf)
        exact = gb.force_closure(p, n, mu)
        band = np.abs(exact.margin) <= 10 * TOL
        assert (quick.is_force_closure == exact.is_force_closure)[~band].all()
        early = np.flatnonzero(quick.margin == 0.0)
        assert len(early) > 0.3 * len(p) and not quick.is_force_closure[early].any()
        assert (exact.margin[early] <= 10 * TOL).all()
        for g in early:
            c = quick.certificate[g]
            v = c[:3] + np.cross(c[3:], p[g] - p[g].mean(axis=0))
            assert np.sort(np.linalg.norm(v, axis=1))[1] < 1e-12


def test_coplanar_four_contacts_leave_the_pair_route_and_agree():
    """Four coplanar contacts: the pair compressions span only 5 of the 6 internal-force directions, so the
    pair route refuses them (QR route instead); verdicts and margins still equal the single path's."""
    rng = np.random.default_rng(17)
    angles = rng.uniform(0, 2 * np.pi, size=(40, 4))
    p = 0.05 * np.stack([np.cos(angles), np.sin(angles), np.zeros_like(angles)], axis=2)
    n = p / 0.05 + 0.3 * rng.normal(size=p.shape)
    mu = rng.uniform(0.2, 1.0, size=(40, 4))
    exact = gb.force_closure(p, n, mu)
    quick = gb.force_closure(p, n, mu, margin_tol=np.inf)
    assert exact.kernel_fraction > 0.9
    for i in range(len(p)):
        s = single(p[i], n[i], mu[i], "point")
        if abs(s.margin) > 10 * TOL:
            assert s.is_force_closure == exact.is_force_closure[i] == quick.is_force_closure[i]
        if np.isfinite(s.margin) and s.rank == 6 and exact.status[i] != "single grasp":
            assert exact.margin[i] == pytest.approx(s.margin, abs=1e-6)
