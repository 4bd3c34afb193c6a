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
"""

from __future__ import annotations

import argparse
import csv
import json
import os
import platform
import time
import warnings
from dataclasses import dataclass, field, fields, is_dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, Callable, Iterable, Mapping, Optional, Sequence, overload

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ._caches import lru
from ._optional import available, install_hint

if TYPE_CHECKING:
    from .analysis.distribution import DistributionResult, ResistanceResult
    from .analysis.force_closure import ForceClosureResult
    from .analysis.min_friction import MinFrictionResult
    from .grasp import Grasp
    from .program import ConicProgram, ConicSolution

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
_Row = dict[str, Any]              # one row of results.csv (or one about to be written)

# ============================================================================ problems
@dataclass(frozen=True, eq=False)
class Problem:
    """One benchmark problem: a grasp under one analysis, with reference answers.

    Attributes
    ----------
    id : str
        ``"<group>/<id in the suite>"``; the same grasp has the same id under every analysis.
    cls : str
        The analysis (one of :data:`CLASSES`).
    group : str
        The suite file the grasp comes from (e.g. ``"point4"``), or ``"random"``.
    grasp : Grasp
    wrench : ndarray
        External wrench (distribution) or direction (resistance), SI.
    ref : dict
        ``is_force_closure`` (bool), ``margin``, ``mu_star`` (``inf`` when no friction
        suffices), ``min_total_normal`` (N, ``None`` when the wrench cannot be held) and
        ``resistance``; missing wrench references are computed here (:func:`wrench_references`).
        Shared by the problems of one grasp.
    """

    id: str
    cls: str
    group: str
    grasp: Grasp
    wrench: NDArray[np.float64]
    ref: dict[str, Any] = field(default_factory=dict)

    @property
    def models(self) -> str:
        kinds = sorted(set(self.grasp.models))
        return kinds[0] if len(kinds) == 1 else "mixed"


@dataclass(frozen=True)
class Variant:
    """A backend with a cone model (``("exact", 0)``, ``("inner", k)`` or ``("outer", k)``)."""

    solver: str
    cones: tuple[str, int]

    @property
    def exact(self) -> bool:
        return self.cones[0] == "exact"

    @property
    def label(self) -> str:
        return self.solver if self.exact else f"{self.solver}@{self.cones[0]}-{self.cones[1]}"

    @property
    def cones_label(self) -> str:
        return "exact" if self.exact else f"{self.cones[0]}-{self.cones[1]}"


def _float(v: Any) -> float:
    return np.inf if v in ("inf", "Infinity") else (np.nan if v is None else float(v))


def _repo_root() -> Path:
    return Path(__file__).resolve().parent.parent


def suite_dir(suite: str) -> Optional[Path]:
    """Folder of a named or given suite, if it exists.

    A folder path is taken as it is; a name (``"sampled"``) is looked up as
    ``problems/<name>`` in the working directory, its parents and the source tree.
    """
    if os.sep in suite or Path(suite).is_dir():
        return Path(suite) if Path(suite).is_dir() else None
    cwd = Path.cwd().resolve()
    cands = [base / "problems" / suite for base in (cwd, *cwd.parents, _repo_root())]
    return next((c for c in cands if c.is_dir()), None)


def _as_mapping(item: Any) -> Mapping[str, Any]:
    if isinstance(item, Mapping):
        return item
    if is_dataclass(item):
        return {f.name: getattr(item, f.name) for f in fields(item)}
    attrs: dict[str, Any] = vars(item)
    return attrs


def suite_problems(group: str, item: Any, classes: Sequence[str] = CLASSES) -> list[Problem]:
    """The :class:`Problem` of each analysis for one sampled-suite record.

    ``item`` is a JSON-lines dict or a loader's record (``graspopt.problemfile.SampledProblem``)
    with the schema's fields: ``id, points, normals, mu, model, torsion, reference, wrench,
    reference_values``.  A record without a wrench gets gravity on 200 g, and its wrench
    references are computed here.
    """
    from .grasp import Grasp

    d = _as_mapping(item)
    g = d.get("grasp")
    g = g() if callable(g) else g
    if not isinstance(g, Grasp):
        g = Grasp.from_arrays(d["points"], d["normals"], mu=d["mu"], model=d["model"],
                              torsion=d.get("torsion", 0.0), reference=d.get("reference"))
    rv = _as_mapping(d.get("reference_values") or {})
    ref: dict[str, Any] = {"is_force_closure": bool(rv.get("is_force_closure")), "margin": _float(rv.get("margin")),
                           "mu_star": _float(rv.get("mu_star"))}
    w = d.get("wrench")
    if w is None:
        w = GRAVITY[:g.wrench_dim]
    else:
        w = np.asarray(w, dtype=float)
        ref["min_total_normal"] = None if rv.get("min_total_normal") is None else float(rv["min_total_normal"])
    if rv.get("resistance") is not None:
        ref["resistance"] = float(rv["resistance"])
    pid = f"{group}/{d.get('id')}"
    return [Problem(id=pid, cls=c, group=group, grasp=g, wrench=w, ref=ref) for c in classes]


def _read_group(path: Path) -> list[Any]:
    """Records of one suite file, through ``graspopt.problemfile.load_sampled`` when it is there."""
    try:
        from .problemfile import load_sampled
    except ImportError:
        with open(path) as fh:
            return [json.loads(line) for line in fh if line.strip()]
    return list(load_sampled(path))


def load_suite(suite: str = "sampled", *, classes: Sequence[str] = CLASSES, n: Optional[int] = None,
               groups: Optional[Sequence[str]] = None, seed: int = 0) -> tuple[dict[str, list[Problem]], str]:
    """Problems per analysis: every grasp of the suite under each analysis in ``classes``.

    ``suite`` is ``"sampled"`` (the files ``problems/sampled/<group>.jsonl``), a folder holding
    such files, or ``"random"`` (:func:`random_suite`).  A missing suite falls back to
    ``"random"`` with a warning.  ``n`` grasps per group (file): the first ``n`` of a seeded
    permutation of the file (stable as ``n`` grows, spread over the whole file); ``groups``
    selects files by stem.

    Returns
    -------
    problems : dict
        analysis -> list of :class:`Problem`.
    source : str
        What was loaded (for the report).
    """
    if suite != "random":
        folder = suite_dir(suite)
        paths = sorted(folder.glob("*.jsonl")) if folder is not None else []
        if groups is not None:
            missing = set(groups) - {p.stem for p in paths}
            if missing:
                raise ValueError(f"--groups: no {sorted(missing)} in {folder}; have {[p.stem for p in paths]}")
            paths = [p for p in paths if p.stem in groups]
        if paths and folder is not None:   # (paths is empty without a folder)
            out: dict[str, list[Problem]] = {c: [] for c in classes}
            for path in paths:
                recs = _read_group(path)
                for i in np.random.default_rng(seed).permutation(len(recs))[:n]:
                    for prob in suite_problems(path.stem, recs[i], classes):
                        out[prob.cls].append(prob)
            shown = os.path.relpath(folder) if folder.resolve().is_relative_to(Path.cwd().resolve()) else folder
            return out, f"{shown}: {len(paths)} groups ({', '.join(p.stem for p in paths)}), " \
                        f"{'all' if n is None else n} grasps each"
        warnings.warn(f"suite {suite!r}: no <group>.jsonl files found; using seeded random grasps on "
                      "problems/meshes", stacklevel=2)
    return random_suite(classes=classes, n=20 if n is None else n, seed=seed), \
        f"random grasps on problems/meshes (seed {seed}), {20 if n is None else n} grasps"


def _mesh_paths() -> list[Path]:
    folder = suite_dir("meshes")
    if folder is not None:
        paths = sorted(folder.glob("*.obj"))
        if paths:
            return paths
    return [Path(__file__).parent / "data" / "meshes" / "tm_fuze.obj"]


def wrench_references(grasp: Grasp, wrench: NDArray[np.float64]) -> dict[str, Any]:
    """``min_total_normal`` (``None`` if infeasible) and ``resistance`` from Clarabel at high accuracy."""
    from . import backends
    from .cones import build_layout
    from .formulations import distribution_program, resistance_program

    lay = build_layout(grasp)
    sol = backends.solve(distribution_program(lay, lay.scale_wrench(wrench), "min_total_normal"), "clarabel",
                         accuracy="high", max_iter=400, time_limit=10.0)
    mtn = float(sol.objective) if sol.status == "solved" else None
    u = np.asarray(wrench, dtype=float) / np.linalg.norm(wrench)
    sol = backends.solve(resistance_program(lay, lay.scale_wrench(u)), "clarabel", accuracy="high",
                         max_iter=400, time_limit=10.0)
    return {"min_total_normal": mtn, "resistance": max(-float(sol.objective), 0.0) if sol.status == "solved"
            else np.nan}


def reference_values(grasp: Grasp, wrench: NDArray[np.float64]) -> dict[str, Any]:
    """Reference answers from Clarabel: certified verdict and ``mu*``, high-accuracy margin and objectives."""
    from . import backends, force_closure, min_friction
    from .analysis.common import rank_info
    from .cones import build_layout
    from .formulations import force_closure_program

    fc = force_closure(grasp)
    lay = build_layout(grasp)
    margin = fc.margin
    if fc.rank == lay.basis.shape[0]:
        mp = force_closure_program(lay, rank_info(lay).kernel)
        sol = backends.solve(mp.program, "clarabel", accuracy="high")
        if sol.status == "solved":
            margin = lay.m * mp.margin(sol.x)
    return {"is_force_closure": fc.is_force_closure, "margin": margin, "mu_star": min_friction(grasp).mu,
            **wrench_references(grasp, wrench)}


@lru("benchmark surface samples", 4)
def _surface_samples(seed: int
                     ) -> tuple[tuple[str, NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]], ...]:
    """(name, points, normals, centre of mass) of ~300 even surface samples per mesh."""
    from .mesh import ObjectMesh

    out = []
    for p in _mesh_paths():
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            obj = ObjectMesh.load(p)
        pts, nrm, _ = obj.sample_surface(300, seed=seed)
        out.append((p.stem, pts, nrm, obj.center_mass))
    return tuple(out)


def random_suite(*, classes: Sequence[str] = CLASSES, n: int = 20, seed: int = 0) -> dict[str, list[Problem]]:
    """``n`` seeded random grasps on real meshes (group ``"random"``), with Clarabel reference values.

    Per grasp: a mesh from ``problems/meshes``, 2 to 8 contacts drawn from ~300 evenly
    spread surface samples, one contact model (point, soft, frictionless or a mix), ``mu``
    in [0.2, 1], torques about the centre of mass and an external wrench of gravity on
    0.1-1 kg in a random direction plus a small torque.  Every third grasp with a finite
    ``mu*`` gets ``mu`` within 0.1 % of it (a near-boundary case).  Prefix-stable in ``n``.
    """
    from .grasp import Grasp
    from . import min_friction

    meshes = _surface_samples(seed)
    rng = np.random.default_rng(seed)
    out: dict[str, list[Problem]] = {c: [] for c in classes}
    count = 0
    while count < n:
        name, pts, nrm, com = meshes[rng.integers(len(meshes))]
        m = int(rng.integers(2, 9))
        idx = rng.choice(len(pts), size=m, replace=False)
        kind = ("point", "soft", "frictionless", "mixed")[rng.integers(4)]
        models = list(rng.choice(["point", "soft", "frictionless"], size=m)) if kind == "mixed" else [kind] * m
        mu = float(rng.uniform(0.2, 1.0))
        direction = rng.normal(size=3)
        wrench = np.concatenate([9.81 * rng.uniform(0.1, 1.0) * direction / np.linalg.norm(direction),
                                 0.02 * rng.normal(size=3)])
        near = rng.choice([-1e-3, 1e-3])
        try:
            g = Grasp.from_arrays(pts[idx], nrm[idx], mu=mu, model=models, torsion=0.005, reference=com)
            mstar = min_friction(g).mu
            if count % 3 == 2 and np.isfinite(mstar) and mstar > 1e-3:
                g = g.with_mu(mstar * (1.0 + near))
            ref = reference_values(g, wrench)
        except Exception:  # coincident samples or an unsolvable draw: draw again
            continue
        for c in classes:
            out[c].append(Problem(id=f"random/{name}-{count:04d}", cls=c, group="random", grasp=g, wrench=wrench,
                                  ref=ref))
        count += 1
    return out


# ============================================================================ variants
def variants(backends: Optional[Iterable[str]] = None, k_values: Sequence[int] = K_VALUES) -> list[Variant]:
    """Exact cones on every conic backend, pyramids ``(inner|outer, k)`` on every LP/QP backend.

    ``backends`` filters by solver name (``"highs"``) or by variant label (``"highs@inner-8"``).
    """
    from . import available_backends
    from .backends import supports_soc

    out = []
    for name in available_backends():
        if supports_soc(name):
            out.append(Variant(name, ("exact", 0)))
        else:
            out += [Variant(name, (kind, int(k))) for kind in ("inner", "outer") for k in k_values]
    if backends is not None:
        want = set(backends)
        unknown = want - {v.solver for v in out} - {v.label for v in out}
        if unknown:
            raise ValueError(f"--backends: not installed or unknown: {sorted(unknown)}; "
                             f"available: {available_backends()}")
        out = [v for v in out if v.solver in want or v.label in want]
    return out


# ============================================================================ one row
def class_program(problem: Problem, cones: tuple[str, int]) -> ConicProgram:
    """The conic program of ``problem``'s class under a cone model (see the module docstring)."""
    from .analysis.common import rank_info
    from .analysis.min_friction import NU_CAP, _nu_vector
    from .cones import build_layout
    from .formulations import distribution_program, force_closure_program, resistance_program

    g = problem.grasp
    if problem.cls == "force_closure":
        lay = build_layout(g, cones)
        return force_closure_program(lay, rank_info(lay).kernel).program
    if problem.cls == "min_friction":
        lay = build_layout(g, cones, common_friction=True)
        mu = problem.ref.get("mu_star", np.nan)
        if not (np.isfinite(mu) and mu > 0):
            fr = g.mu[np.array([md != "frictionless" for md in g.models])]
            mu = float(fr.mean()) if fr.size and fr.mean() > 0 else 0.5
        nu = min(1.0 / mu, NU_CAP)   # the friction search never probes mu below 1/NU_CAP
        return force_closure_program(lay, rank_info(lay).kernel, _nu_vector(lay, nu)).program
    lay = build_layout(g, cones)
    if problem.cls == "force_distribution":
        return distribution_program(lay, lay.scale_wrench(problem.wrench), "min_total_normal")
    u = problem.wrench / np.linalg.norm(problem.wrench)
    return resistance_program(lay, lay.scale_wrench(u))


