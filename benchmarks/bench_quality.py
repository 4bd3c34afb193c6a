"""Timing of the Ferrari--Canny epsilon: exact cones (certified to rtol) versus the classic k = 8 pyramid hull.

Random grasps of m = 3 and 4 point contacts on a 5 cm sphere (normals
perturbed by 0.25, mu = 0.5, torques about the centroid, default torque
scale), the same generator as ``bench_core.py``; only force-closure grasps
are timed for epsilon (the others return after the force-closure check,
timed separately).  In the same run and on the same grasps:

* ``exact``: ``graspopt.quality.epsilon(g)`` -- L1, exact cones, certified
  ``upper - lower <= 1e-3 upper`` (force-closure check included);
* ``k=8 hull``: ``epsilon(g, cones=("inner", 8), method="hull")`` -- qhull
  of all 8 m primitive wrenches, the classic computation (same
  force-closure check, with the pyramids);
* how far the classic value is from the exact one.

With ``--rings``: symmetric grasps (m = 3, 5, 6 point contacts evenly on a
circle, normals radial, mu = 0.5; many equally weak directions), exact L1
epsilon at rtol 1e-3 with the regional lower bound (the default) and with
one hull of all points throughout (``_epa.REGIONAL_POINTS`` set out of
reach), in the same run.

Prints a Markdown table and writes it to ``benchmarks/results/bench_quality.md``.

    PYTHONPATH=. python benchmarks/bench_quality.py              # 250 force-closure grasps per case
    PYTHONPATH=. python benchmarks/bench_quality.py --n 50 --extra --rings
"""

from __future__ import annotations

import argparse
import os
import platform
import time
from pathlib import Path

import numpy as np

import graspopt as go


def random_grasps(m: int, n_fc: int, seed: int, model: str = "point"):
    """``n_fc`` force-closure grasps and the non-force-closure ones drawn on the way."""
    rng = np.random.default_rng(seed)
    fc, other = [], []
    while len(fc) < n_fc:
        p = rng.normal(size=(m, 3))
        p /= np.linalg.norm(p, axis=1, keepdims=True)
        nrm = p + 0.25 * rng.normal(size=(m, 3))
        g = go.Grasp.from_arrays(0.05 * p, nrm, mu=0.5, model=model, torsion=0.005)
        (fc if go.force_closure(g).is_force_closure else other).append(g)
    return fc, other


def timed(fn, grasps, repeat: int = 1):
    """Results, per-grasp wall and CPU times in ms (each the fastest of ``repeat`` calls: the machine may
    be shared, and CPU time does not count the time other jobs hold the core)."""
    out, wall, cpu = [], [], []
    for g in grasps:
        bw = bc = np.inf
        for _ in range(repeat):
            t0, c0 = time.perf_counter(), time.process_time()
            r = fn(g)
            bw, bc = min(bw, time.perf_counter() - t0), min(bc, time.process_time() - c0)
        out.append(r)
        wall.append(bw)
        cpu.append(bc)
    return out, np.array(wall) * 1e3, np.array(cpu) * 1e3


def ring(m: int, mu: float = 0.5, a: float = 0.05):
    """m point contacts evenly on a circle of radius a, normals radial."""
    ang = 2 * np.pi * np.arange(m) / m
    n = np.stack([np.cos(ang), np.sin(ang), np.zeros(m)], axis=1)
    return go.Grasp.from_arrays(a * n, n, mu=mu)


