"""Running many problem files: the rows and summary behind ``graspopt solve`` (which prints them).

:func:`run_files` loads every file first (a malformed one raises before
anything runs), runs each problem and returns a :class:`SolveReport`: one
:class:`ResultRow` per expectation (or per analysis without any), the
counts, and the JSON document ``graspopt solve --out`` writes.
"""

from __future__ import annotations

import math
import os
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Iterable, Sequence

import numpy as np

from .reader import load_problem
from .runner import run_problem
from .schema import PRIMARY, AnalysisOutcome, CheckResult, ProblemFileError

RESULTS_SCHEMA = "graspopt.solve-results/1"


@dataclass(frozen=True)
class ResultRow:
    """One row of the results: one expectation of an analysis, or an analysis that has none.

    Attributes
    ----------
    outcome : AnalysisOutcome
        The analysis (file, problem, values, error, backend, time).
    analysis : str
        Its name in the table: the kind, ``[label]`` and ``#index`` when the
        file has several analyses.
    check : CheckResult or None
        The expectation; None for an analysis without expectations.
    """

    outcome: AnalysisOutcome
    analysis: str
    check: CheckResult | None

    @property
    def quantity(self) -> str | None:
        """The checked quantity; the kind's primary one when there is no expectation; None after an error."""
        if self.check is not None:
            return self.check.quantity
        return None if self.outcome.error is not None else PRIMARY[self.outcome.kind]

    @property
    def value(self) -> Any:
        """The value the analysis gave for :attr:`quantity` (None when it failed)."""
        if self.check is not None:
            return self.check.got
        return None if self.quantity is None else self.outcome.values.get(self.quantity)

    @property
    def passed(self) -> bool | None:
        """The expectation met; False for a failed analysis; None for an analysis without expectations."""
        if self.check is not None:
            return self.check.passed
        return False if self.outcome.error is not None else None

    def to_json(self) -> dict[str, Any]:
        """The row as a JSON object (infinities and NaN as the strings ``"inf"``, ``"-inf"``, ``"nan"``)."""
        o, c = self.outcome, self.check
        row: dict[str, Any] = _jsonable({"file": o.path, "problem": o.problem, "analysis": self.analysis, "kind": o.kind,
                          "index": o.index, "backend": o.backend, "solve_time": o.solve_time, "error": o.error,
                          "values": o.values, "quantity": self.quantity, "value": self.value,
                          "expected": None if c is None else c.expected, "rtol": None if c is None else c.rtol,
                          "atol": None if c is None else c.atol, "source": None if c is None else c.source,
                          "pass": self.passed})
        return row


@dataclass(frozen=True)
class SolveReport:
    """The results of :func:`run_files`.

    Attributes
    ----------
    files : tuple of str
        The problem files, in the order run (directories expanded).
    backend : str
        The backend every analysis was asked to use.
    rows : tuple of ResultRow
    seconds : float
        Wall time of running the analyses (loading excluded).
    """

    files: tuple[str, ...]
    backend: str
    rows: tuple[ResultRow, ...]
    seconds: float

    @property
    def expectations(self) -> int:
        """Number of expectations checked."""
        return sum(r.check is not None for r in self.rows)

    @property
    def not_met(self) -> int:
        """Expectations not met (an analysis that failed meets none of its expectations)."""
        return sum(r.check is not None and not r.check.passed for r in self.rows)

    @property
    def errors(self) -> int:
        """Analyses that raised (``SolverError`` or rejected input)."""
        return len({(r.outcome.path, r.outcome.index) for r in self.rows if r.outcome.error is not None})

    @property
    def exit_status(self) -> int:
        """0 when every expectation is met and no analysis failed, else 1."""
        return 1 if (self.not_met or self.errors) else 0

    def to_json(self) -> dict[str, Any]:
        """The ``graspopt.solve-results/1`` document: backend, files, summary counts and every row."""
        from .. import __version__

        summary = {"files": len(self.files), "expectations": self.expectations,
                   "met": self.expectations - self.not_met, "not_met": self.not_met, "errors": self.errors,
                   "seconds": self.seconds}
        return {"schema": RESULTS_SCHEMA, "graspopt_version": __version__, "backend": self.backend,
                "files": list(self.files), "summary": _jsonable(summary), "results": [r.to_json() for r in self.rows]}


def expand_paths(items: Iterable[str]) -> list[str]:
    """Files named on the command line; a directory stands for its ``*.toml`` files (sorted)."""
    out: list[str] = []
    for it in items:
        if os.path.isdir(it):
            found = sorted(str(p) for p in Path(it).glob("*.toml"))
            if not found:
                raise ProblemFileError(it, 0, "path", "directory holds no *.toml problem files")
            out += found
        else:
            out.append(it)
    return out


def run_files(paths: Sequence[str], backend: str | None = None) -> SolveReport:
    """Load every problem file (all must be valid), then run each and check its expectations.

    Parameters
    ----------
    paths : sequence of str
        Problem files, or directories standing for their ``*.toml`` files.
    backend : str, optional
        Solver backend for every analysis (default Clarabel).

    Returns
    -------
    SolveReport

    Raises
    ------
    ProblemFileError
        A file is missing or malformed (nothing has run then).
    graspopt.errors.BackendUnavailable
        ``backend`` is unknown or not installed (checked first).
    """
    from .. import backends

    backends.get(backend)   # an unknown or missing backend is an input error, reported before any file is read
    files = expand_paths(paths)
    problems = [load_problem(p) for p in files]
    rows: list[ResultRow] = []
    t0 = time.perf_counter()
    for prob in problems:
        for o in run_problem(prob, backend):
            analysis = o.kind + (f" [{o.label}]" if o.label else "") + (f" #{o.index}" if len(prob.analyses) > 1
                                                                          else "")
            rows += [ResultRow(o, analysis, c) for c in o.checks] or [ResultRow(o, analysis, None)]
    return SolveReport(files=tuple(files), backend=backend or backends.DEFAULT, rows=tuple(rows),
                       seconds=time.perf_counter() - t0)


def _jsonable(v: Any) -> Any:
    """``v`` with numpy scalars as Python numbers and non-finite floats as strings (JSON has neither)."""
    if isinstance(v, dict):
        return {str(k): _jsonable(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [_jsonable(x) for x in v]
    if isinstance(v, (bool, np.bool_)):
        return bool(v)
    if isinstance(v, (int, np.integer)):
        return int(v)
    if isinstance(v, (float, np.floating)):
        x = float(v)
        return x if math.isfinite(x) else ("inf" if x > 0 else "-inf" if x < 0 else "nan")
    return v
