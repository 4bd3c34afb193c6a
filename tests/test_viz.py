"""Pictures: :func:`graspopt.viz.plot_grasps` and :func:`graspopt.viz.plot_grasp_analysis`.

Each drawing goes to ``tmp_path`` at a low resolution (fast); the file must
be a real PNG of non-trivial size whose pixel size is the returned figure's.
Bad arguments must raise :class:`graspopt.GraspInputError` naming the
argument, before anything is written.  The view directions and the outline
are checked numerically; the overall look is checked by eye.
"""

from __future__ import annotations

import os
import re
import subprocess
import sys

import numpy as np
import pytest

pytest.importorskip("matplotlib", reason='pictures need matplotlib: pip install "graspopt[viz]"')

import graspopt as go  # noqa: E402
from graspopt import viz  # noqa: E402
from graspopt.errors import MissingDependency
from graspopt.mesh import primitive
from graspopt.viz import _mesh
from matplotlib.figure import Figure
from graspopt.synthesis import (ParallelJawGripper, SynthesisResult, SynthesizedGrasp, synthesize_antipodal,
                                synthesize_multifinger)

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
MIN_BYTES = 5_000   # an empty white canvas at dpi 60 is ~1 kB
DPI = 60


def assert_png(path, fig=None, dpi=DPI) -> None:
    """The file exists, starts with the PNG signature and holds a real picture (of ``fig``'s size).

    Parameters
    ----------
    path : str or Path
    fig : matplotlib Figure, optional
        The returned figure: the file must have its pixel size at ``dpi``.
    """
    with open(path, "rb") as fh:
        data = fh.read()
    assert data[:8] == PNG_SIGNATURE, f"{path} is not a PNG"
    assert len(data) > MIN_BYTES, f"{path} is suspiciously small ({len(data)} bytes)"
    # IHDR: width and height follow the signature, the chunk length and the chunk type
    width, height = int.from_bytes(data[16:20], "big"), int.from_bytes(data[20:24], "big")
    assert width > 100 and height > 100
    if fig is not None:
        w, h = fig.get_size_inches() * dpi
        assert abs(width - w) <= 1 and abs(height - h) <= 1
    assert not [f for f in os.listdir(os.path.dirname(os.path.abspath(path))) if f.endswith(".tmp")]


def figure_text(fig) -> str:
    """All texts of a figure (figure texts and axes titles), one per line."""
    texts = [t.get_text() for t in fig.texts] + [ax.get_title() for ax in fig.axes]
    texts += [t.get_text() for ax in fig.axes for t in ax.texts]
    return "\n".join(texts)


# =========================================================================== fixtures
@pytest.fixture(scope="module")
def box():
    """A 60 x 40 x 100 mm box."""
    return primitive("box")


@pytest.fixture(scope="module")
def jaw_result(box):
    """A small real parallel-jaw synthesis run on the box."""
    res = synthesize_antipodal(box, ParallelJawGripper(max_width=0.085), mu=0.5, n_samples=60, top_k=3, seed=0)
    assert len(res) >= 1
    return res


@pytest.fixture(scope="module")
def finger_result():
    """A small real three-finger synthesis run on a coarse sphere (no local search: fast)."""
    sphere = primitive("sphere", subdivisions=2)
    res = synthesize_multifinger(sphere, 3, mu=0.5, top_k=2, n_starts=4, local_search=False, seed=0)
    assert len(res) >= 1
    return sphere, res


def planar_grasp() -> go.Grasp:
    """Three contacts on a 30 mm disc, radial normals."""
    ang = np.radians([90.0, 210.0, 330.0])
    p = 0.03 * np.stack([np.cos(ang), np.sin(ang)], axis=1)
    return go.Grasp.from_arrays(p, p, mu=0.3)


def spatial_grasp() -> go.Grasp:
    """Three contacts on a 40 mm sphere, radial normals."""
    p = 0.04 * np.array([[1.0, 0.0, 0.0], [-0.5, 0.8, 0.0], [-0.5, -0.8, 0.1]])
    p /= np.linalg.norm(p, axis=1, keepdims=True) / 0.04
    return go.Grasp.from_arrays(p, p, mu=0.5)