def program_checks(program: ConicProgram, sol: ConicSolution) -> dict[str, float]:
    """Numpy residuals of a solver's answer (relative, see :data:`CHECK_TOL`)."""
    from .certificates import cone_violation, duality_gap, farkas_violation

    if sol.status == "primal_infeasible":
        return {"farkas": farkas_violation(program, sol.z) if np.isfinite(sol.z).all() else np.inf}
    if sol.status not in ("solved", "almost_solved") or not (np.isfinite(sol.x).all() and np.isfinite(sol.z).all()):
        return {}
    nz = sum(d for k, d in program.cones if k == "zero")
    s = program.b - program.A() @ sol.x
    bscale = 1.0 + float(np.abs(program.b).max())
    dg = duality_gap(program, sol.x, sol.z)
    rest = tuple(c for c in program.cones if c[0] != "zero")
    return {"primal_residual": float(np.abs(s[:nz]).max(initial=0.0)) / bscale,
            "cone_violation": max(cone_violation(s[nz:], rest), 0.0) / bscale,
            "dual_residual": dg["dual"] / (1.0 + float(np.abs(program.q).max())), "gap": dg["gap"],
            "objective": dg["objective"]}


def _base_row(problem: Problem, variant: Variant, setting: str) -> _Row:
    return {"problem": problem.id, "group": problem.group, "m": problem.grasp.m, "models": problem.models,
            "backend": variant.label, "setting": setting, "analysis": problem.cls}


