"""Names, settings and tolerances shared by the benchmark's modules (see :mod:`graspopt.benchmark`)."""

from __future__ import annotations

from typing import Any

import numpy as np

#: the first paragraph of the package docstring, shown by ``graspopt bench --help``
DESCRIPTION = "The backend benchmark: problem classes x backends x settings, with a Markdown/CSV/PNG report."

CLASSES = ("force_closure", "min_friction", "force_distribution", "wrench_resistance")
SETTINGS = ("default", "high", "low")
API = "api"
K_VALUES = (4, 8, 16, 32)
SHIFT = 1e-5                      #: shift of the geometric mean of times (seconds)
CHECK_TOL = {"high": 1e-7, "default": 1e-5, "low": 1e-3}   #: numpy checks of program solutions
ANSWER_RTOL = 1e-4                #: agreement of an exact analysis with the reference
MARGIN_ATOL = 1e-5                #: margins are scale-free (<= 1): compared absolutely
MU_FLOOR = 1e-5                   #: mu* errors are relative to max(mu*, this): mu* ~ 1e-10 counts as 0
RESIST_ZERO = 1e-6                #: resistance (wrench per newton of grip) below this counts as none
FLOOR = 1e-9                      #: smallest error drawn on log axes
REFERENCE_LP = "highs"            #: LP solver whose answers define the polyhedral models
GRAVITY = np.array([0.0, 0.0, -9.81 * 0.2, 0.0, 0.0, 0.0])
#: columns of results.csv (``load_results`` adds ``solver`` and ``cones``, split from ``backend``)
COLUMNS = ("problem", "group", "analysis", "m", "models", "backend", "setting", "status", "success", "time_s",
           "solver_time_s", "iterations", "primal_residual", "cone_violation", "dual_residual", "gap",
           "farkas_violation", "objective", "ref_objective", "obj_error", "verdict", "ref_verdict", "verdict_error",
           "used_backend", "solves", "error")
Row = dict[str, Any]               #: one row of results.csv (or one about to be written)