# =========================================================================== plot_grasps
def test_plot_grasps_parallel_jaw(tmp_path, box, jaw_result):
    out = tmp_path / "jaw.png"
    fig = viz.plot_grasps(box, jaw_result, out, top=2, dpi=DPI, title="box")
    assert isinstance(fig, Figure)
    assert_png(out, fig)
    assert len(fig.axes) == 3                                  # an overview and one panel per grasp
    text = figure_text(fig)
    assert "box" in text and "overview" in text
    assert f"best 2 of {len(jaw_result)} grasps" in text
    assert "#1" in text and "#2" in text and "#3" not in text
    assert "width" in text and "margin" in text


def test_plot_grasps_without_path_writes_nothing(tmp_path, box, jaw_result, monkeypatch):
    monkeypatch.chdir(tmp_path)
    fig = viz.plot_grasps(box, jaw_result, top=1)
    assert isinstance(fig, Figure) and len(fig.axes) == 1     # a lone grasp needs no overview
    assert os.listdir(tmp_path) == []
    assert f"best 1 of {len(jaw_result)} grasps" in figure_text(fig)
    fig.savefig(tmp_path / "later.png", dpi=DPI)               # the returned figure can still be written
    assert_png(tmp_path / "later.png", fig)


def test_all_grasps_drawn_says_so(box, jaw_result):
    fig = viz.plot_grasps(box, jaw_result, top=len(jaw_result) + 5)
    text = figure_text(fig)
    assert f"all {len(jaw_result)} grasps" in text and "best" not in text
    assert len(fig.axes) == len(jaw_result) + 1


def test_plot_grasps_multifinger_one_view_and_mu_override(tmp_path, finger_result):
    sphere, res = finger_result
    out = tmp_path / "fingers.png"
    fig = viz.plot_grasps(sphere, res, str(out), view=(30, 45), mu=0.8, dpi=DPI)
    assert_png(out, fig)
    assert "$\\mu$ = 0.8" in figure_text(fig)
    assert "3 contacts" in figure_text(fig)


def test_plot_grasps_single_grasp_and_plain_grasp(tmp_path, box, jaw_result):
    """A lone SynthesizedGrasp, and a list holding a plain 3-D Grasp."""
    fig = viz.plot_grasps(box, jaw_result[0], tmp_path / "one.png", gripper=ParallelJawGripper(max_width=0.085),
                          dpi=DPI)
    assert_png(tmp_path / "one.png", fig)
    g = go.Grasp.from_arrays([[0.03, 0.0, 0.0], [-0.03, 0.0, 0.0]], [[1.0, 0, 0], [-1.0, 0, 0]], mu=0.4)
    fig = viz.plot_grasps(box, [g], tmp_path / "plain.png", dpi=DPI)
    assert_png(tmp_path / "plain.png", fig)


def test_plot_grasps_empty_result_draws_the_mesh(tmp_path, box):
    empty = SynthesisResult((), reason="nothing fits the gripper")
    fig = viz.plot_grasps(box, empty, tmp_path / "empty.png", dpi=DPI)
    assert_png(tmp_path / "empty.png", fig)
    assert "no grasps: nothing fits the gripper" in figure_text(fig)


def test_grasp_panels_zoom_in_on_a_large_object(tmp_path):
    """On a 1 m box, panels of two small grasps show their grasp, not the whole box; the overview shows it all."""
    big = primitive("box", extents=(1.0, 1.0, 1.0))
    p = np.array([[0.5, 0.0, 0.0], [0.5, 0.02, 0.03], [0.5, -0.02, 0.03]])
    g1 = go.Grasp.from_arrays(p, [[1.0, 0, 0]] * 3, mu=0.5)
    g2 = go.Grasp.from_arrays(p[:, [1, 0, 2]], [[0, 1.0, 0]] * 3, mu=0.5)
    fig = viz.plot_grasps(big, [g1, g2])
    overview, first, second = fig.axes
    span = lambda ax: max(np.ptp(ax.get_xlim()), np.ptp(ax.get_ylim()))   # noqa: E731  (millimetres)
    assert span(overview) >= 1000.0
    assert span(first) < 300.0 and span(first) == pytest.approx(span(second))
    one = viz.plot_grasps(big, g1)                                     # no overview: the whole object
    assert span(one.axes[0]) >= 1000.0


