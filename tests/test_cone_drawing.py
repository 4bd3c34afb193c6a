"""The drawn friction cones (:mod:`graspopt._cone_drawing`, :mod:`graspopt.viz`, :mod:`graspopt.scene`):
elliptic contacts get their elliptic cone, isotropic contacts the same circular cone as before."""

from __future__ import annotations

import numpy as np
import pytest

import graspopt as go
from graspopt import scene as gs
from graspopt._cone_drawing import cone_height, cone_rim, drawn_coefficients, drawn_frames
from graspopt.grasp import tangent_basis


def elliptic_grasp(seed: int = 0, m: int = 4) -> go.Grasp:
    rng = np.random.default_rng(seed)
    mu = rng.uniform(0.2, 1.6, m)
    return go.Grasp.from_arrays(rng.normal(size=(m, 3)), rng.normal(size=(m, 3)), mu=mu, model="elliptic",
                                mu2=mu * rng.uniform(0.3, 3.0, m), tangent=rng.normal(size=(m, 3)))


def local(points: np.ndarray, frames: np.ndarray, rim: np.ndarray) -> np.ndarray:
    """Rim points as ``(f_n, f_t1, f_t2)`` in each contact's frame ``[-n, t1, t2]`` (apex at the origin)."""
    return np.einsum("mij,msi->msj", frames, rim - points[:, None, :])


def assert_on_ellipse(f: np.ndarray, mu: np.ndarray, mu2: np.ndarray) -> None:
    fn, ft1, ft2 = f[..., 0], f[..., 1], f[..., 2]
    assert np.all(fn > 0)                                          # the cone opens into the object
    lhs = (ft1 / mu[:, None]) ** 2 + (ft2 / mu2[:, None]) ** 2
    np.testing.assert_allclose(lhs, fn ** 2, rtol=1e-12)
    # the rim reaches both semi-axes: mu f_n along t1 and mu2 f_n along t2
    np.testing.assert_allclose(np.abs(ft1).max(axis=1), mu * fn[:, 0], rtol=1e-12)
    np.testing.assert_allclose(np.abs(ft2).max(axis=1), mu2 * fn[:, 0], rtol=1e-2)   # sampled at 2 pi k / s


def test_cone_rim_is_the_friction_ellipse():
    g = elliptic_grasp()
    mu, mu2 = drawn_coefficients(g)
    h = cone_height(0.1, mu, mu2)
    rim, base = cone_rim(g.points, g.frames(), mu, mu2, h, 40, closed=True)
    assert rim.shape == (g.m, 41, 3)
    np.testing.assert_allclose(rim[:, 0], rim[:, -1], rtol=0, atol=1e-15)   # closed (sin 2 pi is not 0)
    f = local(g.points, g.frames(), rim)
    assert_on_ellipse(f, mu, mu2)
    np.testing.assert_allclose(f[..., 0], np.broadcast_to(h[:, None], f.shape[:2]), rtol=1e-12)
    np.testing.assert_allclose(base, g.points - h[:, None] * g.normals, rtol=1e-15)
    # wide cones are shortened by the larger coefficient, so the rim stays within length
    np.testing.assert_array_equal(h, 0.1 * np.minimum(1.0, 1.0 / np.maximum(mu, mu2)))
    assert np.all(np.abs(f[..., 1:]).max(axis=(1, 2)) <= 0.1 * (1 + 1e-12))


def test_viz_cones_of_elliptic_contacts():
    pytest.importorskip("matplotlib")
    from graspopt.viz import _mesh

    g = elliptic_grasp(1)
    mu, mu2 = drawn_coefficients(g)
    tris, rim, base = _mesh.cone_geometry(g.points, drawn_frames(g), mu, mu2, 0.2)
    assert_on_ellipse(local(g.points, g.frames(), rim), mu, mu2)
    np.testing.assert_array_equal(tris[:, :, 0], np.broadcast_to(g.points[:, None], tris[:, :, 0].shape))


def test_scene_cones_of_elliptic_contacts():
    pytest.importorskip("trimesh")
    g = elliptic_grasp(2)
    sc = gs.grasp_scene(g)
    rims = []
    for i in range(g.m):
        T, geom = sc.graph.get(f"cone{i}")
        v = np.asarray(sc.geometry[geom].vertices, dtype=float) @ T[:3, :3].T + T[:3, 3]
        np.testing.assert_allclose(v[0], g.points[i], rtol=0, atol=1e-15)   # the apex
        rims.append(v[1:])
    assert_on_ellipse(local(g.points, g.frames(), np.array(rims)), g.mu, g.mu2)


def test_cone_mesh_takes_mu2_and_tangent():
    pytest.importorskip("trimesh")
    n, t = np.array([0.0, 0.0, 1.0]), np.array([1.0, 1.0, 0.5])     # t is projected onto the tangent plane
    cone = gs.cone_mesh([0.0, 0.0, 0.0], n, 0.5, 0.2, segments=16, mu2=0.25, tangent=t)
    t1 = np.array([1.0, 1.0, 0.0]) / np.sqrt(2)
    frame = np.stack([-n, t1, np.cross(-n, t1)], axis=1)[None]
    f = local(np.zeros((1, 3)), frame, np.asarray(cone.vertices)[None, 1:])
    assert_on_ellipse(f, np.array([0.5]), np.array([0.25]))
    np.testing.assert_allclose(f[0, 0], [0.2, 0.1, 0.0], atol=1e-15)   # phi = 0: the t1 semi-axis