def program_row(problem: Problem, variant: Variant, setting: str, program: ConicProgram | None,
                ref: tuple[str | None, float], *, time_limit: float, max_iter: int) -> _Row:
    """Solve ``program`` once with ``variant.solver`` at ``setting`` and check it in numpy.

    ``ref`` is ``(status, objective)`` of Clarabel at high accuracy on the same program.
    """
    from . import backends

    row = _base_row(problem, variant, setting)
    if program is None:
        return {**row, "status": "unsupported", "error": "cone model not available for these contacts"}
    t0 = time.perf_counter()
    try:
        sol = backends.solve(program, variant.solver, accuracy=setting, max_iter=max_iter, time_limit=time_limit)
    except Exception as exc:  # a crashing backend is a failed solve, not a crashed benchmark
        return {**row, "status": "error", "success": False, "time_s": time.perf_counter() - t0,
                "error": f"{type(exc).__name__}: {exc}"[:200]}
    dt = time.perf_counter() - t0
    chk = program_checks(program, sol)
    tol = CHECK_TOL[setting]
    if sol.status == "primal_infeasible":  # a checked certificate is a proof, whatever the reference says
        ok = chk["farkas"] <= tol
        extra = {"farkas_violation": chk["farkas"]}
    else:
        ok = sol.status == "solved" and bool(chk) and max(chk["primal_residual"], chk["cone_violation"],
                                                          chk["dual_residual"], chk["gap"]) <= tol
        extra = {k: chk.get(k, np.nan) for k in ("primal_residual", "cone_violation", "dual_residual", "gap")}
    obj = chk.get("objective", np.nan)
    err = abs(obj - ref[1]) / (1.0 + abs(ref[1])) if np.isfinite(ref[1]) and np.isfinite(obj) else np.nan
    return {**row, **extra, "status": sol.status, "success": bool(ok), "time_s": dt,
            "solver_time_s": sol.solve_time, "iterations": sol.iterations, "objective": obj,
            "ref_objective": ref[1], "obj_error": err, "ref_verdict": ref[0],
            "verdict_error": None if ref[0] is None else sol.status != ref[0], "used_backend": variant.solver,
            "solves": 1}


def _rel(v: float | None, r: float | None, floor: float = 1e-9) -> float:
    """``|v - r| / max(|r|, floor)``; 0 for equal infinities, ``inf`` for one infinity."""
    if r is None or v is None or np.isnan(r) or np.isnan(v):
        return np.nan
    if np.isinf(r) or np.isinf(v):
        return 0.0 if v == r else np.inf
    return abs(v - r) / max(abs(r), floor)