# =========================================================================== views and geometry
def test_jaw_view_is_across_the_jaws(jaw_result):
    """Perpendicular to the approach up to 25 deg, 20-45 deg off the jaws' plane: the jaws show apart."""
    for g in jaw_result:
        d = _mesh.jaw_view(g.pose)
        x, y, z = g.pose[:3, 0], g.pose[:3, 1], g.pose[:3, 2]
        assert abs(np.linalg.norm(d) - 1) < 1e-12
        assert abs(d @ z) <= np.sin(np.radians(25)) + 1e-12
        inplane = d - (d @ z) * z
        off = np.degrees(np.arctan2(abs(inplane @ x), abs(inplane @ y)))
        assert 20 - 1e-9 <= off <= 45 + 1e-9
        frame = _mesh.camera_frame(d)
        gap = (g.points[1] - g.points[0]) @ frame[:2].T          # the contacts, in the image
        assert np.linalg.norm(gap) >= 0.6 * g.width


def test_jaw_view_of_a_grasp_from_below_looks_slightly_down():
    """Approach straight up, closing along x: the view is horizontal-ish and looks down, not up."""
    pose = np.eye(4)
    d = _mesh.jaw_view(pose)
    assert d[2] > 0.2 and abs(d @ pose[:3, 2]) <= np.sin(np.radians(25)) + 1e-12


def test_contacts_view_sees_the_contact_plane():
    """Three contacts on a horizontal circle: the view is within 40 deg of vertical, and looks down."""
    ang = np.radians([0.0, 120.0, 240.0])
    p = np.stack([np.cos(ang), np.sin(ang), np.zeros(3)], axis=1) * 0.03
    d = _mesh.contacts_view(p, p / 0.03)
    assert d[2] >= np.cos(np.radians(40)) - 1e-12
    assert d[2] < 0.99                                            # tilted: the cones show in profile


def test_camera_frame_is_right_handed_with_z_up():
    for d in ([1.0, 0.0, 0.0], [0.3, -0.5, 0.4], [0.0, 0.0, 1.0]):
        R = _mesh.camera_frame(np.array(d))
        np.testing.assert_allclose(R @ R.T, np.eye(3), atol=1e-12)
        assert np.linalg.det(R) > 0
        np.testing.assert_allclose(R[2], np.array(d) / np.linalg.norm(d))
    assert _mesh.camera_frame(np.array([1.0, 0.0, 0.0]))[1] @ [0, 0, 1] == pytest.approx(1.0)


def test_outline_of_a_sphere_is_its_rim():
    """The outer outline of a sphere seen from any side lies on the projected circle of radius r."""
    v, f = _mesh.display_mesh(primitive("sphere", subdivisions=3).mesh)
    for d in ([1.0, 0.0, 0.0], [0.2, 0.5, 0.8]):
        R = _mesh.camera_frame(np.array(d))
        seg = _mesh.outline_edges(v, f, R, eps=0.002)
        assert len(seg) >= 20
        r2 = np.linalg.norm(seg.reshape(-1, 3) @ R[:2].T, axis=1)
        assert np.all(r2 > 0.9 * 0.04) and np.all(r2 <= 0.04 + 1e-9)


def test_points_in_triangles():
    tri = np.array([[[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]], [[2.0, 2.0], [2.0, 3.0], [3.0, 2.0]]])
    p = np.array([[0.2, 0.2], [0.9, 0.9], [2.2, 2.2], [-0.1, 0.5], [2.6, 2.6]])
    np.testing.assert_array_equal(_mesh.points_in_triangles(p, tri, chunk_elements=2),
                                  [True, False, True, False, False])


def test_decimation_keeps_at_most_max_faces():
    dense = primitive("sphere", subdivisions=5)            # 20480 faces
    tri = _mesh.display_triangles(dense.mesh)
    assert 0.5 * _mesh.MAX_FACES < len(tri) <= _mesh.MAX_FACES
    # the decimated surface stays on the sphere (vertex clusters average nearby points)
    r = np.linalg.norm(tri.reshape(-1, 3), axis=1)
    assert np.all(np.abs(r - 0.04) < 0.004)


def test_cones_open_into_the_object():
    """Every cone point lies on the -normal side of its contact, within the half-angle atan(mu)."""
    p = np.array([[0.0, 0.0, 0.0], [1.0, 2.0, 3.0]])
    n = np.array([[0.0, 0.0, 1.0], [1.0, 1.0, 0.0]]) / np.array([[1.0], [np.sqrt(2)]])
    mu = np.array([0.5, 2.0])
    frames = go.Grasp.from_arrays(p, n, mu=mu).frames()
    tris, rim, base = _mesh.cone_geometry(p, frames, mu, mu, 0.1)
    d = rim - p[:, None, :]
    depth = -(d * n[:, None, :]).sum(axis=2)                 # along -normal
    assert np.all(depth > 0)
    radial = np.linalg.norm(d + depth[..., None] * n[:, None, :], axis=2)
    np.testing.assert_allclose(radial / depth, mu[:, None] * np.ones_like(depth), rtol=1e-9)
    np.testing.assert_allclose(base, p - (0.1 * np.minimum(1, 1 / mu))[:, None] * n)


