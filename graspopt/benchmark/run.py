"""Running the benchmark: the jobs (grasp by grasp), one row each, appended to ``results.csv``."""

from __future__ import annotations

import csv
import os
import time
import warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Optional, Sequence

import numpy as np

from ..program import Status
from .constants import API, CLASSES, COLUMNS, K_VALUES, SETTINGS, Row
from .references import wrench_references
from .report import write_report
from .results import _cell, _open_csv
from .rows import analysis_row, class_program, program_row
from .suite import Problem, Variant, load_suite, variants

if TYPE_CHECKING:
    from ..program import ConicProgram

_Job = tuple[Problem, Variant, str]
_ProgramKey = tuple[str, str, tuple[str, int]]


@dataclass(frozen=True)
class BenchRun:
    """What :func:`run_benchmark` did."""

    out: Path
    added: int
    skipped: int
    rows: int
    source: str
    seconds: float


@dataclass
class _RunState:
    """What one run remembers between rows: warmed-up variants, recent programs and their references."""

    time_limit: float
    max_iter: int
    warmed: set[str | tuple[str, str]] = field(default_factory=set)
    programs: dict[_ProgramKey, Optional[ConicProgram]] = field(default_factory=dict)
    refs: dict[_ProgramKey, tuple[str | None, float]] = field(default_factory=dict)

    def program(self, p: Problem, v: Variant) -> tuple[_ProgramKey, Optional[ConicProgram]]:
        """The class program of ``p`` under ``v``'s cones (``None``: not available) and its reference."""
        from ..backends import solve

        key = (p.id, p.cls, v.cones)
        if key not in self.programs:
            if len(self.programs) > 64:   # a run goes grasp by grasp: old programs are not needed again
                self.programs.clear()
                self.refs.clear()
            try:
                self.programs[key] = class_program(p, v.cones)
            except ValueError:  # GraspInputError: e.g. soft contacts with k < 6
                self.programs[key] = None
        prog = self.programs[key]
        if prog is not None and key not in self.refs:
            rs = solve(prog, "clarabel", accuracy="high", max_iter=400, time_limit=10.0)
            self.refs[key] = (rs.status if rs.status in (Status.SOLVED, Status.PRIMAL_INFEASIBLE) else None,
                              rs.objective if rs.status == Status.SOLVED else np.nan)
        return key, prog

    def row(self, p: Problem, v: Variant, s: str) -> Row:
        """One row; the first of each variant (and setting) is run once untimed (imports, set-up)."""
        if p.cls in ("force_distribution", "wrench_resistance") \
                and not {"min_total_normal", "resistance"} <= set(p.ref):
            p.ref.update({k: val for k, val in wrench_references(p.grasp, p.wrench).items() if k not in p.ref})
        if s == API:
            if v.label not in self.warmed:
                analysis_row(p, v)
                self.warmed.add(v.label)
            return analysis_row(p, v)
        key, prog = self.program(p, v)
        if prog is not None and (v.label, s) not in self.warmed:
            program_row(p, v, s, prog, self.refs[key], time_limit=self.time_limit, max_iter=self.max_iter)
            self.warmed.add((v.label, s))
        return program_row(p, v, s, prog, self.refs.get(key, (None, np.nan)), time_limit=self.time_limit,
                           max_iter=self.max_iter)


def _check_choices(settings: Sequence[str], classes: Sequence[str]) -> None:
    bad = [s for s in settings if s not in SETTINGS + (API,)]
    if bad:
        raise ValueError(f"--settings: unknown {bad}; use {', '.join(SETTINGS + (API,))}")
    bad = [c for c in classes if c not in CLASSES]
    if bad:
        raise ValueError(f"--classes: unknown {bad}; use {', '.join(CLASSES)}")


def _jobs(problems: dict[str, list[Problem]], vars_: list[Variant], settings: Sequence[str],
          classes: Sequence[str]) -> list[_Job]:
    """Every (problem, variant, setting), grasp by grasp: an interrupted run has whole grasps."""
    jobs = [(p, v, s) for c in classes for p in problems[c] for v in vars_ for s in settings]
    order = {pid: i for i, pid in enumerate(dict.fromkeys(p.id for p, _, _ in jobs))}
    jobs.sort(key=lambda j: order[j[0].id])
    return jobs


def run_benchmark(out: str | os.PathLike[str], *, suite: str = "sampled", backends: Optional[Sequence[str]] = None,
                  settings: Sequence[str] = SETTINGS + (API,), classes: Sequence[str] = CLASSES,
                  n: Optional[int] = 20, k_values: Sequence[int] = K_VALUES, time_limit: float = 1.0,
                  max_iter: int = 200, limit: Optional[int] = None, progress: bool = True, seed: int = 0,
                  report: bool = True, command: Optional[str] = None,
                  groups: Optional[Sequence[str]] = None) -> BenchRun:
    """Run (or resume) the benchmark into folder ``out`` and write the report.

    Parameters
    ----------
    out : path
        Folder for ``results.csv``, ``report.md`` and the PNGs (created).
    suite, classes, n, groups, seed
        Problems (see :func:`~graspopt.benchmark.load_suite`): ``n`` grasps per suite group
        (file), each under every analysis in ``classes``.
    backends : sequence of str, optional
        Solver names or variant labels (default: every installed backend).
    settings : sequence of str
        ``default``, ``high``, ``low`` (program solves at that accuracy) and ``api`` (the
        public analyses).
    k_values : sequence of int
        Pyramid edge counts for the LP/QP backends.
    time_limit, max_iter
        Per program solve (the analyses use their own limits).
    limit : int, optional
        Stop after this many new rows (the rest is left for a later, resuming run).
    report : bool
        Write ``report.md`` and the PNGs from the whole CSV afterwards.
    command : str, optional
        The command line, quoted in the report as the way to regenerate it.
    """
    from tqdm import tqdm

    t_start = time.perf_counter()
    _check_choices(settings, classes)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    csv_path = out / "results.csv"
    done = _open_csv(csv_path)
    vars_ = variants(backends, k_values)
    problems, source = load_suite(suite, classes=classes, n=n, groups=groups, seed=seed)
    jobs = _jobs(problems, vars_, settings, classes)
    todo_all = [j for j in jobs if (j[0].id, j[1].label, j[2], j[0].cls) not in done]
    todo = todo_all if limit is None else todo_all[:max(int(limit), 0)]
    state = _RunState(time_limit=time_limit, max_iter=max_iter)
    added = 0
    with open(csv_path, "a", newline="") as fh, warnings.catch_warnings():
        warnings.simplefilter("ignore")
        wr = csv.DictWriter(fh, fieldnames=COLUMNS)
        for p, v, s in tqdm(todo, desc="graspopt bench", unit="row", disable=not progress, smoothing=0.05):
            row = state.row(p, v, s)
            wr.writerow({k: _cell(row.get(k)) for k in COLUMNS})
            fh.flush()
            added += 1
    if report:
        write_report(out, source=source, command=command, time_limit=time_limit)
    with open(csv_path) as fh:
        total = sum(1 for _ in fh) - 1
    return BenchRun(out=out, added=added, skipped=len(jobs) - len(todo_all), rows=total, source=source,
                    seconds=time.perf_counter() - t_start)
