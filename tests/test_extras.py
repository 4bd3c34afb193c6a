"""A missing optional extra gives one line with the pip command, never a traceback from deep inside."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

import graspopt as go
from graspopt import backends
from graspopt.mesh import primitive


def _grasp():
    ang = np.deg2rad([0, 120, 240])
    n = np.stack([np.cos(ang), np.sin(ang), np.zeros(3)], axis=1)
    return go.Grasp.from_arrays(0.05 * n, n, mu=0.5)


def test_antipodal_without_python_fcl(monkeypatch):
    monkeypatch.setitem(sys.modules, "fcl", None)          # import fcl now raises ImportError
    with pytest.raises(go.MissingDependency) as err:
        go.synthesize_antipodal(primitive("box"), mu=0.5)
    msg = str(err.value)
    assert msg.endswith('pip install "graspopt[synthesis]"') and "\n" not in msg and "python-fcl" in msg
    assert isinstance(err.value, ImportError) and err.value.module == "fcl"


def test_to_cvxpy_without_cvxpy(monkeypatch):
    monkeypatch.setitem(sys.modules, "cvxpy", None)
    with pytest.raises(go.MissingDependency, match=r'pip install "graspopt\[cvxpy\]"$'):
        go.to_cvxpy(_grasp())


@pytest.mark.parametrize("name, module, extra", [("ecos", "ecos", "solvers"), ("qoco", "qoco", "solvers"),
                                                 ("highs", "highspy", "solvers")])
def test_backend_without_its_package(monkeypatch, request, name, module, extra):
    monkeypatch.setitem(sys.modules, module, None)
    monkeypatch.delitem(sys.modules, f"graspopt.backends.{name}_", raising=False)
    for forget in (backends._load.cache_clear, backends._FAILED.clear):  # what loaded, now and afterwards
        forget()
        request.addfinalizer(forget)
    cones = ("inner", 8) if name == "highs" else "exact"       # HiGHS takes only the pyramids
    with pytest.raises(go.GraspInputError) as err:
        go.force_closure(_grasp(), backend=name, cones=cones)
    assert str(err.value) == (f"backend: {name!r} is not available ({module} is not installed: "
                              f'pip install "graspopt[{extra}]")')
    assert name not in go.available_backends()
    assert go.force_closure(_grasp()).is_force_closure         # the default backend is a core dependency


def test_the_core_imports_no_optional_package():
    code = ("import sys, graspopt, graspopt.viz, graspopt.scene, graspopt.benchmark, graspopt.problemfile; "
            "heavy = ['matplotlib', 'cvxpy', 'fcl', 'scs', 'qoco', 'ecos', 'highspy', 'qpsolvers', 'osqp']; "
            "print([m for m in heavy if m in sys.modules])")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"


def test_pictures_without_matplotlib(monkeypatch):
    for name in [m for m in sys.modules if m == "matplotlib" or m.startswith("matplotlib.")]:
        monkeypatch.delitem(sys.modules, name)
    monkeypatch.setitem(sys.modules, "matplotlib", None)
    from graspopt import viz

    with pytest.raises(go.MissingDependency, match=r'^pictures need matplotlib.*pip install "graspopt\[viz\]"$'):
        viz.plot_grasp_analysis(_grasp())
    assert len(go.scene.grasp_scene(_grasp()).geometry) > 0       # scenes need trimesh only