# =========================================================================== plot_grasp_analysis
def test_analysis_planar_with_result(tmp_path):
    g = planar_grasp()
    res = go.force_closure(g)
    assert res.is_force_closure
    fig = viz.plot_grasp_analysis(g, tmp_path / "planar.png", result=res, title="planar", dpi=DPI)
    assert isinstance(fig, Figure)
    assert_png(tmp_path / "planar.png", fig)


def test_analysis_planar_certificate(tmp_path):
    g = go.Grasp.from_arrays([[0.0, 0.0], [0.05, 0.02]], [[-1.0, 0.0], [1.0, 0.0]], mu=0.1)
    fig = viz.plot_grasp_analysis(g, tmp_path / "cert.png", certificate=[0.3, -0.2, 0.9], dpi=DPI)
    assert_png(tmp_path / "cert.png", fig)


def test_analysis_spatial_forces_and_certificate(tmp_path):
    g = spatial_grasp()
    forces = -g.normals / 3.0
    fig = viz.plot_grasp_analysis(g, tmp_path / "spatial.png", forces=forces,
                                  certificate=[0.0, 0.1, 0.0, 0.0, 0.0, 1.0], view=(40, 10), dpi=DPI)
    assert_png(tmp_path / "spatial.png", fig)


def test_analysis_without_path_returns_the_figure(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    fig = viz.plot_grasp_analysis(spatial_grasp())
    assert isinstance(fig, Figure) and os.listdir(tmp_path) == []
    assert len(fig.legends) == 1


def test_analysis_accepts_synthesized_grasp(tmp_path, jaw_result):
    fig = viz.plot_grasp_analysis(jaw_result[0], tmp_path / "synth.png", dpi=DPI)
    assert_png(tmp_path / "synth.png", fig)


def test_importing_graspopt_does_not_import_matplotlib():
    code = "import sys, graspopt, graspopt.viz; print('matplotlib' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"


# =========================================================================== without matplotlib
MISSING = 'pictures need matplotlib, which is not installed: pip install "graspopt[viz]"'


def test_missing_matplotlib_gives_one_line(monkeypatch, box, jaw_result):
    monkeypatch.setitem(sys.modules, "matplotlib", None)          # "import matplotlib" now fails
    with pytest.raises(MissingDependency) as info:
        viz.plot_grasps(box, jaw_result)
    assert str(info.value) == MISSING
    assert isinstance(info.value, ImportError) and info.value.module == "matplotlib"
    with pytest.raises(MissingDependency, match=re.escape(MISSING)):
        viz.plot_grasp_analysis(spatial_grasp())


def test_graspopt_and_viz_import_without_matplotlib():
    """In a fresh interpreter where matplotlib cannot be imported: the import works, a plot says why not."""
    code = ("import sys; sys.modules['matplotlib'] = None\n"
            "import graspopt, graspopt.viz, numpy as np\n"
            "g = graspopt.Grasp.from_arrays(np.eye(3), np.eye(3))\n"
            "try:\n    graspopt.viz.plot_grasp_analysis(g)\n"
            "except ImportError as e:\n    print(e)\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True,
                         env={**os.environ, "PYTHONPATH": os.pathsep.join(sys.path)})
    assert out.stdout.strip() == MISSING


# =========================================================================== writing files
def test_write_is_atomic_on_keyboard_interrupt(tmp_path, box, jaw_result, monkeypatch):
    """A save killed half-way leaves neither a partial picture nor a temporary file; an old picture stays."""
    def killed_savefig(self, fh, **kwargs):
        fh.write(b"\x89PNG partial")
        raise KeyboardInterrupt

    monkeypatch.setattr(Figure, "savefig", killed_savefig)
    out = tmp_path / "grasps.png"
    with pytest.raises(KeyboardInterrupt):
        viz.plot_grasps(box, jaw_result, out, top=1, dpi=DPI)
    assert os.listdir(tmp_path) == []
    out.write_bytes(b"old picture")
    with pytest.raises(KeyboardInterrupt):
        viz.plot_grasp_analysis(spatial_grasp(), out, dpi=DPI)
    assert os.listdir(tmp_path) == ["grasps.png"] and out.read_bytes() == b"old picture"


def test_write_replaces_an_existing_picture(tmp_path, box, jaw_result):
    out = tmp_path / "grasps.png"
    out.write_bytes(b"old picture")
    fig = viz.plot_grasps(box, jaw_result, out, top=1, dpi=DPI)
    assert_png(out, fig)
    assert os.listdir(tmp_path) == ["grasps.png"]


def test_path_is_a_directory(tmp_path, box, jaw_result):
    with raises("path") as info:
        viz.plot_grasps(box, jaw_result, tmp_path)
    assert "is a folder" in str(info.value)
    with raises("path"):
        viz.plot_grasp_analysis(spatial_grasp(), tmp_path)
    assert os.listdir(tmp_path) == []


# =========================================================================== bad arguments
def raises(field: str):
    """``pytest.raises`` for a GraspInputError whose message starts with ``"field:"``."""
    return pytest.raises(go.GraspInputError, match=r"^" + re.escape(field) + ":")


@pytest.mark.parametrize("top", [0, -1, 1.5, True, "2"])
def test_bad_top(tmp_path, box, jaw_result, top):
    with raises("top"):
        viz.plot_grasps(box, jaw_result, tmp_path / "x.png", top=top)


def test_missing_directory(tmp_path, box, jaw_result):
    missing = tmp_path / "no" / "such" / "dir" / "x.png"
    with raises("path") as info:
        viz.plot_grasps(box, jaw_result, missing)
    assert "does not exist" in str(info.value)
    with raises("path"):
        viz.plot_grasp_analysis(planar_grasp(), missing)
    assert not missing.parent.exists()


@pytest.mark.parametrize("name", ["x.notanimage", "x", "folder/"])
def test_bad_file_names(tmp_path, box, jaw_result, name):
    with raises("path"):
        viz.plot_grasps(box, jaw_result, str(tmp_path) + "/" + name)


@pytest.mark.parametrize("kwargs, field", [
    (dict(view=[]), "view"),
    (dict(view=(1, 2, 3)), "view"),
    (dict(view=(20, float("nan"))), "view"),
    (dict(view="top"), "view"),
    (dict(dpi=0), "dpi"),
    (dict(dpi=float("inf")), "dpi"),
    (dict(mu=-0.1), "mu"),
    (dict(title=3), "title"),
    (dict(gripper="robotiq"), "gripper"),
])
def test_bad_plot_grasps_options(tmp_path, box, jaw_result, kwargs, field):
    with raises(field):
        viz.plot_grasps(box, jaw_result, tmp_path / "x.png", **kwargs)
    assert not (tmp_path / "x.png").exists()


def test_bad_plot_grasps_inputs(tmp_path, box, jaw_result):
    with raises("obj"):
        viz.plot_grasps(box.mesh, jaw_result, tmp_path / "x.png")
    with raises("result_or_grasps"):
        viz.plot_grasps(box, 42, tmp_path / "x.png")
    with raises("result_or_grasps[1]"):
        viz.plot_grasps(box, [jaw_result[0], "grasp"], tmp_path / "x.png")
    with raises("result_or_grasps[0]"):
        viz.plot_grasps(box, [planar_grasp()], tmp_path / "x.png")


def test_bad_plot_grasp_analysis_inputs(tmp_path):
    g = spatial_grasp()
    out = tmp_path / "x.png"
    with raises("grasp"):
        viz.plot_grasp_analysis(np.zeros((3, 3)), out)
    with raises("forces"):
        viz.plot_grasp_analysis(g, out, forces=np.zeros((2, 3)))
    with raises("forces"):
        viz.plot_grasp_analysis(g, out, forces=np.full((3, 3), np.nan))
    with raises("certificate"):
        viz.plot_grasp_analysis(g, out, certificate=np.zeros(3))      # spatial wrenches have 6 entries
    with raises("certificate"):
        viz.plot_grasp_analysis(planar_grasp(), out, certificate=np.zeros(6))
    with raises("view"):
        viz.plot_grasp_analysis(g, out, view=(10,))
    with raises("mu"):
        viz.plot_grasp_analysis(g, out, mu=float("inf"))
    assert not out.exists()


def test_bad_arguments_are_value_errors(tmp_path, box, jaw_result):
    """GraspInputError is a ValueError, so generic handlers catch it too."""
    with pytest.raises(ValueError):
        viz.plot_grasps(box, jaw_result, tmp_path / "x.png", top=0)
