"""Numbers must be real numbers: one rule (``graspopt.grasp.as_float_array``) for every public entry point.

Strings (``"0.5"``, ``b"0.5"``, string arrays), booleans (also one inside a
list of numbers), complex values, ``None`` and other objects raise
:class:`graspopt.GraspInputError` naming the field; Python ints and floats,
numpy numeric scalars and arrays, lists and tuples of numbers and object
arrays of numbers all give identical results.
"""

from __future__ import annotations

import dataclasses
import re
from fractions import Fraction

import numpy as np
import pytest

import graspopt as go
from graspopt.analysis.sensitivity import margin_gradient
from graspopt.grasp import as_float, as_float_array

P3 = np.array([[1.0, 0.0, 0.0], [-0.5, 0.8, 0.0], [-0.5, -0.8, 0.1]])
N3 = P3.copy()
P2 = np.array([[1.0, 0.0], [-1.0, 0.25], [0.0, 1.0]])
N2 = P2.copy()
G = go.Grasp.from_arrays(P3, N3, mu=0.5)
W = np.array([0.0, 0.0, -1.0, 0.0, 0.0, 0.0])
J = np.arange(18, dtype=float).reshape(9, 2) / 8.0
TASK = np.array([W, -W, [0.25, 0.0, 0.0, 0.0, 0.0, 0.0]])

# name -> (call taking the value under test, a valid value, field named in the message)
ENTRY = {
    "Grasp.from_arrays/points": (lambda v: go.Grasp.from_arrays(v, N3), P3, "points"),
    "Grasp.from_arrays/normals": (lambda v: go.Grasp.from_arrays(P3, v), N3, "normals"),
    "Grasp.from_arrays/mu": (lambda v: go.Grasp.from_arrays(P3, N3, mu=v), 0.5, "mu"),
    "Grasp.from_arrays/mu-array": (lambda v: go.Grasp.from_arrays(P3, N3, mu=v), np.array([0.5, 0.25, 1.0]), "mu"),
    "Grasp.from_arrays/torsion": (lambda v: go.Grasp.from_arrays(P3, N3, model="soft", torsion=v), 0.125, "torsion"),
    "Grasp.from_arrays/torsion-array": (lambda v: go.Grasp.from_arrays(P3, N3, model="soft", torsion=v),
                                        np.array([0.125, 0.25, 0.5]), "torsion"),
    "Grasp.from_arrays/reference": (lambda v: go.Grasp.from_arrays(P3, N3, reference=v), np.array([0.0, 0.25, 0.0]),
                                    "reference"),
    "Contact/position": (lambda v: go.Contact(v, [0.0, 0.0, 1.0]), np.array([0.0, 0.5, 1.0]), "position"),
    "Contact/normal": (lambda v: go.Contact([0.0, 0.0, 1.0], v), np.array([0.0, 0.0, 1.0]), "normal"),
    "Contact/mu": (lambda v: go.Contact([0.0, 0.0, 1.0], [0.0, 0.0, 1.0], mu=v), 0.5, "mu"),
    "Contact/torsion": (lambda v: go.Contact([0.0, 0.0, 1.0], [0.0, 0.0, 1.0], model="soft", torsion=v), 0.25,
                        "torsion"),
    "planar.grasp/points": (lambda v: go.planar.grasp(v, N2), P2, "points"),
    "planar.grasp/mu": (lambda v: go.planar.grasp(P2, N2, mu=v), 0.5, "mu"),
    "force_closure/tol": (lambda v: go.force_closure(G, tol=v), 0.0625, "tol"),
    "min_friction/wrench": (lambda v: go.min_friction(G, wrench=v), W, "wrench"),
    "min_friction/tol": (lambda v: go.min_friction(G, tol=v), 0.0625, "tol"),
    "distribute_forces/wrench": (lambda v: go.distribute_forces(G, v), W, "wrench"),
    "distribute_forces/max_normal_force": (lambda v: go.distribute_forces(G, W, max_normal_force=v), 10.0,
                                           "max_normal_force"),
    "distribute_forces/max_normal_force-array": (lambda v: go.distribute_forces(G, W, max_normal_force=v),
                                                 np.array([10.0, 20.0, 30.0]), "max_normal_force"),
    "distribute_forces/hand_jacobian": (lambda v: go.distribute_forces(G, W, hand_jacobian=v,
                                                                       joint_torque_limits=[100.0, 100.0]),
                                        J, "hand_jacobian"),
    "distribute_forces/joint_torque_limits": (lambda v: go.distribute_forces(G, W, hand_jacobian=J,
                                                                             joint_torque_limits=v),
                                              np.array([100.0, 50.0]), "joint_torque_limits"),
    "wrench_resistance/direction": (lambda v: go.wrench_resistance(G, v), W, "direction"),
    "quality.epsilon/torque_scale": (lambda v: go.quality.epsilon(G, torque_scale=v), 1.0, "torque_scale"),
    "quality.epsilon/rtol": (lambda v: go.quality.epsilon(G, rtol=v), 0.125, "rtol"),
    "quality.isotropy/torque_scale": (lambda v: go.quality.isotropy(G, torque_scale=v), 0.5, "torque_scale"),
    "quality.min_weight/torque_scale": (lambda v: go.quality.min_weight(G, torque_scale=v), 0.5, "torque_scale"),
    "quality.task_resistance/task": (lambda v: go.quality.task_resistance(G, v), TASK, "task"),
    "quality.TaskEllipsoid/center": (lambda v: go.quality.TaskEllipsoid(v, np.eye(6) / 8), W, "TaskEllipsoid.center"),
    "quality.TaskEllipsoid/matrix": (lambda v: go.quality.TaskEllipsoid(W, v), np.eye(6) / 8, "TaskEllipsoid.matrix"),
    "margin_gradient/tol": (lambda v: margin_gradient(G, tol=v), 0.0625, "tol"),
    "ParallelJawGripper/max_width": (lambda v: go.ParallelJawGripper(max_width=v), 0.125, "max_width"),
    "ParallelJawGripper/pad_radius": (lambda v: go.ParallelJawGripper(pad_radius=v), 0.0078125, "pad_radius"),
    "ParallelJawGripper/pad_compliance": (lambda v: go.ParallelJawGripper(pad_compliance=v), 0.0, "pad_compliance"),
    "to_cvxpy/wrench": (lambda v: go.to_cvxpy(G, wrench=v), W, "wrench"),
}


