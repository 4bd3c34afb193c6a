"""Throughput of graspopt.batch.force_closure against the single-grasp path, in the same run.

Random grasps (contacts on a 5 cm sphere, radial normals plus Gaussian noise 0.4, per-contact mu
uniform in [0.05, 1]; soft fingers with 1 cm torsion length), per class:

* batch, verdicts only (``margin_tol=inf``) and with margins to 1e-7, on all cores numba was given and
  on one thread (``numba.set_num_threads(1)``): median over ``--reps`` calls of N grasps each;
* the single-grasp path, ``graspopt.force_closure`` on ``--single`` of the same grasps (Grasp built
  outside the timing): median per call;
* agreement: verdicts of the batch against the single path on ``--agree`` grasps (outside the
  tolerance band |margin| <= 10 tol), and the share the kernel decided itself.

The first-call compile time is measured in a subprocess with an empty numba cache.

    PYTHONPATH=. python benchmarks/bench_batch.py --n 100000 --agree 2000

The markdown table goes to ``benchmarks/results/bench_batch.md``.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
CLASSES = [("point", 3, None), ("point", 4, None), ("soft", 3, 0.01), ("point", 6, None), ("frictionless", 7, None)]


def grasps(N: int, m: int, seed: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    p = rng.normal(size=(N, m, 3))
    p *= 0.05 / np.linalg.norm(p, axis=2, keepdims=True)
    return p, p / 0.05 + 0.4 * rng.normal(size=(N, m, 3)), rng.uniform(0.05, 1.0, size=(N, m))


def timed(fn, reps: int, cpu: bool = False) -> float:
    """Median seconds per call: wall clock, or with ``cpu`` this process's CPU time (all its threads)."""
    clock = time.process_time if cpu else time.perf_counter
    ts = []
    for _ in range(reps):
        t = clock()
        fn()
        ts.append(clock() - t)
    return float(np.median(ts))


def single_call(go, p, n, mu, model, torsion):
    if model == "frictionless":
        return go.Grasp.from_arrays(p, n, mu=0.0)
    return go.Grasp.from_arrays(p, n, mu=mu, model=model, torsion=torsion or 0.0)


def compile_seconds() -> tuple[float, float]:
    """Seconds of the first call (4 grasps: one thread) and then of the first large one (20,000 grasps:
    the parallel launch) in a fresh process with an empty numba cache (import excluded)."""
    code = ("import time, numpy as np, graspopt.batch as gb\n"
            "p = np.random.default_rng(0).normal(size=(20000, 3, 3))\n"
            "t = time.perf_counter(); gb.force_closure(p[:4], p[:4], 0.5); print(time.perf_counter() - t)\n"
            "t = time.perf_counter(); gb.force_closure(p, p, 0.5); print(time.perf_counter() - t)\n")
    with tempfile.TemporaryDirectory() as tmp:
        env = dict(os.environ, NUMBA_CACHE_DIR=tmp, PYTHONPATH=str(HERE.parent))
        out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True)
    small, large = out.stdout.strip().splitlines()[-2:]
    return float(small), float(large)


