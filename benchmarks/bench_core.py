"""Per-call timing of the exact-cone analyses, every backend, with cvxpy baselines.

Times the public functions end to end (argument checks, formulation, solve,
numpy certificate check) on random grasps: m = 2 soft fingers and m = 3, 4,
5 point contacts on a 5 cm sphere with perturbed normals.  Each grasp is
built once before timing (``Grasp.from_arrays`` validates the arrays); the
row ``force_closure (with Grasp.from_arrays)`` times construction and
analysis together.  In the same run it times the force-closure program
written in cvxpy, built afresh per grasp and built once with Parameters, as
baselines.

Every case runs once per round on fresh grasp objects (same seed), the
rounds going through all cases in turn; the table shows the smallest of the
per-round medians (this shared VM has spells where everything runs 2-3x
slower; the best round is the machine's speed, the others are noise) and
the ratio to direct-Clarabel ``force_closure`` (same m).  Every single measurement is appended to a CSV
as it goes (with its round).

    python benchmarks/bench_core.py                  # 1000 grasps per case (100 through cvxpy), 3 rounds
    python benchmarks/bench_core.py --n 50 --rounds 1 --backends clarabel,qoco
"""

from __future__ import annotations

import argparse
import csv
import os
import time
from pathlib import Path

import numpy as np
from tqdm import tqdm

import graspopt as go


def random_grasps(m: int, n: int, seed: int, model: str = "point") -> list:
    rng = np.random.default_rng(seed)
    out = []
    while len(out) < n:
        p = rng.normal(size=(m, 3))
        p /= np.linalg.norm(p, axis=1, keepdims=True)
        nrm = p + 0.25 * rng.normal(size=(m, 3))
        if m == 2:
            p[1] = -p[0] + 0.1 * rng.normal(size=3)
            nrm = p + 0.1 * rng.normal(size=(m, 3))
        out.append(go.Grasp.from_arrays(0.05 * p, nrm, mu=0.5, model=model, torsion=0.005))
    return out


def cvxpy_fresh(grasp) -> None:
    """The margin program written directly in cvxpy, built per call."""
    import cvxpy as cp
    from graspopt.cones import build_layout

    lay = build_layout(grasp)
    x = cp.Variable(lay.n)
    s = cp.Variable()
    M = lay.cone_matrix()
    y = M @ x - s * lay.h
    cons = [lay.basis @ x == 0, cp.sum(x[lay.normal_idx]) == 1]
    for _, idx, row0, nr, kind in lay.blocks:
        for j in range(len(idx)):
            blk = y[row0 + j * nr: row0 + (j + 1) * nr]
            cons.append(cp.SOC(blk[0], blk[1:]) if kind == "soc" else blk >= 0)
    cp.Problem(cp.Maximize(s), cons).solve(solver="CLARABEL")


