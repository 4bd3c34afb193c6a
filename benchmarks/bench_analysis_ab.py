"""Same-process A/B of two graspopt source trees, interleaved call by call on the same grasps.

Usage: python benchmarks/bench_analysis_ab.py OLD_TREE NEW_TREE (random 3-point-contact grasps, mu 0.8,
a fresh Grasp per call; per-grasp medians, then the median over grasps and of the per-grasp ratio).
"""
import sys, time, numpy as np
def load(path):
    for k in [k for k in sys.modules if k == "graspopt" or k.startswith("graspopt.")]:
        del sys.modules[k]
    sys.path.insert(0, path)
    import graspopt
    sys.path.remove(path)
    mods = {k: v for k, v in sys.modules.items() if k == "graspopt" or k.startswith("graspopt.")}
    return graspopt, mods
A, ma = load(sys.argv[1])
B, mb = load(sys.argv[2])
assert A.__file__.startswith(sys.argv[1]) and B.__file__.startswith(sys.argv[2])
rng = np.random.default_rng(1)
arrs = []
while len(arrs) < 40:
    p = rng.normal(size=(3, 3)); p /= np.linalg.norm(p, axis=1, keepdims=True); p *= 0.05
    arrs.append((p, p / 0.05 + 0.3 * rng.normal(size=(3, 3))))
w = np.array([0, 0, -1.0, 0.01, 0, 0])
def bench(name, call, reps):
    ra, rb = [], []
    for p, n in arrs:
        ta, tb = [], []
        for r in range(reps + 1):
            for go, ts, mods in ((A, ta, ma), (B, tb, mb)):
                sys.modules.update(mods)
                g = go.Grasp.from_arrays(p, n, mu=0.8)
                t = time.perf_counter(); call(go, g); dt = time.perf_counter() - t
                if r: ts.append(dt)
        ra.append(np.median(ta)); rb.append(np.median(tb))
    ra, rb = np.array(ra), np.array(rb)
    print(f"{name}: old {np.median(ra)*1e6:.0f} us, new {np.median(rb)*1e6:.0f} us, "
          f"median per-grasp ratio {np.median(rb / ra):.3f}")
bench("min_friction", lambda go, g: go.min_friction(g), 5)
bench("min_friction(wrench)", lambda go, g: go.min_friction(g, wrench=w), 3)
bench("distribute_forces", lambda go, g: go.distribute_forces(g, w), 9)
bench("wrench_resistance", lambda go, g: go.wrench_resistance(g, w), 9)
bench("force_closure", lambda go, g: go.force_closure(g), 9)