def analysis_row(problem: Problem, variant: Variant) -> _Row:
    """Call the class's public analysis with ``backend=variant.solver`` and compare with the reference."""
    from . import distribute_forces, force_closure, min_friction, wrench_resistance
    from .errors import GraspInputError, SolverError

    row = _base_row(problem, variant, API)
    g, ref, spec = problem.grasp, problem.ref, variant.cones
    r: ForceClosureResult | MinFrictionResult | DistributionResult | ResistanceResult
    t0 = time.perf_counter()
    try:
        if problem.cls == "force_closure":
            r = force_closure(g, cones=spec, backend=variant.solver)
            value, verdict, rv, rverdict = r.margin, r.is_force_closure, ref["margin"], ref["is_force_closure"]
            err = abs(value - rv) if np.isfinite(value) and np.isfinite(rv) else (0.0 if value == rv else np.inf)
        elif problem.cls == "min_friction":
            r = min_friction(g, cones=spec, backend=variant.solver)
            value, rv = r.mu, ref["mu_star"]
            verdict, rverdict = bool(np.isfinite(value)), bool(np.isfinite(rv))
            err = _rel(value, rv, MU_FLOOR)
        elif problem.cls == "force_distribution":
            r = distribute_forces(g, problem.wrench, objective="min_total_normal", cones=spec,
                                  backend=variant.solver)
            rv = np.nan if ref["min_total_normal"] is None else ref["min_total_normal"]
            value, verdict, rverdict = (r.objective_value if r.feasible else np.nan), r.feasible, \
                ref["min_total_normal"] is not None
            err = _rel(value, rv) if verdict and rverdict else np.nan
        else:
            r = wrench_resistance(g, problem.wrench, cones=spec, backend=variant.solver)
            value, rv = r.value, ref.get("resistance", np.nan)
            verdict, rverdict = bool(value > RESIST_ZERO), bool(rv > RESIST_ZERO) if np.isfinite(rv) else None
            err = _rel(value, rv) if rv > RESIST_ZERO else abs(value - rv)
    except GraspInputError as exc:
        return {**row, "status": "unsupported", "error": str(exc)[:200]}
    except SolverError as exc:
        return {**row, "status": "solver_error", "success": False, "time_s": time.perf_counter() - t0,
                "error": str(exc)[:200]}
    except Exception as exc:
        return {**row, "status": "error", "success": False, "time_s": time.perf_counter() - t0,
                "error": f"{type(exc).__name__}: {exc}"[:200]}
    dt = time.perf_counter() - t0
    fallback = r.backend not in ("", variant.solver)  # "" : answered without a solve (rank test)
    wrong = None if rverdict is None else bool(verdict) != bool(rverdict)
    tol = MARGIN_ATOL if problem.cls == "force_closure" else ANSWER_RTOL
    ok = not fallback and (not variant.exact or (not wrong and not (err > tol)))
    return {**row, "status": "fallback" if fallback else r.status, "success": bool(ok), "time_s": dt,
            "solver_time_s": getattr(r, "solve_time", np.nan), "objective": value, "ref_objective": rv,
            "obj_error": err, "verdict": str(bool(verdict)), "ref_verdict": None if rverdict is None else
            str(bool(rverdict)), "verdict_error": wrong,
            "used_backend": r.backend, "solves": getattr(r, "solves", np.nan)}


# ============================================================================ CSV
def _cell(v: Any) -> str:
    if v is None:
        return ""
    if isinstance(v, (bool, np.bool_)):
        return "1" if v else "0"
    if isinstance(v, (float, np.floating)):
        return "" if np.isnan(v) else ("inf" if v == np.inf else "-inf" if v == -np.inf else f"{float(v):.6g}")
    return str(v)


def _key(row: Mapping[str, Any]) -> tuple[Any, ...]:
    return (row["problem"], row["backend"], row["setting"], row["analysis"])


def _open_csv(path: Path) -> set[tuple[Any, ...]]:
    """Existing keys; repairs a last line cut by an interruption; checks the header."""
    if not path.exists() or path.stat().st_size == 0:
        with open(path, "w", newline="") as fh:
            csv.writer(fh).writerow(COLUMNS)
        return set()
    data = path.read_bytes()
    if not data.endswith(b"\n"):
        with open(path, "r+b") as fh:
            fh.truncate(data.rfind(b"\n") + 1)
    with open(path, newline="") as fh:
        rd = csv.DictReader(fh)
        if tuple(rd.fieldnames or ()) != COLUMNS:
            raise ValueError(f"--out: {path} has other columns than this version of graspopt writes; "
                             "use another --out folder")
        return {_key(r) for r in rd if r.get("error") is not None}


def load_results(path: str | os.PathLike[str]) -> list[_Row]:
    """Rows of a ``results.csv`` (a file or its folder) as dicts with numbers parsed.

    Numeric columns become floats (empty -> NaN), ``success``/``verdict_error`` bools or
    ``None``.
    """
    path = Path(path)
    if path.is_dir():
        path = path / "results.csv"
    nums = ("m", "time_s", "solver_time_s", "iterations", "primal_residual", "cone_violation", "dual_residual",
            "gap", "farkas_violation", "objective", "ref_objective", "obj_error", "solves")
    out: list[_Row] = []
    with open(path, newline="") as fh:
        r: _Row
        for r in csv.DictReader(fh):
            if r.get("error") is None:  # cut line
                continue
            for k in nums:
                r[k] = float(r[k]) if r[k] else np.nan
            for k in ("success", "verdict_error"):
                r[k] = None if r[k] == "" else r[k] == "1"
            r["solver"], _, spec = r["backend"].partition("@")
            r["cones"] = spec or "exact"
            out.append(r)
    return out


