"""Per-grasp time of the compiled minimum-friction search (``graspopt.batch._mf_kernel.search``), for A/B runs.

Run from a source tree with ``PYTHONPATH=. python benchmarks/bench_mf_search_ab.py SEED``; alternate two trees
round by round to compare them under the same machine load.  For each class (200 random grasps: contacts on
a 5 cm sphere, normals radial plus Gaussian noise 0.4, soft fingers with torsion 5 mm) the whole batch is
searched on one thread (``launch(1)``) ``--reps`` times; prints, per class, the best and the median time per
grasp in microseconds.
"""

from __future__ import annotations

import sys
import time

import numpy as np

from graspopt.batch import _frames, _mf_kernel
from graspopt.batch._launch import launch

CLASSES = [("point", 3), ("point", 4), ("soft", 2), ("soft", 3)]
N = 200


def main(seed: int, reps: int = 15) -> None:
    rng = np.random.default_rng(seed)
    out = []
    for model, m in CLASSES:
        P = rng.normal(size=(N, m, 3))
        P *= 0.05 / np.linalg.norm(P, axis=2, keepdims=True)
        b = _frames.prepare(P, P / 0.05 + 0.4 * rng.normal(size=P.shape), 1.0, model,
                            0.005 if model == "soft" else None)
        gamma = np.ascontiguousarray(np.ldexp(b.torsion, -b.exponent[:, None]))
        local = np.ascontiguousarray(np.ldexp(b.points - b.centre[:, None, :], -b.exponent[:, None, None]))
        args = (np.ascontiguousarray(b.basis), gamma, local, np.ascontiguousarray(b.frames), m, b.d, 1e-6, 12)
        times = []
        with launch(1):
            _mf_kernel.search(*args)
            for _ in range(reps):
                t = time.perf_counter()
                _mf_kernel.search(*args)
                times.append((time.perf_counter() - t) / N * 1e6)
        out.append(f"{model}{m} {min(times):.2f} {np.median(times):.2f}")
    print(" | ".join(out))


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 0)
