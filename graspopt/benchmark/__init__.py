"""The backend benchmark: problem classes x backends x settings, with a Markdown/CSV/PNG report.

``graspopt bench`` (see :func:`add_bench_parser`) runs four problem classes

* ``force_closure``: the margin program ``max s, W x = 0, sum f_n = 1, M (x - s a) in K``;
* ``min_friction``: the same program with one common friction coefficient, set to the
  reference ``mu*`` (optimal margin 0: the hardest program :func:`graspopt.min_friction`
  solves), and the friction search itself;
* ``force_distribution``: ``min sum f_n, G f = -w_ext, forces in cones`` (no force limits);
* ``wrench_resistance``: ``max alpha, G f + alpha u = 0, sum f_n <= 1``,

on every installed backend: the exact (second-order) cones on every conic backend, and
the inscribed (``inner``) and circumscribed (``outer``) pyramids with ``k`` edges on every
LP/QP backend.  A *variant* is a backend with a cone model, labelled ``"clarabel"`` or
``"highs@inner-8"``.

Two kinds of rows, one CSV:

* program rows (setting ``default``, ``high`` or ``low``, the backends' ``accuracy``):
  the class's :class:`~graspopt.program.ConicProgram` solved once by
  :func:`graspopt.backends.solve`.  **Success** means status ``"solved"`` and numpy checks
  within :data:`CHECK_TOL` (equality residual and cone violation of ``s = b - A x`` relative
  to ``1 + ||b||``, dual residual relative to ``1 + ||q||``, relative duality gap), or status
  ``"primal_infeasible"`` with a Farkas certificate within the same tolerance (a proof of
  infeasibility, whatever the reference says).  The objective is compared with
  Clarabel at high accuracy on the same program.
* analysis rows (setting ``api``): the public function (``force_closure``, ``min_friction``,
  ``distribute_forces``, ``wrench_resistance``) called with ``backend=``, which applies its
  own retry plan.  **Success** means it returned, with no fallback to another backend, and
  (exact cones) agrees with the reference: same verdict, ``mu*`` and objectives to
  :data:`ANSWER_RTOL`.  Polyhedral answers differ from the exact reference by design; their
  errors are the "exact against polyhedral" part of the report.

Timing (qpbenchmark's conventions): the wall time of the call, with failures counted at the
time limit; the shifted geometric mean ``exp(mean(log(t + sh))) - sh`` with shift
:data:`SHIFT` = 10 us, so that the many sub-millisecond solves do not dominate through
their logarithms; median times are over successful calls.  Performance profiles
(Dolan and More 2002) plot, per variant, the fraction of problems solved within ``tau``
times the fastest successful time on that problem.

Results are appended to ``results.csv`` row by row; a run skips the rows already there
(key: problem, backend, setting, analysis), so an interrupted run resumes where it stopped.

Modules: :mod:`.constants` (classes, settings, tolerances, CSV columns), :mod:`.suite`
(problems and variants), :mod:`.references` (Clarabel reference answers), :mod:`.rows` (one
program or analysis row), :mod:`.results` (``results.csv``), :mod:`.run` (the run),
:mod:`.stats` (statistics), :mod:`.report` (``report.md``), :mod:`.plots` (PNGs) and
:mod:`.cli` (``graspopt bench``).  Every public name is importable from here.
"""

from __future__ import annotations

from .cli import add_bench_parser, bench
from .constants import (ANSWER_RTOL, API, CHECK_TOL, CLASSES, COLUMNS, FLOOR, GRAVITY, K_VALUES, MARGIN_ATOL,
                        MU_FLOOR, REFERENCE_LP, RESIST_ZERO, SETTINGS, SHIFT)
from .plots import plot_polyhedral, plot_profiles
from .references import reference_values, wrench_references
from .report import write_report
from .results import load_results
from .rows import analysis_row, class_program, program_checks, program_row
from .run import BenchRun, run_benchmark
from .stats import performance_profile, polyhedral_errors, shifted_geometric_mean, time_stats
from .suite import Problem, Variant, load_suite, random_suite, suite_dir, suite_problems, variants

__all__ = [
    "ANSWER_RTOL", "API", "CHECK_TOL", "CLASSES", "COLUMNS", "FLOOR", "GRAVITY", "K_VALUES", "MARGIN_ATOL",
    "MU_FLOOR", "REFERENCE_LP", "RESIST_ZERO", "SETTINGS", "SHIFT",
    "BenchRun", "Problem", "Variant",
    "add_bench_parser", "analysis_row", "bench", "class_program", "load_results", "load_suite",
    "performance_profile", "plot_polyhedral", "plot_profiles", "polyhedral_errors", "program_checks", "program_row",
    "random_suite", "reference_values", "run_benchmark", "shifted_geometric_mean", "suite_dir", "suite_problems",
    "time_stats", "variants", "wrench_references", "write_report",
]
