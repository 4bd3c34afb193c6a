"""``graspopt bench``: the command line of the benchmark."""

from __future__ import annotations

import argparse
import os
from typing import Any, Optional, overload

from .constants import API, CLASSES, DESCRIPTION, K_VALUES, SETTINGS
from .report import write_report
from .run import run_benchmark


def add_bench_parser(subparsers: Any) -> argparse.ArgumentParser:
    """Add ``graspopt bench`` to an ``argparse`` subparsers object (handler: :func:`bench`)."""
    p: argparse.ArgumentParser = subparsers.add_parser(
        "bench", help="benchmark every backend on the problem suites (CSV, Markdown, PNG)", description=DESCRIPTION)
    p.add_argument("--suite", default="sampled", help="'sampled' (problems/sampled of a graspopt checkout), a "
                   "folder with <class>.jsonl files, or 'random' (seeded random grasps on problems/meshes)")
    p.add_argument("--backends", default=None, help="comma list of backends or variants like highs@inner-8 "
                   "(default: every installed backend)")
    p.add_argument("--settings", default=",".join(SETTINGS + (API,)),
                   help="comma list of default, high, low (program solves) and api (public analyses)")
    p.add_argument("--classes", default=",".join(CLASSES), help="comma list of problem classes")
    p.add_argument("--k", default=",".join(map(str, K_VALUES)), help="pyramid edge counts for LP/QP backends")
    p.add_argument("--n", type=int, default=20, help="grasps per suite group (file), each run under every "
                   "analysis")
    p.add_argument("--groups", default=None, help="comma list of suite groups (file stems; default: all)")
    p.add_argument("--out", default=os.path.join("benchmarks", "report"), help="output folder; an existing "
                   "results.csv there is resumed")
    p.add_argument("--time-limit", type=float, default=1.0, help="seconds per program solve")
    p.add_argument("--limit", type=int, default=None, help="stop after this many new rows (resume later; "
                   "default: no limit)")
    p.add_argument("--seed", type=int, default=0, help="seed of the 'random' suite")
    p.add_argument("--report-only", action="store_true", help="only rewrite report.md and PNGs from results.csv")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=bench)
    return p


@overload
def _split(s: str) -> list[str]: ...
@overload
def _split(s: None) -> None: ...


def _split(s: Optional[str]) -> Optional[list[str]]:
    return None if s is None else [x.strip() for x in s.split(",") if x.strip()]


def bench(args: argparse.Namespace) -> int:
    """Handler of ``graspopt bench``: run or resume, write the report, print a summary."""
    if args.report_only:
        print(f"wrote {write_report(args.out, time_limit=args.time_limit)}")
        return 0
    try:
        k_values = [int(k) for k in _split(args.k)]
    except ValueError:
        raise ValueError(f"--k: expected a comma list of integers, got {args.k!r}") from None
    cmd = ["graspopt bench", f"--suite {args.suite}", f"--n {args.n}", f"--settings {args.settings}",
           f"--out {args.out}"]
    if args.backends:
        cmd.insert(2, f"--backends {args.backends}")
    if args.classes != ",".join(CLASSES):
        cmd.append(f"--classes {args.classes}")
    if args.groups:
        cmd.append(f"--groups {args.groups}")
    if args.k != ",".join(map(str, K_VALUES)):
        cmd.append(f"--k {args.k}")
    run = run_benchmark(args.out, suite=args.suite, backends=_split(args.backends), settings=_split(args.settings),
                        classes=_split(args.classes), n=args.n, k_values=k_values, time_limit=args.time_limit,
                        limit=args.limit, progress=not args.quiet, seed=args.seed, command=" ".join(cmd),
                        groups=_split(args.groups))
    print(f"{run.added} rows added, {run.skipped} already there, {run.rows} in {run.out / 'results.csv'} "
          f"({run.seconds:.1f} s); problems: {run.source}")
    print(f"wrote {run.out / 'report.md'}")
    return 0