def _first_replaced(nested: list, value) -> list:
    """Copy of a nested list with its first scalar replaced by ``value``."""
    out = list(nested)
    out[0] = _first_replaced(out[0], value) if isinstance(out[0], list) else value
    return out


def _object_first(a: np.ndarray, value) -> np.ndarray:
    out = a.astype(object)
    out.flat[0] = value
    return out


def bad_values(valid) -> dict:
    """Every non-real-number spelling of ``valid`` (a scalar or an array)."""
    a = np.asarray(valid, dtype=float)
    if a.ndim == 0:
        v = float(a)
        return {"str": str(v), "bytes": str(v).encode(), "str-array": np.array([str(v)]), "str-0d": np.array(str(v)),
                "bool": True, "np.bool_": np.True_, "complex": complex(v, 0.0), "np.complex128": np.complex128(v),
                "complex-0d": np.array(v, dtype=complex), "object": object(), "dict": {"value": v},
                "list-of-str": [str(v)]}
    lst = a.tolist()
    return {"str-array": a.astype(str), "bytes-array": a.astype("S"), "str-in-list": _first_replaced(lst, "1.0"),
            "complex-array": a.astype(complex), "bool-array": a != 0, "bool-in-list": _first_replaced(lst, True),
            "np.bool_-in-list": _first_replaced(lst, np.True_), "object-None": _object_first(a, None),
            "object-str": _object_first(a, "0.5"), "object-bool": _object_first(a, True), "str": "0.5",
            "none-in-list": _first_replaced(lst, None)}


CASES = [(name, kind, bad) for name, (_, valid, _) in ENTRY.items() for kind, bad in bad_values(valid).items()]


def _needs(name: str) -> None:
    if name.startswith("to_cvxpy"):
        pytest.importorskip("cvxpy")


