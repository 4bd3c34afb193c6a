"""Per-call medians of ``graspopt.force_closure`` on random 3-point-contact grasps (for A/B runs).

Run from a source tree with ``PYTHONPATH=. python benchmarks/bench_force_closure_ab.py SEED``; alternate two
trees round by round to compare them under the same machine load.  Prints two medians in microseconds:
2000 freshly built grasps (no cached layouts), and one grasp called 2000 times (every cache warm).
Friction coefficients are uniform in [0.2, 1], normals radial plus Gaussian noise 0.4.
"""

from __future__ import annotations

import sys
import time

import numpy as np

import graspopt as go


def main(seed: int) -> None:
    rng = np.random.default_rng(seed)
    data = []
    for _ in range(2000):
        pts = rng.normal(size=(3, 3))
        pts /= np.linalg.norm(pts, axis=1, keepdims=True)
        data.append((pts, pts + 0.4 * rng.normal(size=(3, 3)), rng.uniform(0.2, 1.0, 3)))
    for p, n, mu in data[:100]:   # warm up imports and shared caches
        go.force_closure(go.Grasp.from_arrays(p, n, mu=mu))
    grasps = [go.Grasp.from_arrays(p, n, mu=mu) for p, n, mu in data]
    fresh = []
    for g in grasps:
        t = time.perf_counter()
        go.force_closure(g)
        fresh.append(time.perf_counter() - t)
    same = []
    for _ in range(2000):
        t = time.perf_counter()
        go.force_closure(grasps[7])
        same.append(time.perf_counter() - t)
    print(f"{np.median(fresh) * 1e6:.1f} {np.median(same) * 1e6:.1f}")


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 0)
