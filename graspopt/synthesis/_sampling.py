"""The sampling phase of :func:`graspopt.synthesize_multifinger` (phase 1 of
:mod:`graspopt.synthesis.multifinger`): the surface pool off the sharp edges, the fingertip sets
drawn from it under the spacing bounds, and their exact scores (one batch call where batched)."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from ..mesh import ObjectMesh
from ._local_search import _off_edges, _pairwise_ok
from .edges import SharpEdges

if TYPE_CHECKING:
    from .multifinger import _Archive, _Evaluator, _Settings

F = NDArray[np.float64]


def candidates(s: "_Settings", obj: ObjectMesh, edges: SharpEdges, rng: np.random.Generator,
               stats: dict[str, Any]) -> tuple[F, F, NDArray[np.int64]]:
    """Phase 1a: the surface pool (points off the sharp edges) and the fingertip sets drawn from it."""
    m = s.n_fingers
    budget = s.n_candidates + s.n_starts * s.n_iters  # same evaluation budget with or without local search
    pool_p, pool_n, _ = obj.sample_surface(max(400, 40 * m), seed=s.seed)
    off = _off_edges(s, edges, pool_p)
    stats["rejected"]["edge"] = int((~off).sum())
    pool_p, pool_n = pool_p[off], pool_n[off]
    if len(pool_p) < m:
        return pool_p, pool_n, np.zeros((0, m), dtype=np.int64)
    draws = rng.integers(0, len(pool_p), size=(8 * budget, m))
    ok = _pairwise_ok(pool_p[draws], s.min_spacing, s.max_span)
    srt = np.sort(draws, axis=1)
    ok &= (srt[:, 1:] != srt[:, :-1]).all(axis=1)           # m distinct surface points
    want = budget if not s.local_search else s.n_candidates
    stats["candidates"] = int(min(len(draws), np.searchsorted(np.cumsum(ok), want) + 1))
    stats["rejected"]["spacing"] = stats["candidates"] - int(min(ok.sum(), want))
    return pool_p, pool_n, draws[ok][:want]


def sample(ev: "_Evaluator", pool_p: F, pool_n: F, draws: NDArray[np.int64], bar: Any,
           archive: "_Archive") -> tuple[F, list[F | None]]:
    """Phase 1b: one exact evaluation per drawn set (values; margin gradients where computed).

    With the margin objective and the ``batch`` extra installed, every set's margin comes from one
    call of :func:`graspopt.batch.force_closure` (each row certified as there); the gradients are then
    computed later, only for the sets the local search starts from
    (:func:`graspopt.synthesis._local_search.start_gradients`).
    """
    vals = ev.batch_margins(pool_p[draws], pool_n[draws]) if len(draws) else None
    grads: list[F | None] = [None] * len(draws)
    if vals is not None:
        for k, d in enumerate(draws):
            archive.add(pool_p[d], pool_n[d], vals[k])
        if bar is not None:
            bar.update(len(draws))
        return vals, grads
    vals = np.empty(len(draws))
    for k, d in enumerate(draws):  # one exact SOCP per candidate set
        vals[k], grads[k] = ev(pool_p[d], pool_n[d])
        archive.add(pool_p[d], pool_n[d], vals[k])
        if bar is not None:
            bar.update(1)
    return vals, grads