class CvxpyParametric:
    """The same program with the wrench basis as a cvxpy Parameter (DPP), built once."""

    def __init__(self, grasp) -> None:
        import cvxpy as cp
        from graspopt.cones import build_layout

        lay = build_layout(grasp)
        self.W = cp.Parameter(lay.basis.shape)
        x = cp.Variable(lay.n)
        s = cp.Variable()
        y = lay.cone_matrix() @ x - s * lay.h
        cons = [self.W @ x == 0, cp.sum(x[lay.normal_idx]) == 1]
        for _, idx, row0, nr, kind in lay.blocks:
            for j in range(len(idx)):
                blk = y[row0 + j * nr: row0 + (j + 1) * nr]
                cons.append(cp.SOC(blk[0], blk[1:]) if kind == "soc" else blk >= 0)
        self.prob = cp.Problem(cp.Maximize(s), cons)

    def __call__(self, grasp) -> None:
        from graspopt.cones import build_layout

        self.W.value = build_layout(grasp).basis
        self.prob.solve(solver="CLARABEL")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--n", type=int, default=1000, help="grasps per case (default 1000)")
    ap.add_argument("--n-cvxpy", type=int, default=100,
                    help="grasps per case for cvxpy backends and the cvxpy baselines (each call takes ms)")
    ap.add_argument("--backends", default=None, help="comma list (default: every exact backend)")
    ap.add_argument("--rounds", type=int, default=3, help="rounds per case; the table shows the best median")
    ap.add_argument("--out", default=str(Path(__file__).parent / "results" / "bench_core.csv"))
    args = ap.parse_args()
    backends = args.backends.split(",") if args.backends else go.available_backends(conic_only=True)
    cases = [(2, "soft"), (3, "point"), (4, "point"), (5, "point")]
    gravity = np.array([0, 0, -9.81 * 0.2, 0, 0, 0])
    analyses = {
        "force_closure": lambda g, b: go.force_closure(g, backend=b),
        "min_friction": lambda g, b: go.min_friction(g, backend=b),
        "distribute_forces": lambda g, b: go.distribute_forces(g, gravity, objective="min_total_normal",
                                                               max_normal_force=20.0, backend=b),
    }
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    new = not os.path.exists(args.out)
    fh = open(args.out, "a", newline="")
    wr = csv.writer(fh)
    if new:
        wr.writerow(["analysis", "backend", "m", "model", "round", "grasp", "seconds", "ok"])
    jobs = [(a, b, m, md) for m, md in cases for a in analyses for b in backends]
    jobs += [("force_closure (with Grasp.from_arrays)", "clarabel", m, md) for m, md in cases]
    jobs += [(a, "cvxpy(fresh)", m, md) for m, md in cases for a in ["force_closure"]]
    jobs += [(a, "cvxpy(Parameter)", m, md) for m, md in cases for a in ["force_closure"]]
    fns = {}

    def function(analysis, backend, m, model):
        key = (analysis, backend, m)
        if key not in fns:
            if backend == "cvxpy(fresh)":
                fns[key] = cvxpy_fresh
            elif backend == "cvxpy(Parameter)":
                fns[key] = CvxpyParametric(random_grasps(m, 1, seed=m, model=model)[0])
            elif analysis.endswith("(with Grasp.from_arrays)"):
                fns[key] = lambda a, b=backend: go.force_closure(go.Grasp.from_arrays(*a[:2], **a[2]),  # noqa: E731
                                                                 backend=b)
            else:
                fns[key] = lambda g, f=analyses[analysis], b=backend: f(g, b)  # noqa: E731
        return fns[key]

    rounds: dict = {}
    # round-robin: every round measures every case once, so a slow spell of the machine hits
    # different cases in different rounds and the best round per case is a fair figure
    for rnd, (analysis, backend, m, model) in tqdm([(r, j) for r in range(args.rounds) for j in jobs],
                                                   desc="rounds x cases"):
        n = args.n if not backend.startswith("cvxpy") else args.n_cvxpy  # cvxpy:* and the baselines
        build = analysis.endswith("(with Grasp.from_arrays)")
        fn = function(analysis, backend, m, model)
        grasps = random_grasps(m, n, seed=m, model=model)   # fresh objects: nothing cached on them
        if build:
            grasps = [(g.points.copy(), g.normals.copy(), dict(mu=g.mu.copy(), model=g.models,
                       torsion=g.torsion.copy())) for g in grasps]
        for g in random_grasps(m, 5, seed=100 + m, model=model) if not build else grasps[:5]:
            try:  # warm caches (solver objects per structure)
                fn(g)
            except Exception:
                pass
        times = []
        for i, g in enumerate(grasps):
            t0 = time.perf_counter()
            try:
                fn(g)
                ok = True
            except Exception:
                ok = False
            dt = time.perf_counter() - t0
            times.append(dt)
            wr.writerow([analysis, backend, m, model, rnd, i, f"{dt:.7f}", int(ok)])
        fh.flush()
        rounds.setdefault((analysis, backend, m), []).append(float(np.median(times)))
    med = {k: min(v) for k, v in rounds.items()}
    fh.close()
    base = {m: med[("force_closure", "clarabel", m)] for m, _ in cases if ("force_closure", "clarabel", m) in med}
    print(f"\nmedian time per call in microseconds, best of {args.rounds} rounds (ratio to direct-Clarabel "
          f"force_closure, same m); CSV: {args.out}")
    print("| analysis | backend | " + " | ".join(f"m={m} ({md})" for m, md in cases) + " |")
    print("|---|---|" + "---|" * len(cases))
    for analysis, backend in dict.fromkeys((a, b) for a, b, _, _ in jobs):
        cells = []
        for m, _ in cases:
            v = med.get((analysis, backend, m))
            cells.append("-" if v is None else f"{v * 1e6:.0f} ({v / base[m]:.1f}x)" if m in base else f"{v*1e6:.0f}")
        print(f"| {analysis} | {backend} | " + " | ".join(cells) + " |")


if __name__ == "__main__":
    main()
