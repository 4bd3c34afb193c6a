"""The ``cones=`` argument's bounds, and the per-grasp caches (layouts, frames) under threads."""

from __future__ import annotations

import threading

import numpy as np
import pytest

import graspopt as go
from graspopt.cones import MAX_PYRAMID_EDGES, build_layout, parse_cones

P3 = np.array([[1.0, 0, 0], [-0.5, 0.8, 0], [-0.5, -0.8, 0]])


@pytest.mark.parametrize("cones", [("inner", 10 ** 5), ("outer", 1e10), ("outer", 10 ** 10), ("inner", 8.0),
                                   ("inner", True), ("outer", np.float64(8)), ("inner", MAX_PYRAMID_EDGES + 1),
                                   ("inner", -4), ("inner", None)])
def test_pyramid_edges_bounded_integers(cones):
    """k must be an integer in [3, 4096]: ("inner", 1e5) took 21 s and ("outer", 1e10) asked for 74 GiB."""
    with pytest.raises(go.GraspInputError, match=r"^cones: "):
        parse_cones(cones)
    g = go.Grasp.from_arrays(P3, -P3, mu=0.5)
    with pytest.raises(go.GraspInputError, match=r"^cones: "):
        go.force_closure(g, cones=cones)


@pytest.mark.parametrize("k", [3, np.int64(8), np.int32(5), MAX_PYRAMID_EDGES])
def test_integer_edges_accepted(k):
    assert parse_cones(("inner", k)) == ("inner", int(k))
    assert type(parse_cones(("outer", k))[1]) is int


def test_largest_pyramid_is_usable():
    g = go.Grasp.from_arrays(P3, -P3, mu=0.5)
    exact = go.force_closure(g).margin
    assert go.force_closure(g, cones=("inner", MAX_PYRAMID_EDGES)).margin == pytest.approx(exact, rel=1e-5)


def test_layout_and_frame_caches_belong_to_the_grasp():
    g = go.Grasp.from_arrays(P3, -P3, mu=0.5)
    assert build_layout(g) is build_layout(g)
    assert g.frames() is g.frames() and not g.frames().flags.writeable
    h = g.with_mu(0.6)
    assert build_layout(h) is not build_layout(g)
    assert g.extent == pytest.approx(1.0)


def test_threads_building_the_same_layout_agree():
    """Many threads racing on a fresh grasp's first layout and frames: every answer equals the serial one."""
    rng = np.random.default_rng(0)
    P = rng.normal(size=(4, 3))
    serial = go.force_closure(go.Grasp.from_arrays(P, P + 0.3, mu=0.7)).margin
    for _ in range(5):
        g = go.Grasp.from_arrays(P, P + 0.3, mu=0.7)
        barrier = threading.Barrier(8)
        out: list[tuple[float, np.ndarray]] = []

        def work() -> None:
            barrier.wait()
            lay = build_layout(g)
            out.append((go.force_closure(g).margin, lay.basis.copy()))

        threads = [threading.Thread(target=work) for _ in range(8)]
        for t in threads:
            t.start()
        for t in threads:
            t.join()
        assert len(out) == 8
        assert all(m == serial for m, _ in out)
        assert all(np.array_equal(b, out[0][1]) for _, b in out)
