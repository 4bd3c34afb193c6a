"""The local search of :func:`graspopt.synthesize_multifinger` (phase 2 of
:mod:`graspopt.synthesis.multifinger`): all starts move in lockstep along their margin gradients, each
move projected onto the mesh and accepted by the Metropolis rule, and the feasibility tests the
sampling phase shares (spacing bounds, clearance from sharp edges)."""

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
        for k in range(len(cur_p)):   # one exact evaluation per feasible move
            if not feasible[k]:
                step[k] *= 0.5
                continue
            v, g = ev(new_p[k], new_n[k])
            if _accept(rng, v, cur_v[k], temp):
                cur_p[k], cur_n[k], cur_v[k], cur_g[k] = new_p[k], new_n[k], v, g
                step[k] = min(step[k] * 1.3, 0.2 * s.size)
                accepted += 1
                archive.add(new_p[k], new_n[k], v)
            else:
                step[k] *= 0.5
        if bar is not None:
            bar.update(1)
    return accepted