# ============================================================================ run
@dataclass(frozen=True)
class BenchRun:
    """What :func:`run_benchmark` did."""

    out: Path
    added: int
    skipped: int
    rows: int
    source: str
    seconds: float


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
        Problems (see :func:`load_suite`): ``n`` grasps per suite group (file), each under
        every analysis in ``classes``.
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

    from .backends import solve

    t_start = time.perf_counter()
    bad = [s for s in settings if s not in SETTINGS + (API,)]
    if bad:
        raise ValueError(f"--settings: unknown {bad}; use {', '.join(SETTINGS + (API,))}")
    bad = [c for c in classes if c not in CLASSES]
    if bad:
        raise ValueError(f"--classes: unknown {bad}; use {', '.join(CLASSES)}")
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    csv_path = out / "results.csv"
    done = _open_csv(csv_path)
    vars_ = variants(backends, k_values)
    problems, source = load_suite(suite, classes=classes, n=n, groups=groups, seed=seed)
    jobs = [(p, v, s) for c in classes for p in problems[c] for v in vars_ for s in settings]
    order = {pid: i for i, pid in enumerate(dict.fromkeys(p.id for p, _, _ in jobs))}
    jobs.sort(key=lambda j: order[j[0].id])  # grasp by grasp: an interrupted run has whole grasps
    todo_all = [j for j in jobs if (j[0].id, j[1].label, j[2], j[0].cls) not in done]
    todo = todo_all if limit is None else todo_all[:max(int(limit), 0)]
    added = 0
    warmed: set[str | tuple[str, str]] = set()
    progs: dict[tuple[str, str, tuple[str, int]], ConicProgram | None] = {}
    refs: dict[tuple[str, str, tuple[str, int]], tuple[str | None, float]] = {}
    with open(csv_path, "a", newline="") as fh, warnings.catch_warnings():
        warnings.simplefilter("ignore")
        wr = csv.DictWriter(fh, fieldnames=COLUMNS)
        for p, v, s in tqdm(todo, desc="graspopt bench", unit="row", disable=not progress, smoothing=0.05):
            if p.cls in ("force_distribution", "wrench_resistance") and not \
                    {"min_total_normal", "resistance"} <= set(p.ref):
                p.ref.update({k: val for k, val in wrench_references(p.grasp, p.wrench).items() if k not in p.ref})
            if s == API:
                if v.label not in warmed:
                    analysis_row(p, v)  # imports and first-call set-up are not timed
                    warmed.add(v.label)
                row = analysis_row(p, v)
            else:
                key = (p.id, p.cls, v.cones)
                if key not in progs:
                    if len(progs) > 64:
                        progs.clear()
                        refs.clear()
                    try:
                        progs[key] = class_program(p, v.cones)
                    except ValueError:  # GraspInputError: e.g. soft contacts with k < 6
                        progs[key] = None
                prog = progs[key]
                if prog is not None and key not in refs:
                    rs = solve(prog, "clarabel", accuracy="high", max_iter=400, time_limit=10.0)
                    refs[key] = (rs.status if rs.status in ("solved", "primal_infeasible") else None,
                                 rs.objective if rs.status == "solved" else np.nan)
                if prog is not None and (v.label, s) not in warmed:
                    program_row(p, v, s, prog, refs[key], time_limit=time_limit, max_iter=max_iter)
                    warmed.add((v.label, s))
                row = program_row(p, v, s, prog, refs.get(key, (None, np.nan)), time_limit=time_limit,
                                  max_iter=max_iter)
            wr.writerow({k: _cell(row.get(k)) for k in COLUMNS})
            fh.flush()
            added += 1
    if report:
        write_report(out, source=source, command=command, time_limit=time_limit)
    with open(csv_path) as fh:
        total = sum(1 for _ in fh) - 1
    return BenchRun(out=out, added=added, skipped=len(jobs) - len(todo_all), rows=total, source=source,
                    seconds=time.perf_counter() - t_start)


# ============================================================================ statistics
def shifted_geometric_mean(t: ArrayLike, shift: float = SHIFT) -> float:
    """``exp(mean(log(t + shift))) - shift`` (NaN for no values)."""
    t = np.asarray(t, dtype=float)
    return float(np.exp(np.log(t + shift).mean()) - shift) if t.size else np.nan