def test_a_given_mu_keeps_each_contacts_ratio():
    g = elliptic_grasp(3)
    mu, mu2 = drawn_coefficients(g, 0.3)
    np.testing.assert_array_equal(mu, np.full(g.m, 0.3))
    np.testing.assert_allclose(mu2, 0.3 * g.mu2 / g.mu, rtol=1e-15)
    point = go.Grasp.from_arrays(g.points, g.normals, mu=0.7)
    mu, mu2 = drawn_coefficients(point, 0.3)
    assert mu2 is mu


# =========================================================================== isotropic: unchanged
def _old_viz_rim(points, normals, mu, length, segments):
    """The circular cones drawn before elliptic contacts existed (viz: closed rim polylines)."""
    t1, t2 = tangent_basis(normals)
    height = length * np.minimum(1.0, 1.0 / np.maximum(mu, 1e-12))
    phi = np.linspace(0.0, 2.0 * np.pi, segments + 1)
    base = points - height[:, None] * normals
    ring = np.cos(phi)[None, :, None] * t1[:, None, :] + np.sin(phi)[None, :, None] * t2[:, None, :]
    return base[:, None, :] + (height * mu)[:, None, None] * ring, base


@pytest.mark.parametrize("tangent", [False, True])
def test_isotropic_cones_are_unchanged(tangent):
    pytest.importorskip("matplotlib")
    from graspopt.viz import _mesh

    rng = np.random.default_rng(5)
    mu = np.array([0.0, 0.3, 1.0, 2.5, 1e-8])
    g = go.Grasp.from_arrays(rng.normal(size=(5, 3)), rng.normal(size=(5, 3)), mu=mu, model="point")
    tris, rim, base = _mesh.cone_geometry(g.points, drawn_frames(g), *drawn_coefficients(g), 0.1)
    old_rim, old_base = _old_viz_rim(g.points, g.normals, g.mu, 0.1, _mesh.CONE_SEGMENTS)
    np.testing.assert_array_equal(rim, old_rim)
    np.testing.assert_array_equal(base, old_base)
    if tangent:   # a point contact with its own tangent axis: still the same circle (turned in its plane)
        tg = go.Grasp.from_arrays(g.points, g.normals, mu=mu, tangent=rng.normal(size=(5, 3)))
        _, trim, tbase = _mesh.cone_geometry(tg.points, drawn_frames(tg), *drawn_coefficients(tg), 0.1)
        radial = np.linalg.norm(trim - tbase[:, None, :], axis=2)
        np.testing.assert_allclose(radial, np.linalg.norm(old_rim - old_base[:, None, :], axis=2), atol=1e-15)


def test_isotropic_scene_cones_are_unchanged():
    pytest.importorskip("trimesh")
    g = go.Grasp.from_arrays([[0.0, 0.0, 0.0], [0.1, 0.0, 0.02]], [[0.3, -0.4, 1.2], [-1.0, 0.1, 0.0]],
                             mu=[0.4, 1.7])
    sc = gs.grasp_scene(g, mu=0.6)
    height = gs.CONE_FRACTION * gs.symbol_size(None, [g.points])
    for i in range(g.m):
        n = g.normals[i] / np.linalg.norm(g.normals[i])
        t1, t2 = tangent_basis(n[None])
        phi = 2.0 * np.pi * np.arange(gs.CONE_SEGMENTS) / gs.CONE_SEGMENTS
        old = g.points[i] - height * n + (0.6 * height) * (np.cos(phi)[:, None] * t1 + np.sin(phi)[:, None] * t2)
        T, geom = sc.graph.get(f"cone{i}")
        v = np.asarray(sc.geometry[geom].vertices, dtype=float) @ T[:3, :3].T + T[:3, 3]
        np.testing.assert_allclose(v[1:], old, rtol=0, atol=1e-16)


def test_plot_grasp_analysis_of_an_elliptic_grasp(tmp_path):
    pytest.importorskip("matplotlib")
    from graspopt import viz

    g = elliptic_grasp(4, m=3)
    fig = viz.plot_grasp_analysis(g, tmp_path / "elliptic.png", result=go.force_closure(g), dpi=60)
    labels = [t.get_text() for leg in fig.legends + [ax.get_legend() for ax in fig.axes if ax.get_legend()]
              for t in leg.get_texts()]
    assert any("mu_2" in s for s in labels), labels
    assert (tmp_path / "elliptic.png").stat().st_size > 0


def test_plot_grasps_of_an_elliptic_grasp():
    pytest.importorskip("matplotlib")
    from graspopt import viz
    from graspopt.mesh import primitive

    box = primitive("box")
    g = go.Grasp.from_arrays([[0.03, 0.0, 0.0], [-0.03, 0.0, 0.0]], [[1.0, 0.0, 0.0], [-1.0, 0.0, 0.0]], mu=0.6,
                             model="elliptic", mu2=0.3, tangent=[[0.0, 0.0, 1.0]] * 2)
    fig = viz.plot_grasps(box, g, dpi=40)
    text = "\n".join(t.get_text() for t in fig.texts)
    assert "elliptic friction cones" in text and r"$\mu_2$ = 0.3" in text
    iso = viz.plot_grasps(box, go.Grasp.from_arrays(g.points, g.normals, mu=0.6), dpi=40)
    assert "half-angle" in "\n".join(t.get_text() for t in iso.texts)