def ring_rows(rtol: float, repeat: int) -> list[str]:
    """Markdown rows: ring grasps, regional bound versus one hull of all points (same run)."""
    from graspopt.quality import _epa

    lines = ["", f"Symmetric rings (exact L1, rtol = {rtol:g}; fastest of {repeat} calls, wall / CPU time):", "",
             "| grasp | regional: wall / CPU [s] | hulls / facets / points | single hull: wall / CPU [s] "
             "| hulls / facets / points | regional bracket | single-hull bracket |",
             "|---|---|---|---|---|---|---|"]
    default = _epa.REGIONAL_POINTS
    for m in (3, 5, 6):
        g = ring(m)
        res = {}
        for name, limit in (("regional", default), ("single", 10**9)):
            _epa.REGIONAL_POINTS = limit
            try:
                (q,), wall, cpu = timed(lambda g: go.quality.epsilon(g, rtol=rtol), [g], repeat)
            finally:
                _epa.REGIONAL_POINTS = default
            res[name] = (q, wall[0] / 1e3, cpu[0] / 1e3)
        cells = []
        for name in ("regional", "single"):
            q, w, c = res[name]
            cells.append(f"{w:.3f} / {c:.3f} | {q.hull_builds} / {q.facets:,} / {q.points}")
        brackets = [f"[{res[k][0].lower:.6f}, {res[k][0].upper:.6f}]" for k in ("regional", "single")]
        lines.append(f"| {m} fingers at {360 // m} deg | " + " | ".join(cells) + " | " + " | ".join(brackets) + " |")
        print(lines[-1])
    return lines


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--n", type=int, default=250, help="force-closure grasps per case (default 250)")
    ap.add_argument("--rtol", type=float, default=1e-3)
    ap.add_argument("--repeat", type=int, default=3, help="calls per grasp, the fastest counts (default 3)")
    ap.add_argument("--extra", action="store_true", help="also m = 5, two soft fingers and L-infinity (m = 3)")
    ap.add_argument("--rings", action="store_true", help="also the symmetric ring grasps (m = 3, 5, 6)")
    ap.add_argument("--out", default=str(Path(__file__).parent / "results" / "bench_quality.md"))
    args = ap.parse_args()

    cases = [("L1", 3, "point"), ("L1", 4, "point")]
    if args.extra:
        cases += [("L1", 5, "point"), ("L1", 2, "soft"), ("Linf", 3, "point")]
    rows = []
    for norm, m, model in cases:
        n = args.n if (norm == "L1" and model == "point" and m <= 4) else max(20, args.n // 5)
        fc, other = random_grasps(m, n, seed=100 + m, model=model)
        exact = lambda g: go.quality.epsilon(g, norm=norm, rtol=args.rtol)  # noqa: E731
        classic = lambda g: go.quality.epsilon(g, norm=norm, cones=("inner", 8),  # noqa: E731
                                               method="hull" if norm == "L1" else "auto")
        for g in fc[:5]:  # warm caches (solver objects, sparsity patterns)
            exact(g)
            classic(g)
        q, t_exact, _ = timed(exact, fc, args.repeat)
        q8, t_k8, _ = timed(classic, fc, args.repeat)
        t_nfc = timed(exact, other[:n], args.repeat)[1] if other else np.array([np.nan])
        gap = np.array([(r.upper - r.lower) / r.upper for r in q])
        conv = sum(r.converged for r in q)
        pos = [(a, b) for a, b in zip(q, q8) if b.value > 0]
        rel = np.array([(a.value - b.value) / a.value for a, b in pos]) if pos else np.array([np.nan])
        rows.append(dict(case=f"{norm}, m={m} {model}", n=len(fc), exact_med=np.median(t_exact),
                         exact_p90=np.percentile(t_exact, 90), exact_max=t_exact.max(),
                         k8_med=np.median(t_k8), k8_p90=np.percentile(t_k8, 90), nfc_med=np.median(t_nfc),
                         conv=conv, gap_max=gap.max(), builds=np.median([r.iterations for r in q]),
                         points=np.median([r.points for r in q]), socp=np.median([r.socp_solves for r in q]),
                         k8_zero=sum(b.value == 0 for b in q8), rel_med=np.median(rel), rel_max=np.max(rel)))
        r = rows[-1]
        print(f"{r['case']}: exact median {r['exact_med']:.2f} ms, k=8 hull median {r['k8_med']:.2f} ms")

    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    lines = [
        f"Ferrari--Canny epsilon, exact cones certified to rtol = {args.rtol:g} versus the classic k = 8 "
        "inscribed-pyramid hull; random grasps on a 5 cm sphere (mu = 0.5, torques about the centroid, "
        "default torque scale), force-closure grasps only, times per call including the force-closure check "
        f"(fastest of {args.repeat} calls per grasp, then the median over grasps).",
        f"Machine: {os.cpu_count()} cores, {platform.processor() or platform.machine()}, Python "
        f"{platform.python_version()}; 1-min load average at the end of the run {load:.2f} "
        "(other jobs on the machine inflate the times).",
        "",
        "| case | grasps | exact: median [ms] | exact: p90 / max [ms] | k=8 hull: median [ms] | k=8 hull: p90 [ms] "
        "| certified (gap <= rtol) | hull builds / points / SOCPs (median) | k=8 below exact: median / max "
        "| k=8 says 0 | not FC: median [ms] |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        lines.append(
            f"| {r['case']} | {r['n']} | **{r['exact_med']:.2f}** | {r['exact_p90']:.1f} / {r['exact_max']:.0f} "
            f"| {r['k8_med']:.2f} | {r['k8_p90']:.1f} "
            f"| {r['conv']}/{r['n']} (max gap {r['gap_max']:.1e}) "
            f"| {r['builds']:.0f} / {r['points']:.0f} / {r['socp']:.0f} "
            f"| {100 * r['rel_med']:.1f}% / {100 * r['rel_max']:.1f}% | {r['k8_zero']} | {r['nfc_med']:.2f} |")
    if args.rings:
        lines += ring_rows(args.rtol, args.repeat)
    lines += ["", "Command: `PYTHONPATH=. python benchmarks/bench_quality.py" + (" --extra" if args.extra else "")
              + (" --rings" if args.rings else "")
              + (f" --n {args.n}" if args.n != 250 else "") + (f" --repeat {args.repeat}" if args.repeat != 3 else "")
              + "`"]
    text = "\n".join(lines) + "\n"
    print()
    print(text)
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    Path(args.out).write_text(text)
    print(f"written to {args.out}")


if __name__ == "__main__":
    main()
