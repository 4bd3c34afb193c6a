"""The local search of :func:`graspopt.synthesize_multifinger` (phase 2 of
:mod:`graspopt.synthesis.multifinger`): all starts move in lockstep along their margin gradients, each
move projected onto the mesh and accepted by the Metropolis rule, and the feasibility tests the
sampling phase shares (spacing bounds, clearance from sharp edges).

A batched evaluator scores every iteration's moves, with their gradients, in one batch call
(:mod:`graspopt.synthesis._batch_search`); otherwise each move is one exact program with its dual
gradient.  The random draws do not depend on the path, so both follow the same rules."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from ..mesh import ObjectMesh
from .edges import SharpEdges

if TYPE_CHECKING:
    from .multifinger import _Archive, _Evaluator, _Settings

F = NDArray[np.float64]


def _pairwise_ok(points: F, min_spacing: float, max_span: float) -> NDArray[np.bool_]:
    """(k,) whether every pair of contacts in each set (k, m, 3) is within [min_spacing, max_span]."""
    d = np.linalg.norm(points[:, :, None, :] - points[:, None, :, :], axis=3)
    iu = np.triu_indices(points.shape[1], 1)
    pair = d[:, iu[0], iu[1]]
    ok: NDArray[np.bool_] = (pair.min(axis=1) >= min_spacing) & (pair.max(axis=1) <= max_span)
    return ok


def _off_edges(s: "_Settings", edges: SharpEdges, points: F) -> NDArray[np.bool_]:
    """(...,) for points (..., 3): at least ``edge_clearance`` from every sharp edge."""
    if s.edge_clearance <= 0:
        return np.ones(points.shape[:-1], dtype=bool)
    ok: NDArray[np.bool_] = (edges.distance(points.reshape(-1, 3)) >= s.edge_clearance).reshape(points.shape[:-1])
    return ok


def _moves(rng: np.random.Generator, cur_p: F, cur_n: F, cur_g: list[F | None], step: F) -> F:
    """Tangential moves along the margin gradients with a jitter, the largest of each set of length ``step``."""
    move = np.empty_like(cur_p)
    for s in range(len(cur_p)):  # per start: one gradient (already computed) -> one move
        g = cur_g[s]
        if g is None or not np.all(np.isfinite(g)):
            g = rng.normal(size=cur_p[s].shape)
        gt = g - (g * cur_n[s]).sum(axis=1, keepdims=True) * cur_n[s]
        scale = np.linalg.norm(gt, axis=1).max()
        jitter = 0.3 * rng.normal(size=gt.shape) * (scale if scale > 0 else 1.0)
        gt = gt + jitter - (jitter * cur_n[s]).sum(axis=1, keepdims=True) * cur_n[s]
        move[s] = step[s] * gt / max(np.linalg.norm(gt, axis=1).max(), 1e-300)
    return move


def _accept(rng: np.random.Generator, v: float, cur: float, temp: float) -> bool:
    """Improvement, or the Metropolis test while the temperature is positive; an unusable set never."""
    if not np.isfinite(v):
        return False
    if not np.isfinite(cur) or v > cur:
        return True
    return temp > 0 and rng.uniform() < np.exp((v - cur) / temp)


def _scores(ev: "_Evaluator", new_p: F, new_n: F, feasible: NDArray[np.bool_], cur_v: F
            ) -> tuple[F, list[F | None]]:
    """Values and margin gradients of the feasible moves (``-inf``, None elsewhere): every move in one
    batch call where the evaluator is batched (:mod:`graspopt.synthesis._batch_search`), else one
    exact evaluation per move."""
    vals = np.full(len(new_p), -np.inf)
    grads: list[F | None] = [None] * len(new_p)
    rows = np.flatnonzero(feasible)
    scored = ev.batch_moves(new_p[rows], new_n[rows], cur_v[rows]) if ev.batched and len(rows) else None
    if scored is not None:
        vals[rows] = scored[0]
        for k, g in zip(rows, scored[1]):
            grads[k] = g
        return vals, grads
    for k in rows:
        vals[k], grads[k] = ev(new_p[k], new_n[k])
    return vals, grads


def fill_gradients(ev: "_Evaluator", P: F, N: F, vals: F, grads: list[F | None], rows: NDArray[np.int64]) -> None:
    """Batched evaluator: the missing margin gradients of the sets ``rows`` with a finite value (those
    not force closure, see :mod:`graspopt.synthesis._batch_search`), in place, in one batch call."""
    need = np.array([k for k in rows if grads[k] is None and np.isfinite(vals[k])], dtype=np.int64)
    more = ev.batch_gradients(P[need], N[need]) if len(need) else None
    for k, g in zip(need, more or ()):
        grads[k] = g


def start_gradients(ev: "_Evaluator", P: F, N: F, values: F, grads: list[F | None]) -> list[F | None]:
    """The margin gradients of the local search's starting sets (computed where the sampling skipped
    them: in batch calls where batched); a set whose evaluation fails keeps its sampled value and no
    gradient."""
    todo = np.array([k for k, g in enumerate(grads) if g is None], dtype=np.int64)
    scored = ev.batch_moves(P[todo], N[todo], values[todo]) if len(todo) else None
    out = list(grads)
    if scored is not None:
        vals = np.full(len(P), -np.inf)
        vals[todo] = scored[0]
        for k, g in zip(todo, scored[1]):
            out[k] = g
        fill_gradients(ev, P, N, vals, out, todo)
        return out
    for k in todo:
        _, out[k] = ev(P[k], N[k])
    return out


def _local_search(s: "_Settings", obj: ObjectMesh, edges: SharpEdges, ev: "_Evaluator", rng: np.random.Generator,
                  start: tuple[F, F, F, list[F | None]], archive: "_Archive", bar: Any, temp0: float) -> int:
    """Phase 2: the lockstep local search from the ``start`` sets; returns the accepted moves."""
    cur_p, cur_n, cur_v, cur_g = start
    step = np.full(len(cur_p), 0.05 * s.size)
    accepted = 0
    for it in range(s.n_iters):
        temp = temp0 * (1.0 - it / max(1, s.n_iters))
        move = _moves(rng, cur_p, cur_n, cur_g, step)
        new_p, new_n, _, _ = obj.project((cur_p + move).reshape(-1, 3))   # one vectorised projection
        new_p, new_n = new_p.reshape(cur_p.shape), new_n.reshape(cur_n.shape)
        # a fingertip that would land near a sharp edge stays where it is (the others still move)
        stay = ~_off_edges(s, edges, new_p)
        new_p[stay], new_n[stay] = cur_p[stay], cur_n[stay]
        feasible = _pairwise_ok(new_p, s.min_spacing, s.max_span) & ~stay.all(axis=1)
        vals, grads = _scores(ev, new_p, new_n, feasible, cur_v)
        moved = []
        for k in range(len(cur_p)):   # the scoring draws no random numbers: the same stream either way
            if feasible[k] and _accept(rng, vals[k], cur_v[k], temp):
                cur_p[k], cur_n[k], cur_v[k], cur_g[k] = new_p[k], new_n[k], vals[k], grads[k]
                step[k] = min(step[k] * 1.3, 0.2 * s.size)
                moved.append(k)
                archive.add(new_p[k], new_n[k], vals[k])
            else:
                step[k] *= 0.5
        accepted += len(moved)
        if ev.batched:
            fill_gradients(ev, cur_p, cur_n, cur_v, cur_g, np.array(moved, dtype=np.int64))
        if bar is not None:
            bar.update(1)
    return accepted
