"""Agreement of graspopt.batch.force_closure with graspopt.force_closure at scale.

Per class (point and soft contacts, m = 2..8, and one mixed-count batch through
``force_closure_mixed``), ``--n`` random grasps (contacts on a 5 cm sphere, radial normals plus
Gaussian noise 0.4, per-contact mu uniform in [0.05, 1]; soft fingers with 1 cm torsion length),
plus ``--boundary`` grasps at ``mu* (1 - 1e-3)`` and ``mu* (1 + 1e-3)`` (``mu*`` from
``graspopt.min_friction``, one common coefficient) and grasps with exact zeros (one contact
frictionless, ``mu = 0``). A verdict counts when the single path's margin lies outside the tolerance
band ``|margin| <= 10 tol``; every such verdict must agree.

Rows are appended to ``--out`` (CSV, one row per class and kind) as each class finishes, so an
interrupted run keeps what it measured; the summary table goes to ``benchmarks/results/batch_agreement.md``.

    PYTHONPATH=. python benchmarks/batch_agreement.py --n 100000 --boundary 5000
    PYTHONPATH=. python benchmarks/batch_agreement.py --n 100000 --boundary 5000 --m 3 4 --models point \
        --verdict-only --no-mixed --out benchmarks/results/batch_agreement_verdict.csv \
        --report benchmarks/results/batch_agreement_verdict.md
"""

from __future__ import annotations

import argparse
import csv
import time
from pathlib import Path

import numpy as np
from tqdm import tqdm

from bench_batch import grasps   # the random grasps of bench_batch.py

HERE = Path(__file__).resolve().parent
TOL = 1e-6
TORSION = 0.01


def single(go, p, n, mu, model):
    g = go.Grasp.from_arrays(p, n, mu=mu, model=model, torsion=TORSION if model == "soft" else 0.0)
    return go.force_closure(g, tol=TOL, backend="clarabel")   # the general path, not the kernel


def compare(go, verdicts, p, n, mu, model, label) -> tuple[int, int, list[int]]:
    """(verdicts outside the band, agreeing, indices of disagreements) against the single path."""
    outside = agree = 0
    wrong = []
    for i in tqdm(range(len(p)), desc=label, leave=False, mininterval=2.0):
        s = single(go, p[i], n[i], mu[i], model)
        if abs(s.margin) <= 10 * TOL:
            continue
        outside += 1
        if s.is_force_closure == bool(verdicts[i]):
            agree += 1
        else:
            wrong.append(i)
    return outside, agree, wrong