def performance_profile(times: NDArray[np.float64], taus: NDArray[np.float64] | None = None
                        ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Dolan-More profile of a (problems, solvers) time matrix with ``inf`` for failures.

    Problems no solver solved are dropped.  Returns ``(taus, rho)`` with ``rho[j, i]`` the
    fraction of problems solver ``i`` solved within ``taus[j]`` times the best time.
    """
    times = np.asarray(times, dtype=float)
    best = times.min(axis=1)
    keep = np.isfinite(best)
    ratio = times[keep] / np.maximum(best[keep], 1e-12)[:, None]
    if taus is None:
        finite = ratio[np.isfinite(ratio)]
        hi = max(float(finite.max()) if finite.size else 2.0, 2.0) * 1.05
        taus = np.geomspace(1.0, hi, 400)
    if not keep.any():
        return taus, np.zeros((len(taus), times.shape[1]))
    rho = (ratio[None, :, :] <= taus[:, None, None]).mean(axis=1)
    return taus, rho


def _group(rows: list[_Row], *keys: str) -> dict[tuple[Any, ...], list[_Row]]:
    out: dict[tuple[Any, ...], list[_Row]] = {}
    for r in rows:
        out.setdefault(tuple(r[k] for k in keys), []).append(r)
    return out


def _col(rows: list[_Row], key: str) -> NDArray[np.float64]:
    return np.array([r[key] for r in rows], dtype=float)


def _med(x: ArrayLike) -> float:
    a = np.asarray(x, dtype=float)
    a = a[~np.isnan(a)]
    return float(np.median(a)) if a.size else np.nan


def _max(x: ArrayLike) -> float:
    a = np.asarray(x, dtype=float)
    a = a[~np.isnan(a)]
    return float(a.max()) if a.size else np.nan


def time_stats(rows: list[_Row], time_limit: float = 1.0) -> dict[str, float]:
    """Success rate, shifted geometric mean time (failures at ``time_limit``) and median time."""
    rows = [r for r in rows if r["success"] is not None]
    ok = np.array([bool(r["success"]) for r in rows])
    t = np.where(ok, _col(rows, "time_s"), time_limit) if rows else np.array([])
    return {"n": len(rows), "success": float(ok.mean()) if rows else np.nan, "shgeom": shifted_geometric_mean(t),
            "median": _med(_col(rows, "time_s")[ok]) if ok.any() else np.nan}


# ============================================================================ report
_PACKAGES = ("numpy", "scipy", "clarabel", "qoco", "ecos", "scs", "cvxpy", "qpsolvers", "highspy", "daqp", "osqp")


def _machine() -> str:
    from importlib import metadata

    vers = []
    for p in _PACKAGES:
        try:
            vers.append(f"{p} {metadata.version(p)}")
        except metadata.PackageNotFoundError:
            continue
    cpu = platform.processor() or platform.machine()
    try:
        with open("/proc/cpuinfo") as fh:
            cpu = next((ln.split(":", 1)[1].strip() for ln in fh if ln.startswith("model name")), cpu)
    except OSError:
        pass
    return (f"{cpu}, {os.cpu_count()} cores, {platform.system()} {platform.release()}, "
            f"Python {platform.python_version()}; " + ", ".join(vers))


def _us(t: float) -> str:
    return "-" if not np.isfinite(t) else f"{t * 1e6:.0f}" if t < 1e-1 else f"{t * 1e6:.3g}"


def _e(x: float | np.floating[Any] | None) -> str:
    return "-" if x is None or np.isnan(x) else "inf" if np.isinf(x) else "0" if x == 0 else f"{x:.1e}"


def _pct(x: float | np.floating[Any] | None) -> str:
    return "-" if x is None or np.isnan(x) else f"{100 * x:.1f}%"


def _table(head: Sequence[str], body: Iterable[Sequence[object]]) -> list[str]:
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    return lines + ["| " + " | ".join(map(str, r)) + " |" for r in body]


def _program_table(rows: list[_Row], key: str, time_limit: float) -> list[str]:
    groups = _group(rows, key)
    stats = {k: time_stats(g, time_limit) for k, g in groups.items()}
    best = min((s["shgeom"] for s in stats.values() if np.isfinite(s["shgeom"])), default=np.nan)
    body = []
    for (name,), st in sorted(stats.items(), key=lambda kv: (-kv[1]["success"], kv[1]["shgeom"])):
        g = [r for r in groups[(name,)] if r["success"] is not None]
        body.append([f"`{name}`", st["n"], _pct(st["success"]), _us(st["shgeom"]), f"{st['shgeom'] / best:.1f}",
                     _us(st["median"]), _e(_med(_col(g, "primal_residual"))), _e(_max(_col(g, "primal_residual"))),
                     _e(_med(_col(g, "cone_violation"))), _e(_max(_col(g, "cone_violation"))),
                     _e(_med(_col(g, "dual_residual"))), _e(_med(_col(g, "gap"))), _e(_max(_col(g, "obj_error")))])
    return _table(["backend", "solves", "success", "shgeom [us]", "x best", "median [us]", "primal res. med",
                   "primal res. max", "cone viol. med", "cone viol. max", "dual res. med", "gap med",
                   "obj. err max"], body)


def _matrix(rows: list[_Row], rkey: str, ckey: str, cell: Callable[[list[_Row]], str],
            cols: Sequence[str] | None = None) -> list[str]:
    groups = _group(rows, rkey, ckey)
    rnames = sorted({k[0] for k in groups}, key=_spec_sort if rkey == "cones" else None)
    cnames = list(cols) if cols is not None else sorted({k[1] for k in groups})
    body = [[f"`{rn}`"] + [cell(groups[(rn, cn)]) if (rn, cn) in groups else "-" for cn in cnames] for rn in rnames]
    return _table([rkey] + list(cnames), body)


def _spec_sort(spec: str) -> tuple[str, int]:
    kind, _, k = spec.partition("-")
    return (kind, int(k) if k else 0)


def polyhedral_errors(rows: list[_Row], solver: Optional[str] = None) -> dict[str, dict[str, Any]]:
    """Verdict and ``mu*`` errors of the pyramid models against the exact reference.

    Uses the analysis rows of one LP solver (default :data:`REFERENCE_LP`, else the LP
    solver with the most rows): force-closure verdicts (``force_closure`` class) and
    ``mu*`` (``min_friction`` class), per cone model.

    Returns
    -------
    dict
        cones label -> ``{"kind", "k", "fc_n", "misclassified", "false_negative",
        "false_positive", "mu_n", "mu_err" (array of relative errors),
        "dist_err" (array, force distribution)}``.
    """
    api = [r for r in rows if r["setting"] == API and r["cones"] != "exact" and r["success"] is not None]
    if solver is None:
        counts = _group(api, "solver")
        solver = REFERENCE_LP if (REFERENCE_LP,) in counts else max(counts, key=lambda k: len(counts[k]),
                                                                    default=(None,))[0]
    out = {}
    for (spec,), g in _group([r for r in api if r["solver"] == solver], "cones").items():
        fc = [r for r in g if r["analysis"] == "force_closure" and r["ref_verdict"] != "" and r["verdict"] != ""]
        exact = np.array([r["ref_verdict"] == "True" for r in fc], dtype=bool)
        poly = np.array([r["verdict"] == "True" for r in fc], dtype=bool)
        mf = [r for r in g if r["analysis"] == "min_friction" and np.isfinite(r["ref_objective"])]
        fd = [r for r in g if r["analysis"] == "force_distribution"]
        kind, k = _spec_sort(spec)
        out[spec] = {"kind": kind, "k": k, "solver": solver, "fc_n": len(fc),
                     "misclassified": float((exact != poly).mean()) if fc else np.nan,
                     "false_negative": int((exact & ~poly).sum()), "false_positive": int((~exact & poly).sum()),
                     "mu_n": len(mf), "mu_err": _col(mf, "obj_error"), "dist_err": _col(fd, "obj_error")}
    return out


def _profile_matrix(rows: list[_Row], item_keys: tuple[str, ...], nm: str) -> tuple[list[str], NDArray[np.float64]]:
    """(competitor names, time matrix) with one row per item attempted by every competitor."""
    by_item = _group(rows, *item_keys)
    names = sorted({r[nm] for r in rows})
    mat = []
    for g in by_item.values():
        t = {r[nm]: (r["time_s"] if r["success"] else np.inf) for r in g}
        if len(t) == len(names):  # every competitor attempted it
            mat.append([t[n] for n in names])
    return names, np.array(mat, dtype=float).reshape(-1, len(names))


def plot_profiles(rows: list[_Row], path: str | os.PathLike[str], *, exact: bool = True) -> Optional[str]:
    """Performance profiles of the program solves, one panel per setting, into a PNG (None without matplotlib)."""
    if not available("matplotlib"):
        return None
    from matplotlib.figure import Figure  # no pyplot: the caller's backend is left alone

    rows = [r for r in rows if r["setting"] in SETTINGS and r["success"] is not None
            and (r["cones"] == "exact") == exact]
    present = [s for s in SETTINGS if any(r["setting"] == s for r in rows)]
    if not present:
        return None
    fig = Figure(figsize=(4.6 * len(present), 3.8))
    axes = fig.subplots(1, len(present), squeeze=False, sharey=True)
    for ax, s in zip(axes[0], present):
        sub = [r for r in rows if r["setting"] == s]
        names, mat = _profile_matrix(sub, ("problem", "analysis") if exact else ("problem", "analysis", "cones"),
                                     "backend" if exact else "solver")
        taus, rho = performance_profile(mat)
        for i, name in enumerate(names):
            ax.step(taus, rho[:, i], where="post", label=name, lw=1.4)
        ax.set_xscale("log", base=2)
        ax.set_xlabel("tau (time / best time on the problem)")
        ax.set_title(f"{'exact cones' if exact else 'pyramids (all k)'}: {s} accuracy, {len(mat)} problems",
                     fontsize=9)
        ax.grid(alpha=0.3, which="both")
        ax.set_ylim(0, 1.02)
    axes[0][0].set_ylabel("fraction of problems solved")
    axes[0][-1].legend(fontsize=7, loc="lower right")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    return str(path)


def plot_polyhedral(errors: dict[str, dict[str, Any]], path: str | os.PathLike[str]) -> Optional[str]:
    """Misclassification rate and ``mu*`` relative error against ``k``, inner and outer, into a PNG."""
    if not available("matplotlib"):
        return None
    from matplotlib.figure import Figure
    from matplotlib.ticker import ScalarFormatter

    if not errors:
        return None
    fig = Figure(figsize=(9.5, 3.8))
    a1, a2 = fig.subplots(1, 2)
    for kind, color in (("inner", "#0072B2"), ("outer", "#D55E00")):
        es = sorted((e for e in errors.values() if e["kind"] == kind), key=lambda e: e["k"])
        if not es:
            continue
        ks = [e["k"] for e in es]
        a1.plot(ks, [100 * e["misclassified"] for e in es], "o-", color=color, label=f"{kind} pyramid")
        fin = [e["mu_err"][np.isfinite(e["mu_err"])] for e in es]
        med = [max(np.median(f), FLOOR) if f.size else np.nan for f in fin]
        p90 = [max(np.percentile(f, 90), FLOOR) if f.size else np.nan for f in fin]
        a2.plot(ks, med, "o-", color=color, label=f"{kind}: median")
        a2.plot(ks, p90, "s--", color=color, alpha=0.6, label=f"{kind}: 90th percentile")
    for ax in (a1, a2):
        ax.set_xscale("log", base=2)
        ax.set_xticks(sorted({e["k"] for e in errors.values()}))
        ax.get_xaxis().set_major_formatter(ScalarFormatter())
        ax.set_xlabel("pyramid edges k")
        ax.grid(alpha=0.3, which="both")
        ax.legend(fontsize=8)
    a1.set_ylabel("force-closure verdicts wrong [%]")
    a1.set_title("verdict against the exact cones", fontsize=9)
    if any(np.isfinite(ln.get_ydata()).any() for ln in a2.get_lines()):
        a2.set_yscale("log")
    else:
        a2.text(0.5, 0.5, "no problem with finite mu*", ha="center", transform=a2.transAxes)
    a2.set_ylabel(f"|mu*_k - mu*| / max(mu*, {MU_FLOOR:g})")
    a2.set_title("minimum friction against the exact cones", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    return str(path)


def _api_table(rows: list[_Row], key: str) -> list[str]:
    body = []
    for (name,), g in sorted(_group(rows, key).items()):
        g = [r for r in g if r["success"] is not None]
        st = time_stats(g)
        fb = np.mean([r["status"] == "fallback" for r in g]) if g else np.nan
        fc = [r for r in g if r["analysis"] == "force_closure" and r["verdict_error"] is not None]
        errs = {c: _col([r for r in g if r["analysis"] == c and r["status"] != "fallback"], "obj_error")
                for c in CLASSES}
        body.append([f"`{name}`", st["n"], _pct(st["success"]), _pct(fb), _us(st["shgeom"]), _us(st["median"]),
                     f"{sum(r['verdict_error'] for r in fc)}/{len(fc)}", _e(_max(errs["force_closure"])),
                     _e(_med(errs["min_friction"])), _e(_max(errs["min_friction"])),
                     _e(_max(errs["force_distribution"])), _e(_max(errs["wrench_resistance"]))])
    return _table(["backend", "calls", "success", "fallback", "shgeom [us]", "median [us]", "FC verdict wrong",
                   "margin err max", "mu* err med", "mu* err max", "sum f_n err max", "resistance err max"], body)


def write_report(out: str | os.PathLike[str], *, source: Optional[str] = None, command: Optional[str] = None,
                 time_limit: float = 1.0) -> Path:
    """Write ``report.md`` and the PNGs in ``out`` from its ``results.csv`` (all rows, all runs)."""
    out = Path(out)
    rows = load_results(out)
    meta_path = out / "meta.json"
    meta = json.loads(meta_path.read_text()) if meta_path.exists() else {}
    meta.update({k: v for k, v in (("source", source), ("command", command)) if v})
    meta.update(machine=_machine(), time_limit=time_limit, written=time.strftime("%Y-%m-%d %H:%M:%S"))
    meta_path.write_text(json.dumps(meta, indent=1))
    prog = [r for r in rows if r["setting"] in SETTINGS]
    api = [r for r in rows if r["setting"] == API]
    counts = {c: len({r["problem"] for r in rows if r["analysis"] == c}) for c in CLASSES}
    per_group = {g: len({r["problem"] for r in sub}) for (g,), sub in sorted(_group(rows, "group").items())}
    L = ["# graspopt backend benchmark", "",
         f"Written {meta['written']} on {meta['machine']}.", "",
         f"Problems: {meta.get('source', 'see results.csv')}. Grasps per group: "
         + ", ".join(f"{g} {k}" for g, k in per_group.items()) + "; per analysis: "
         + ", ".join(f"{c} {k}" for c, k in counts.items()) + f". Rows in `results.csv`: {len(rows)}.", ""]
    if meta.get("command"):
        L += ["Regenerate (resumes; delete the folder for a fresh run):", "", "```", meta["command"], "```", ""]
    L += ["Definitions (see `graspopt/benchmark.py`):", "",
          "- **program solves** (settings `default`, `high`, `low` = the backends' `accuracy`): success = status "
          "`solved` and numpy checks within " + ", ".join(f"{k} {v:g}" for k, v in CHECK_TOL.items())
          + " (equality residual and cone violation of `s = b - A x` over `1 + ||b||`, dual residual over "
          "`1 + ||q||`, relative duality gap), or status `primal_infeasible` with a Farkas certificate within "
          "the same tolerance. Objective error: against Clarabel (high) on the same program, over `1 + |ref|`.",
          f"- **times**: wall time of the call. Shifted geometric mean with shift {SHIFT * 1e6:.0f} us, failures "
          f"counted at the time limit ({time_limit:g} s), as in qpbenchmark; `x best` divides by the best "
          "shifted geometric mean in the table; medians over successful calls.",
          "- **analyses** (setting `api`): the public functions with `backend=`; success = returned without "
          f"falling back to another backend and, for exact cones, the same verdict, margin to {MARGIN_ATOL:g} and "
          f"mu*/objectives to a relative {ANSWER_RTOL:g} of the reference (mu* relative to "
          f"max(mu*, {MU_FLOOR:g})). Reference: the suite's reference values "
          "(high-accuracy Clarabel).",
          "- `unsupported` rows (a pyramid with k < 6 facets on soft contacts) count nowhere.", ""]
    for s in SETTINGS:
        sub = [r for r in prog if r["setting"] == s and r["cones"] == "exact"]
        if sub:
            L += [f"## Program solves, exact cones, `{s}` accuracy", ""] + _program_table(sub, "backend", time_limit)
            L += [""]
    sub = [r for r in prog if r["setting"] == "default" and r["cones"] == "exact" and r["success"] is not None]
    if sub:
        L += ["Success rate per problem class (`default`):", ""]
        L += _matrix(sub, "backend", "analysis", lambda g: _pct(np.mean([bool(r["success"]) for r in g])),
                     [c for c in CLASSES if counts[c]]) + [""]
        if len(per_group) > 1:
            L += ["Success rate per suite group (`default`, all analyses):", ""]
            L += _matrix(sub, "backend", "group", lambda g: _pct(np.mean([bool(r["success"]) for r in g])),
                         list(per_group)) + [""]
    for s in SETTINGS:
        sub = [r for r in prog if r["setting"] == s and r["cones"] != "exact"]
        if sub:
            L += [f"## Program solves, pyramids (all k, inner and outer), `{s}` accuracy", ""]
            L += _program_table(sub, "solver", time_limit) + [""]
    sub = [r for r in prog if r["setting"] == "default" and r["cones"] != "exact" and r["success"] is not None]
    if sub:
        specs = sorted({r["cones"] for r in sub}, key=_spec_sort)
        L += ["Success rate per pyramid (`default`):", ""]
        L += _matrix(sub, "solver", "cones", lambda g: _pct(np.mean([bool(r["success"]) for r in g])), specs) + [""]
        L += ["Shifted geometric mean time [us] per pyramid (`default`):", ""]
        L += _matrix(sub, "solver", "cones", lambda g: _us(time_stats(g, time_limit)["shgeom"]), specs) + [""]
    if api:
        L += ["## Analyses (public functions), exact cones", ""]
        L += _api_table([r for r in api if r["cones"] == "exact"], "backend") + [""]
        poly = [r for r in api if r["cones"] != "exact"]
        if poly:
            L += ["## Analyses (public functions), pyramids, per LP/QP backend (all k)", "",
                  "Errors here are mostly the pyramids' own (next section), not the solvers'.", ""]
            L += _api_table(poly, "solver") + [""]
    errors = polyhedral_errors(rows)
    if errors:
        solver = next(iter(errors.values()))["solver"]
        L += ["## Exact against polyhedral cones", "",
              f"Answers of the pyramid models (solved by `{solver}`) against the exact cones. Inner pyramids can only "
              "miss force closure (false negatives), outer ones only accept grasps that are not (false positives); "
              "inner mu* >= exact mu* >= outer mu*.", ""]
        body = []
        for spec, e in sorted(errors.items(), key=lambda kv: _spec_sort(kv[0])):
            mu = e["mu_err"][np.isfinite(e["mu_err"])]
            body.append([spec, e["fc_n"], _pct(e["misclassified"]), e["false_negative"], e["false_positive"],
                         e["mu_n"], _e(_med(mu)), _e(np.percentile(mu, 90) if mu.size else np.nan), _e(_max(mu)),
                         int(np.isinf(e["mu_err"]).sum()), _e(_med(e["dist_err"]))])
        L += _table(["cones", "FC problems", "verdict wrong", "false neg.", "false pos.", "mu* problems",
                     "mu* err med", "mu* err p90", "mu* err max", "mu* finite/inf flips", "sum f_n err med"], body)
        L += [""]
        poly_api = [r for r in api if r["solver"] == solver and r["cones"] != "exact" and r["success"] is not None]
        models = sorted({r["models"] for r in poly_api})
        fc = [r for r in poly_api if r["analysis"] == "force_closure" and r["verdict_error"] is not None]
        if fc and len(models) > 1:
            L += ["Force-closure verdicts wrong, per contact model:", ""]
            L += _matrix(fc, "cones", "models", lambda g: _pct(np.mean([r["verdict_error"] for r in g])), models)
            L += [""]
        mf = [r for r in poly_api if r["analysis"] == "min_friction" and np.isfinite(r["obj_error"])]
        if mf and len(models) > 1:
            L += ["Median relative mu* error, per contact model:", ""]
            L += _matrix(mf, "cones", "models", lambda g: _e(_med(_col(g, "obj_error"))), models) + [""]
        if plot_polyhedral(errors, out / "polyhedral.png"):
            L += ["![exact against polyhedral](polyhedral.png)", ""]
    if not available("matplotlib"):
        L += [f"Pictures are not drawn: they need matplotlib ({install_hint('matplotlib')}).", ""]
    L += ["## Performance profiles", "",
          "Dolan-More: the fraction of problems a backend solves (success as above) within `tau` times the fastest "
          "successful time on that problem; problems nobody solved are left out. A problem is a (grasp, analysis) "
          "pair, for the pyramids a (grasp, analysis, cone model) triple.", ""]
    for exact, name in ((True, "profile_exact.png"), (False, "profile_polyhedral.png")):
        if plot_profiles(prog, out / name, exact=exact):
            L += [f"![performance profile]({name})", ""]
    fails = [r for r in rows if r["success"] is False]
    if fails:
        L += ["## Failures by status", ""]
        body = [[f"`{b}`", s, st, len(g)] for (b, s, st), g in sorted(_group(fails, "backend", "setting",
                                                                                 "status").items())]
        L += _table(["backend", "setting", "status", "count"], body) + [""]
    unsup = sum(r["status"] == "unsupported" for r in rows)
    if unsup:
        L += [f"{unsup} rows `unsupported` (pyramids with k < 6 facets on soft contacts).", ""]
    path = out / "report.md"
    path.write_text("\n".join(L))
    return path


# ============================================================================ command line
def add_bench_parser(subparsers: Any) -> argparse.ArgumentParser:
    """Add ``graspopt bench`` to an ``argparse`` subparsers object (handler: :func:`bench`)."""
    p: argparse.ArgumentParser
    p = subparsers.add_parser("bench", help="benchmark every backend on the problem suites (CSV, Markdown, PNG)",
                              description=__doc__.split("\n\n")[0])
    p.add_argument("--suite", default="sampled", help="'sampled' (problems/sampled of a graspopt checkout), a folder with "
                   "<class>.jsonl files, or 'random' (seeded random grasps on problems/meshes)")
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