def distribution_rows(go, gb, args) -> list[str]:
    """Markdown rows: batch.distribute_forces against graspopt.distribute_forces, same grasps."""
    w = np.array([0.3, -0.1, -0.2 * 9.81, 0.01, 0.0, -0.02])
    out = []
    for model, m, torsion in (("point", 3, None), ("point", 4, None), ("soft", 3, 0.01)):
        p, n, _ = grasps(args.n, m, seed=100 + m)
        mu = np.random.default_rng(m).uniform(0.2, 1.0, size=(args.n, m))
        kw = {"model": model, "torsion": torsion, "reference": np.zeros(3)}
        gb.distribute_forces(p[:8], n[:8], w, mu[:8], **kw)
        rate = args.n / timed(lambda: gb.distribute_forces(p, n, w, mu, **kw), args.reps)
        r = gb.distribute_forces(p[:args.agree], n[:args.agree], w, mu[:args.agree], **kw)
        per, agree = [], 0
        for i in range(args.agree):
            g = go.Grasp.from_arrays(p[i], n[i], mu=mu[i], model=model, torsion=torsion or 0.0,
                                     reference=np.zeros(3))
            t = time.perf_counter()
            s = go.distribute_forces(g, w, objective="min_total_normal")
            per.append(time.perf_counter() - t)
            agree += int(s.feasible == bool(r.feasible[i]) and (not s.feasible or abs(
                s.objective_value - r.objective_value[i]) <= 1e-6 * max(1.0, s.objective_value)))
        single_rate = 1.0 / float(np.median(per))
        out.append(f"| {model}, m = {m} | {rate:,.0f} | {single_rate:,.0f} | {rate / single_rate:.0f}x | "
                   f"{np.mean(r.status == 'kernel'):.2%} | {np.mean(r.feasible):.0%} | {agree} / {args.agree} |")
        print(out[-1], flush=True)
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--n", type=int, default=20000, help="grasps per batch call (default 20000)")
    ap.add_argument("--reps", type=int, default=5, help="batch calls per setting, the median counts")
    ap.add_argument("--single", type=int, default=300, help="grasps timed on the single path (default 300)")
    ap.add_argument("--agree", type=int, default=1000, help="grasps checked against the single path")
    ap.add_argument("--out", type=Path, default=HERE / "results" / "bench_batch.md")
    args = ap.parse_args()

    import numba

    import graspopt as go
    import graspopt.batch as gb

    threads = numba.get_num_threads()
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    rows = []
    for model, m, torsion in CLASSES:
        p, n, mu = grasps(args.n, m, seed=m)
        kw = {"model": model, "torsion": torsion}
        gb.force_closure(p[:8], n[:8], mu[:8], **kw)             # compile / load the cache
        res = {}
        for name, mt in (("verdict", np.inf), ("margin", 1e-7)):
            for th in (threads, 1):
                numba.set_num_threads(th)
                res[name, th] = args.n / timed(lambda: gb.force_closure(p, n, mu, margin_tol=mt, **kw), args.reps)
            res[name, "cpu"] = args.n / timed(lambda: gb.force_closure(p, n, mu, margin_tol=mt, **kw), args.reps,
                                              cpu=True)
        numba.set_num_threads(threads)
        sg = [single_call(go, p[i], n[i], mu[i], model, torsion) for i in range(args.single)]
        per = []
        for g in sg:
            t = time.perf_counter()
            go.force_closure(g, backend="clarabel")
            per.append(time.perf_counter() - t)
        single_rate = 1.0 / float(np.median(per))
        r = gb.force_closure(p[:args.agree], n[:args.agree], mu[:args.agree], **kw)
        agree = band = 0
        for i in range(args.agree):
            s = go.force_closure(single_call(go, p[i], n[i], mu[i], model, torsion), backend="clarabel")
            if abs(s.margin) <= 10 * s.tol:
                band += 1
            else:
                agree += int(s.is_force_closure == bool(r.is_force_closure[i]))
        rows.append((model, m, res, single_rate, agree, args.agree - band, r.kernel_fraction,
                     float(r.is_force_closure.mean())))
        print(rows[-1][:2], {k: round(v) for k, v in res.items()}, round(single_rate), agree, args.agree - band,
              flush=True)
    dist_rows = distribution_rows(go, gb, args)
    compile_small, compile_large = compile_seconds()
    lines = ["# bench_batch: graspopt.batch.force_closure against graspopt.force_closure", "",
             f"`python benchmarks/bench_batch.py --n {args.n} --reps {args.reps} --single {args.single} "
             f"--agree {args.agree}`; numba threads: {threads}, cores available: {cores}, load average at the "
             f"end: {load:.2f} (the machine is shared: a busy neighbour halves the all-core column).", "",
             "Verdicts per second (median of the batch calls of N grasps; the single path: 1 / median per call; "
             "per CPU second: N / the process's CPU time of one 1-thread call, the per-core rate a busy "
             "neighbour disturbs least):",
             "", f"| class | batch, verdict only, {threads} threads | 1 thread | per CPU second | batch with margins "
             f"(1e-7), {threads} threads | 1 thread | per CPU second | single path | ratio (verdict, all threads / "
             "single) | agreement outside the band | kernel decided | force closure |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for model, m, res, single_rate, agree, outside, kf, fc in rows:
        lines.append(f"| {model}, m = {m} | {res['verdict', threads]:,.0f} | {res['verdict', 1]:,.0f} | "
                     f"{res['verdict', 'cpu']:,.0f} | {res['margin', threads]:,.0f} | {res['margin', 1]:,.0f} | "
                     f"{res['margin', 'cpu']:,.0f} | {single_rate:,.0f} | "
                     f"{res['verdict', threads] / single_rate:.0f}x | {agree} / {outside} | {kf:.2%} | {fc:.0%} |")
    lines += ["", "`graspopt.batch.distribute_forces` (least total normal force for the wrench "
              "(0.3, -0.1, -1.962, 0.01, 0, -0.02) about the origin, mu uniform in [0.2, 1]), grasps per second:", "",
              "| class | batch | single path | ratio | kernel decided | feasible | objective agreement (1e-6) |",
              "|---|---|---|---|---|---|---|"] + dist_rows
    lines += ["", f"First call in a fresh environment (compiling the kernel, then cached on disk): {compile_small:.0f} s "
              f"for a small batch (one thread), then {compile_large:.0f} s more for the first batch of "
              f"`SERIAL_BELOW` grasps or more (the parallel launch)."]
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