@pytest.mark.parametrize("name, kind, bad", CASES, ids=[f"{n}-{k}" for n, k, _ in CASES])
def test_rejected(name, kind, bad):
    _needs(name)
    call, _, field = ENTRY[name]
    with pytest.raises(go.GraspInputError) as exc:
        call(bad)
    assert re.match(rf"{re.escape(field)}(\[\d+\])?: ", str(exc.value)), str(exc.value)


def accepted_values(valid) -> dict:
    """Spellings of ``valid`` that must all give the same result."""
    a = np.asarray(valid, dtype=float)
    out = {"float64": a if a.ndim else float(a), "0d/array": np.array(a), "object": a.astype(object)}
    if np.array_equal(a.astype(np.float32), a):
        out["float32"] = a.astype(np.float32) if a.ndim else np.float32(a)
    if a.ndim == 0:
        out["np.float64"] = np.float64(a)
        if float(a).is_integer():
            out["int"], out["np.int64"] = int(a), np.int64(int(a))
        out["Fraction"] = Fraction(float(a))
    else:
        out["list"] = a.tolist()
        out["tuple"] = tuple(tuple(r) if isinstance(r, list) else r for r in a.tolist())
        out["list-of-np.float64"] = [np.float64(x) if a.ndim == 1 else list(map(np.float64, x)) for x in a]
        if np.array_equal(a, np.round(a)):
            out["int-array"] = a.astype(np.int64)
    return out


def fingerprint(obj):
    """A comparable summary of an analysis result (timings left out)."""
    if isinstance(obj, go.Grasp):
        return ("Grasp", fingerprint(obj.points), fingerprint(obj.normals), fingerprint(obj.mu), obj.models,
                fingerprint(obj.torsion), fingerprint(obj.reference))
    if isinstance(obj, np.ndarray):
        return ("array", obj.shape, str(obj.dtype), obj.tobytes())
    if isinstance(obj, float):
        return ("float", repr(obj))
    if isinstance(obj, (list, tuple)):
        return tuple(fingerprint(x) for x in obj)
    if isinstance(obj, dict):
        return tuple(sorted((k, fingerprint(v)) for k, v in obj.items() if "time" not in k))
    if dataclasses.is_dataclass(obj):
        return (type(obj).__name__, fingerprint({f.name: getattr(obj, f.name) for f in dataclasses.fields(obj)}))
    return obj


ACCEPT = [(name, kind, good) for name, (_, valid, _) in ENTRY.items() if not name.startswith("to_cvxpy")
          for kind, good in accepted_values(valid).items()]


@pytest.mark.parametrize("name, kind, good", ACCEPT, ids=[f"{n}-{k}" for n, k, _ in ACCEPT])
def test_accepted_spellings_give_identical_results(name, kind, good):
    call, valid, _ = ENTRY[name]
    assert fingerprint(call(good)) == fingerprint(call(valid))


@pytest.mark.parametrize("call, field", [
    (lambda: go.Grasp.from_arrays(P3, N3, mu=None), "mu"),
    (lambda: go.Grasp.from_arrays(P3, N3, model="soft", torsion=None), "torsion"),
    (lambda: go.Grasp.from_arrays(None, N3), "points"),
    (lambda: go.distribute_forces(G, None), "wrench"),
    (lambda: go.wrench_resistance(G, None), "direction"),
    (lambda: go.ParallelJawGripper(max_width=None), "max_width"),
])
def test_none_where_a_number_is_required(call, field):
    """``None`` used to become NaN ("must be finite, got nan"); it is named as what it is."""
    with pytest.raises(go.GraspInputError, match=rf"^{field}: must be (a number|numbers), got None"):
        call()


