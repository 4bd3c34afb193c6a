"""Thread safety: analyses called from a thread pool give bit-for-bit the answers of serial calls.

Solver objects are updated in place before each solve, so they are cached per thread; shared caches
take a lock.  These tests fail on a single shared solver cache ("RuntimeError: Already borrowed" from
Clarabel, or answers of another thread's program).
"""

from __future__ import annotations

import threading
from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pytest

import graspopt as go
from graspopt import _blas, _caches

THREADS = 4


def _grasps(seed: int, count: int, models=("point",)) -> list:
    rng = np.random.default_rng(seed)
    out = []
    for i in range(count):
        m = int(rng.integers(2, 6))
        n = rng.normal(size=(m, 3))
        n /= np.linalg.norm(n, axis=1, keepdims=True)
        p = 0.05 * n + 0.01 * rng.normal(size=(m, 3))
        model = models[i % len(models)]
        out.append(go.Grasp.from_arrays(p, n, mu=rng.uniform(0.2, 1.0), model=model, torsion=0.004))
    return out


def _run(fn, items, threads: int) -> list:
    """Results in input order; exceptions are returned, not raised, so that all are counted."""
    def one(x):
        try:
            return fn(x)
        except Exception as exc:  # noqa: BLE001 - counted below
            return exc
    if threads == 1:
        return [one(x) for x in items]
    with ThreadPoolExecutor(threads) as ex:
        return list(ex.map(one, items))


def _same(a, b) -> bool:
    if isinstance(a, Exception) or isinstance(b, Exception):
        return False
    return all(np.array_equal(np.asarray(x, dtype=float), np.asarray(y, dtype=float), equal_nan=True)
               for x, y in zip(a, b))


def _check(fn, items):
    serial = _run(fn, items, 1)
    assert not any(isinstance(r, Exception) for r in serial)
    parallel = _run(fn, items, THREADS)
    errors = [r for r in parallel if isinstance(r, Exception)]
    assert not errors, f"{len(errors)} of {len(items)} threaded calls raised, e.g. {errors[0]!r}"
    bad = [i for i, (a, b) in enumerate(zip(serial, parallel)) if not _same(a, b)]
    assert not bad, f"{len(bad)} of {len(items)} threaded answers differ from serial ones (first: #{bad[0]})"


def test_force_closure_ten_thousand_calls_from_four_threads():
    grasps = _grasps(0, 500, models=("point", "soft"))
    items = grasps * 20   # 10^4 calls; the same grasp objects are analysed in several threads at once

    def fn(g):
        r = go.force_closure(g)
        return (r.is_force_closure, r.margin, r.forces if r.forces is not None else r.certificate)
    _check(fn, items)


def test_every_analysis_from_four_threads():
    grasps = _grasps(1, 120, models=("point", "soft", "frictionless"))
    w = np.array([0.0, 0.0, -1.962, 0.0, 0.0, 0.0])

    def fn(g):
        fc = go.force_closure(g)
        mf = go.min_friction(g)
        d = go.distribute_forces(g, w, objective="min_max_normal", max_normal_force=50.0)
        r = go.wrench_resistance(g, [0, 0, -1, 0, 0, 0])
        inner = go.force_closure(g, cones=("inner", 8))
        return (fc.margin, mf.mu, mf.lower, d.feasible, d.forces if d.feasible else d.certificate,
                r.value, inner.margin)
    _check(fn, grasps)


def test_quality_and_planar_from_four_threads():
    grasps = [g for g in _grasps(2, 80) if g.m >= 3][:40]

    def fn(g):
        return (go.quality.epsilon(g, rtol=1e-2).value, go.quality.isotropy(g).value,
                go.quality.min_singular_value(g).value)
    _check(fn, grasps)
    rng = np.random.default_rng(3)
    planar = []
    for _ in range(60):
        ang = rng.uniform(0, 2 * np.pi, 3)
        n = np.stack([np.cos(ang), np.sin(ang)], axis=1)
        planar.append(go.planar.grasp(0.05 * n, n, mu=0.4))
    _check(lambda g: (go.planar.force_closure(g).margin,), planar)


@pytest.mark.parametrize("backend", [b for b in go.available_backends(conic_only=True) if b != "clarabel"
                                     and not b.startswith("cvxpy:")])
def test_other_direct_backends_from_four_threads(backend):
    grasps = _grasps(4, 60)
    _check(lambda g: (go.force_closure(g, backend=backend).margin,), grasps)


def test_solver_caches_are_per_thread_and_cleared_everywhere():
    g = _grasps(5, 1)[0]
    go.force_closure(g, backend="clarabel")
    assert _caches.cache_info()["clarabel solvers"][0] >= 1
    seen = []

    def other():
        seen.append(_caches.cache_info()["clarabel solvers"][0])   # a fresh thread starts empty
        go.force_closure(g, backend="clarabel")
        seen.append(_caches.cache_info()["clarabel solvers"][0])
    t = threading.Thread(target=other)
    t.start()
    t.join()
    assert seen[0] == 0 and seen[1] >= 1
    go.clear_caches()
    info = go.cache_info()
    assert info["clarabel solvers"][0] == 0 and info["layout structures"][0] == 0
    assert all(size <= bound for size, bound in info.values())
    assert go.force_closure(g).margin == pytest.approx(go.force_closure(g).margin, abs=0)


def test_bounded_cache_evicts_least_recently_used():
    c = _caches.BoundedCache("test: lru order", 2)
    c.put("a", 1)
    c.put("b", 2)
    assert c.get("a") == 1          # "a" is now the most recent
    c.put("c", 3)
    assert c.get("b") is None and c.get("a") == 1 and c.get("c") == 3 and len(c) == 2
    assert c.put("a", 99) == 1       # shared caches keep the first value stored
    with pytest.raises(ValueError, match="maxsize"):
        _caches.BoundedCache("test: bad", 0)


def test_blas_pinning_is_reference_counted_and_restored():
    before = _blas.blas_threads()
    if not before:
        pytest.skip("no BLAS library with a thread control found")
    barrier = threading.Barrier(3)
    inside = []

    def work():
        with _blas.single_threaded():
            barrier.wait()          # all three threads inside at once
            inside.append(_blas.blas_threads())
            barrier.wait()
    ts = [threading.Thread(target=work) for _ in range(3)]
    for t in ts:
        t.start()
    for t in ts:
        t.join()
    assert all(v == [1] * len(before) for v in inside)
    assert _blas.blas_threads() == before


def test_large_grasps_run_with_one_blas_thread(monkeypatch):
    seen = []
    real = _blas.single_threaded

    def spy(active=True):
        seen.append(active)
        return real(active)
    monkeypatch.setattr(_blas, "single_threaded", spy)
    small = _grasps(6, 1)[0]
    go.force_closure(small)
    assert seen == []                    # three contacts: no switch at all
    rng = np.random.default_rng(7)
    n = rng.normal(size=(40, 3))
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    big = go.Grasp.from_arrays(0.05 * n, n, mu=0.5)
    assert go.force_closure(big).is_force_closure
    assert seen == [True]
