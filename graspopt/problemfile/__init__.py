"""Grasp problems as files: the TOML format ``graspopt.problem/1``.

A problem file holds one grasp (contacts, torque reference point), an
optional external wrench and force or joint limits, the analyses to run and,
optionally, the results they must reproduce, each with a tolerance and its
source (a closed form with its derivation, a cited paper, or a reference
solve).  The format is specified in ``graspopt/data/problem_format.md``
(installed with the package; the "Problem files" page of the
documentation); a minimal file::

    format = "graspopt.problem/1"
    name = "three fingers on a sphere"

    [[contacts]]
    position = [0.05, 0.0, 0.0]
    normal = [1.0, 0.0, 0.0]
    mu = 0.5
    # ... two more [[contacts]] tables

    [[analysis]]
    kind = "force_closure"

    [analysis.expect.is_force_closure]
    value = true
    source = "closed form"
    derivation = "the three normal forces alone balance; friction spans the rest"

:func:`load_problem` reads and validates a file (a malformed file raises
:class:`ProblemFileError` naming the file, the line and the field),
:func:`dump_problem` writes one, :func:`run_problem` runs the analyses and
checks the expectations, and :func:`run_files` runs many files and returns
the rows that ``graspopt solve`` (``graspopt.cli``) prints.

The sampled suites (``problems/sampled/<class>.jsonl``, one JSON object per
line) are read by :func:`load_sampled`.

Conventions are those of :mod:`graspopt.grasp`: outward normals, pushing
fingers, SI units, wrenches ``(force, torque)`` with torques about the
reference point; ``wrench`` is the external wrench on the object.

The modules: ``schema`` (names and data classes),
``reader`` (reading and validation, with
``fields`` and ``locate``
for the field checks and their line numbers),
``writer``, ``runner``,
``solve`` (many files) and
``sampled``.
"""

from __future__ import annotations

from typing import Any

from .reader import load_problem, loads_problem
from .runner import run_problem
from .sampled import REFERENCE_KEYS, SAMPLED_SCHEMA_KEYS, SampledProblem, load_sampled, sampled_classes, sampled_dir
from .schema import (DEFAULT_ATOL, DEFAULT_RTOL, FORMAT, KINDS, OBJECTIVES, PRIMARY, QUANTITIES, SOURCES,
                     AnalysisOutcome, AnalysisSpec, CheckResult, Expectation, Problem, ProblemFileError, format_text)
from .solve import ResultRow, SolveReport, expand_paths, run_files
from .writer import dump_problem, dumps_problem

# The ``graspopt solve`` command (parser, handler, table printing) lives in graspopt.cli; these names are
# still found here, imported on first use so that reading problem files does not load the command line.
_CLI_NAMES = ("add_solve_parser", "solve_command", "solve_files")


def __getattr__(name: str) -> Any:
    if name in _CLI_NAMES:
        from .. import cli

        return getattr(cli, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


__all__ = ["DEFAULT_ATOL", "DEFAULT_RTOL", "FORMAT", "KINDS", "OBJECTIVES", "PRIMARY", "QUANTITIES",
           "REFERENCE_KEYS", "SAMPLED_SCHEMA_KEYS", "SOURCES", "AnalysisOutcome", "AnalysisSpec", "CheckResult",
           "Expectation", "Problem", "ProblemFileError", "ResultRow", "SampledProblem", "SolveReport",
           "add_solve_parser", "dump_problem", "dumps_problem", "expand_paths", "format_text", "load_problem",
           "load_sampled", "loads_problem", "run_files", "run_problem", "sampled_classes", "sampled_dir",
           "solve_command", "solve_files"]
