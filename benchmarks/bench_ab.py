"""Same-run A/B of bench_core.py between two source trees of graspopt.

Runs ``bench_core.py`` (of tree A; the script only calls the public API)
alternately with ``PYTHONPATH`` pointing at tree A and tree B, one round per
run, so that a slow spell of this shared machine hits both trees alike.  Each
run appends to its tree's CSV; the table shows, per case, the best of the
per-round medians of each tree and their ratio B/A (below 1: B is faster).

    python benchmarks/bench_ab.py OLD_TREE NEW_TREE --rounds 3 --n 400 --backends clarabel
    git worktree add /tmp/old <commit>   # a tree of an earlier version to compare against

The markdown table is written to ``--out`` (default ``benchmarks/results/bench_ab.md``).
"""

from __future__ import annotations

import argparse
import csv
import os
import subprocess
import sys
import tempfile
from collections import defaultdict
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent


def run_round(tree: Path, csv_path: Path, args: argparse.Namespace) -> None:
    env = dict(os.environ, PYTHONPATH=str(tree))
    cmd = [sys.executable, str(HERE / "bench_core.py"), "--rounds", "1", "--n", str(args.n),
           "--n-cvxpy", str(args.n_cvxpy), "--out", str(csv_path)]
    if args.backends:
        cmd += ["--backends", args.backends]
    subprocess.run(cmd, env=env, check=True, cwd=tempfile.gettempdir(), stdout=subprocess.DEVNULL)


def best_medians(csv_path: Path) -> dict[tuple[str, str, int], float]:
    """Per (analysis, backend, m): the best of the per-run medians (seconds)."""
    per: dict[tuple[str, str, int, str], list[float]] = defaultdict(list)
    with open(csv_path, newline="") as fh:
        for row in csv.DictReader(fh):
            per[(row["analysis"], row["backend"], int(row["m"]), row["run"])].append(float(row["seconds"]))
    best: dict[tuple[str, str, int], float] = {}
    for (a, b, m, _), t in per.items():
        med = float(np.median(t))
        best[(a, b, m)] = min(best.get((a, b, m), np.inf), med)
    return best


def tag_runs(csv_path: Path, run: int) -> None:
    """Mark the rows the last run appended with its run number (bench_core numbers rounds from 0 each run)."""
    with open(csv_path, newline="") as fh:
        rows = list(csv.reader(fh))
    head, body = rows[0], rows[1:]
    if "run" not in head:
        head = head + ["run"]
    body = [r if len(r) == len(head) else r + [str(run)] for r in body]
    with open(csv_path, "w", newline="") as fh:
        csv.writer(fh).writerows([head] + body)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("tree_a", type=Path, help="source tree A (the baseline)")
    ap.add_argument("tree_b", type=Path, help="source tree B")
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--n", type=int, default=400)
    ap.add_argument("--n-cvxpy", type=int, default=20)
    ap.add_argument("--backends", default="clarabel")
    ap.add_argument("--out", type=Path, default=HERE / "results" / "bench_ab.md")
    args = ap.parse_args()
    work = Path(tempfile.mkdtemp(prefix="bench_ab_"))
    csvs = {"A": work / "a.csv", "B": work / "b.csv"}
    trees = {"A": args.tree_a.resolve(), "B": args.tree_b.resolve()}
    for r in range(args.rounds):
        for t in ("A", "B") if r % 2 == 0 else ("B", "A"):
            run_round(trees[t], csvs[t], args)
            tag_runs(csvs[t], r)
            print(f"round {r + 1}/{args.rounds}: tree {t} done", flush=True)
    a, b = best_medians(csvs["A"]), best_medians(csvs["B"])
    lines = [f"A = `{trees['A']}`, B = `{trees['B']}`; best of {args.rounds} alternated runs of bench_core.py "
             f"(--n {args.n}), per-call medians in microseconds.", "",
             "| analysis | backend | m | A | B | B/A |", "|---|---|---|---|---|---|"]
    for key in sorted(a.keys() & b.keys(), key=lambda k: (k[1], k[0], k[2])):
        lines.append(f"| {key[0]} | {key[1]} | {key[2]} | {a[key] * 1e6:.0f} | {b[key] * 1e6:.0f} | "
                     f"{b[key] / a[key]:.2f} |")
    text = "\n".join(lines) + "\n"
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(text)
    print(text)


if __name__ == "__main__":
    main()