def boundary_set(go, p, n, model, count):
    """Grasps at mu* (1 -+ 1e-3) for the first ``count`` grasps with a finite positive mu*."""
    pts, nrm, mus = [], [], []
    for i in tqdm(range(len(p)), desc=f"{model} mu*", leave=False, mininterval=2.0):
        if len(pts) >= 2 * count:
            break
        r = go.min_friction(go.Grasp.from_arrays(p[i], n[i], mu=1.0, model=model,
                                                 torsion=TORSION if model == "soft" else 0.0))
        if not (np.isfinite(r.mu) and 1e-3 < r.mu < 1e3 and r.gap < 1e-6):
            continue
        for f in (1 - 1e-3, 1 + 1e-3):
            pts.append(p[i])
            nrm.append(n[i])
            mus.append(np.full(p.shape[1], r.mu * f))
    return np.array(pts), np.array(nrm), np.array(mus)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--n", type=int, default=100_000, help="random grasps per class (default 100000)")
    ap.add_argument("--boundary", type=int, default=5000, help="grasps per class near mu* (two sets each)")
    ap.add_argument("--m", type=int, nargs="+", default=list(range(2, 9)), help="contact counts")
    ap.add_argument("--models", nargs="+", default=["point", "soft"], choices=["point", "soft"])
    ap.add_argument("--verdict-only", action="store_true",
                    help="the batch in verdict-only mode (margin_tol=inf: early separating wrenches, no margins)")
    ap.add_argument("--no-mixed", action="store_true", help="leave out the mixed-count batch")
    ap.add_argument("--out", type=Path, default=HERE / "results" / "batch_agreement.csv")
    ap.add_argument("--report", type=Path, default=HERE / "results" / "batch_agreement.md")
    args = ap.parse_args()

    import graspopt as go
    import graspopt.batch as gb

    args.out.parent.mkdir(parents=True, exist_ok=True)
    fields = ["class", "kind", "grasps", "outside_band", "agree", "kernel_fraction", "seconds"]
    with open(args.out, "w", newline="") as fh:
        csv.writer(fh).writerow(fields)
    rows = []

    def record(label, kind, N, outside, agree, kf, t0):
        row = [label, kind, N, outside, agree, f"{kf:.5f}", f"{time.perf_counter() - t0:.0f}"]
        rows.append(row)
        with open(args.out, "a", newline="") as fh:
            csv.writer(fh).writerow(row)
        print(row, flush=True)

    margin_tol = np.inf if args.verdict_only else 1e-7
    for model in args.models:
        for m in args.m:
            label = f"{model}, m = {m}"
            p, n, mu = grasps(args.n, m, seed=1000 * m + len(model))
            kw = {"model": model, "torsion": TORSION if model == "soft" else None, "tol": TOL, "margin_tol": margin_tol}
            t0 = time.perf_counter()
            r = gb.force_closure(p, n, mu, **kw)
            outside, agree, wrong = compare(go, r.is_force_closure, p, n, mu, model, label)
            record(label, "random", args.n, outside, agree, r.kernel_fraction, t0)
            if wrong:
                print("  disagreements at", wrong[:20])
            t0 = time.perf_counter()
            zp, zn, zmu = p[:args.boundary], n[:args.boundary], mu[:args.boundary].copy()
            zmu[:, 0] = 0.0                                   # one frictionless contact: an exact zero
            rz = gb.force_closure(zp, zn, zmu, **kw)
            outside, agree, _ = compare(go, rz.is_force_closure, zp, zn, zmu, model, label + " zeros")
            record(label, "mu = 0 at one contact", len(zp), outside, agree, rz.kernel_fraction, t0)
            if m >= 3:
                t0 = time.perf_counter()
                bp, bn, bmu = boundary_set(go, p, n, model, args.boundary)
                if len(bp):
                    rb = gb.force_closure(bp, bn, bmu, **kw)
                    outside, agree, _ = compare(go, rb.is_force_closure, bp, bn, bmu, model, label + " mu*")
                    record(label, "mu* (1 -+ 1e-3)", len(bp), outside, agree, rb.kernel_fraction, t0)
    if not args.no_mixed:
        mixed(go, gb, args.n, margin_tol, record)
    write_report(args, rows)


def mixed(go, gb, n_total, margin_tol, record) -> None:
    """Mixed contact counts in one call of ``force_closure_mixed``."""
    t0 = time.perf_counter()
    rng = np.random.default_rng(7)
    counts = rng.integers(3, 7, size=n_total // 10)
    pl, nl, ml = [], [], []
    for k, m in enumerate(counts):
        p, n, mu = grasps(1, int(m), seed=50_000 + k)
        pl.append(p[0])
        nl.append(n[0])
        ml.append(mu[0])
    rmix = gb.force_closure_mixed(pl, nl, ml, tol=TOL, margin_tol=margin_tol)
    outside = agree = 0
    for i in tqdm(range(len(pl)), desc="mixed", leave=False, mininterval=2.0):
        s = single(go, pl[i], nl[i], ml[i], "point")
        if abs(s.margin) > 10 * TOL:
            outside += 1
            agree += int(s.is_force_closure == bool(rmix.is_force_closure[i]))
    record("point, m = 3..6 mixed", "random", len(pl), outside, agree, rmix.kernel_fraction, t0)


def write_report(args, rows) -> None:
    """The summary table of ``rows`` to ``args.report``."""
    flags = "".join([f" --m {' '.join(map(str, args.m))}" if args.m != list(range(2, 9)) else "",
                     f" --models {' '.join(args.models)}" if args.models != ["point", "soft"] else "",
                     " --verdict-only" if args.verdict_only else "", " --no-mixed" if args.no_mixed else ""])
    lines = ["# batch_agreement: graspopt.batch.force_closure against graspopt.force_closure", "",
             f"`python benchmarks/batch_agreement.py --n {args.n} --boundary {args.boundary}{flags}` (rows also in "
             f"`{args.out.name}`). Verdicts compared where the single path's margin lies outside "
             "`|margin| <= 10 tol` (tol = 1e-6).", "",
             "| class | grasps | verdicts outside the band | agreeing | kernel decided | seconds |",
             "|---|---|---|---|---|---|"]
    for label, kind, N, outside, agree, kf, secs in rows:
        lines.append(f"| {label}, {kind} | {N} | {outside} | {agree} | {float(kf):.2%} | {secs} |")
    args.report.write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
