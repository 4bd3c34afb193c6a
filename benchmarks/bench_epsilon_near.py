"""Exact epsilon (rtol 1e-3) on the 3-finger ring at 120 degrees and on copies with the contact angles
perturbed by Gaussian noise (no exact symmetry left beyond a few): fastest of 3 calls after a warm-up.

    PYTHONPATH=. python benchmarks/bench_epsilon_near.py
"""
import numpy as np, time, graspopt as go
def ring(m, eps, mu=0.5, a=0.05, seed=0):
    rng=np.random.default_rng(seed)
    ang=2*np.pi*np.arange(m)/m + eps*rng.normal(size=m)
    n=np.stack([np.cos(ang),np.sin(ang),np.zeros(m)],1)
    return go.Grasp.from_arrays(a*n,n,mu=mu)
for eps in (0.0, 1e-9, 1e-6, 1e-3, 1e-2):
    g=ring(3,eps); go.quality.epsilon(g, rtol=1e-3)
    ts=[]
    for _ in range(3):
        t=time.perf_counter(); q=go.quality.epsilon(g, rtol=1e-3); ts.append(time.perf_counter()-t)
    print(f"3-ring perturbed {eps:g} rad: {min(ts):.3f} s, facets {q.facets:,}, [{q.lower:.6f}, {q.upper:.6f}]", flush=True)