# --------------------------------------------------------------------------- the helper itself
@pytest.mark.parametrize("value, message", [
    ("0.5", "x: must be a number, got '0.5' (str)"),
    (b"0.5", "x: must be a number, got b'0.5' (bytes)"),
    (True, "x: must be a number, got True (bool)"),
    (1 + 2j, "x: must be a number, got (1+2j) (complex)"),
    (None, "x: must be a number, got None (NoneType)"),
    ([0.5, True, 0.5], "x[1]: must be a number, got True (bool)"),
    ([[0.0, 1.0], [False, 1.0]], "x[1]: must be numbers, got [False, 1.0]"),
    ([1.0, None], "x[1]: must be a number, got None (NoneType)"),
    (np.array([1.0, 2.0], dtype=complex), "x: must be numbers, got complex numbers (array([1.+0.j, 2.+0.j]))"),
    (np.array([True, False]), "x: must be numbers, got booleans (array([ True, False]))"),
    (np.array(["1", "2"]), "x: must be numbers, got strings (array(['1', '2'], dtype='<U1'))"),
    (np.array([1, 2], dtype="datetime64[s]"), "x: must be numbers, got datetimes"),
])
def test_as_float_array_messages(value, message):
    with pytest.raises(go.GraspInputError) as exc:
        as_float_array(value, "x")
    assert str(exc.value).startswith(message)


def test_as_float_array_ragged_and_overflow():
    with pytest.raises(go.GraspInputError, match=r"^x: cannot be read as an array of numbers"):
        as_float_array([[0.0, 1.0], [2.0]], "x")
    with pytest.raises(go.GraspInputError, match=r"^x: "):
        as_float_array([10 ** 400, 1], "x")
    with pytest.raises(go.GraspInputError, match=r"^x: .* too large"):
        as_float(10 ** 400, "x")


def test_as_float_array_accepts_numbers():
    a = np.array([[1.0, 2.0]])
    assert as_float_array(a, "x") is a                      # no copy for float64 input
    for v in ([[1, 2]], ((1.0, 2.0),), np.array([[1, 2]], dtype=np.uint8), np.array([[1.0, 2.0]], dtype=np.float16),
              np.array([[Fraction(1), 2]], dtype=object), [[np.float32(1), np.int64(2)]]):
        out = as_float_array(v, "x")
        assert out.dtype == np.float64 and np.array_equal(out, a)
    assert as_float(3, "x") == 3.0 and type(as_float(np.float32(0.5), "x")) is float
    with pytest.raises(go.GraspInputError, match=r"^x: must be a number, got \[0.5\]"):
        as_float([0.5], "x")


# --------------------------------------------------------------------------- regressions
def test_grasp_does_not_freeze_or_alias_the_callers_arrays():
    pts, nrm = P3.copy(), N3.copy()
    g = go.Grasp.from_arrays(pts, nrm)
    assert pts.flags.writeable and nrm.flags.writeable   # used to become read-only
    pts[0, 0] = 7.0
    assert g.points[0, 0] == 1.0
    c, A = W.copy(), np.eye(6)
    e = go.quality.TaskEllipsoid(c, A)
    assert c.flags.writeable and A.flags.writeable and not e.center.flags.writeable
    A[0, 0] = 5.0
    assert e.matrix[0, 0] == 1.0


def test_unit_normals_are_kept_bit_for_bit():
    """Rebuilding a grasp from its own arrays reproduces it (renormalising used to move a third of them by 1 ulp)."""
    rng = np.random.default_rng(0)
    nrm = rng.normal(size=(200, 3))
    g = go.Grasp.from_arrays(rng.normal(size=(200, 3)), nrm)
    np.testing.assert_allclose(np.linalg.norm(g.normals, axis=1), 1.0, rtol=0, atol=1e-15)
    again = go.Grasp.from_arrays(g.points, g.normals)
    assert np.array_equal(again.normals, g.normals)
    assert np.array_equal(g.with_mu(0.3).normals, g.normals)
    h = go.Grasp(g.contacts[:5])
    assert np.array_equal(h.normals, g.normals[:5])


@pytest.mark.parametrize("fn", ["synthesize_antipodal", "synthesize_multifinger"])
@pytest.mark.parametrize("kwargs, field", [({"mu": "high"}, "mu"), ({"mu": 1 + 2j}, "mu"), ({"mu": True}, "mu"),
                                           ({"top_k": 2.0}, "top_k"), ({"top_k": "3"}, "top_k")])
def test_synthesis_arguments_are_real_numbers(fn, kwargs, field):
    """Checked before any work (and before python-fcl is needed)."""
    from graspopt.mesh import primitive

    with pytest.raises(go.GraspInputError, match=rf"^{field}: "):
        getattr(go, fn)(primitive("box"), **kwargs)
