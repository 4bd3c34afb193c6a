"""``report.md``: the Markdown report written from ``results.csv``, section by section."""

from __future__ import annotations

import json
import os
import platform
import time
from pathlib import Path
from typing import Any, Callable, Iterable, Optional, Sequence

import numpy as np

from .._optional import available, install_hint
from .constants import ANSWER_RTOL, API, CHECK_TOL, CLASSES, MARGIN_ATOL, MU_FLOOR, SETTINGS, SHIFT, Row
from .plots import plot_polyhedral, plot_profiles
from .results import load_results
from .stats import cone_sort_key, column, group_rows, nan_max, nan_median, polyhedral_errors, time_stats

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


def _program_table(rows: list[Row], key: str, time_limit: float) -> list[str]:
    groups = group_rows(rows, key)
    stats = {k: time_stats(g, time_limit) for k, g in groups.items()}
    best = min((s["shgeom"] for s in stats.values() if np.isfinite(s["shgeom"])), default=np.nan)
    body = []
    for (name,), st in sorted(stats.items(), key=lambda kv: (-kv[1]["success"], kv[1]["shgeom"])):
        g = [r for r in groups[(name,)] if r["success"] is not None]
        body.append([f"`{name}`", st["n"], _pct(st["success"]), _us(st["shgeom"]), f"{st['shgeom'] / best:.1f}",
                     _us(st["median"]), _e(nan_median(column(g, "primal_residual"))),
                     _e(nan_max(column(g, "primal_residual"))), _e(nan_median(column(g, "cone_violation"))),
                     _e(nan_max(column(g, "cone_violation"))), _e(nan_median(column(g, "dual_residual"))),
                     _e(nan_median(column(g, "gap"))), _e(nan_max(column(g, "obj_error")))])
    return _table(["backend", "solves", "success", "shgeom [us]", "x best", "median [us]", "primal res. med",
                   "primal res. max", "cone viol. med", "cone viol. max", "dual res. med", "gap med",
                   "obj. err max"], body)


def _matrix(rows: list[Row], rkey: str, ckey: str, cell: Callable[[list[Row]], str],
            cols: Sequence[str] | None = None) -> list[str]:
    groups = group_rows(rows, rkey, ckey)
    rnames = sorted({k[0] for k in groups}, key=cone_sort_key if rkey == "cones" else None)
    cnames = list(cols) if cols is not None else sorted({k[1] for k in groups})
    body = [[f"`{rn}`"] + [cell(groups[(rn, cn)]) if (rn, cn) in groups else "-" for cn in cnames] for rn in rnames]
    return _table([rkey] + list(cnames), body)


def _api_table(rows: list[Row], key: str) -> list[str]:
    body = []
    for (name,), g in sorted(group_rows(rows, key).items()):
        g = [r for r in g if r["success"] is not None]
        st = time_stats(g)
        fb = np.mean([r["status"] == "fallback" for r in g]) if g else np.nan
        fc = [r for r in g if r["analysis"] == "force_closure" and r["verdict_error"] is not None]
        errs = {c: column([r for r in g if r["analysis"] == c and r["status"] != "fallback"], "obj_error")
                for c in CLASSES}
        body.append([f"`{name}`", st["n"], _pct(st["success"]), _pct(fb), _us(st["shgeom"]), _us(st["median"]),
                     f"{sum(r['verdict_error'] for r in fc)}/{len(fc)}", _e(nan_max(errs["force_closure"])),
                     _e(nan_median(errs["min_friction"])), _e(nan_max(errs["min_friction"])),
                     _e(nan_max(errs["force_distribution"])), _e(nan_max(errs["wrench_resistance"]))])
    return _table(["backend", "calls", "success", "fallback", "shgeom [us]", "median [us]", "FC verdict wrong",
                   "margin err max", "mu* err med", "mu* err max", "sum f_n err max", "resistance err max"], body)


def _success_rate(rows: list[Row]) -> str:
    return _pct(np.mean([bool(r["success"]) for r in rows]))


def _write_meta(out: Path, source: Optional[str], command: Optional[str], time_limit: float) -> dict[str, Any]:
    """``meta.json`` updated with this run's source, command, machine and time (kept across runs)."""
    meta_path = out / "meta.json"
    meta: dict[str, Any] = json.loads(meta_path.read_text()) if meta_path.exists() else {}
    meta.update({k: v for k, v in (("source", source), ("command", command)) if v})
    meta.update(machine=_machine(), time_limit=time_limit, written=time.strftime("%Y-%m-%d %H:%M:%S"))
    meta_path.write_text(json.dumps(meta, indent=1))
    return meta


def _header(meta: dict[str, Any], rows: list[Row], counts: dict[str, int], per_group: dict[str, int]) -> list[str]:
    L = ["# graspopt backend benchmark", "",
         f"Written {meta['written']} on {meta['machine']}.", "",
         f"Problems: {meta.get('source', 'see results.csv')}. Grasps per group: "
         + ", ".join(f"{g} {k}" for g, k in per_group.items()) + "; per analysis: "
         + ", ".join(f"{c} {k}" for c, k in counts.items()) + f". Rows in `results.csv`: {len(rows)}.", ""]
    if meta.get("command"):
        L += ["Regenerate (resumes; delete the folder for a fresh run):", "", "```", meta["command"], "```", ""]
    return L


def _definitions(time_limit: float) -> list[str]:
    return ["Definitions (see `graspopt/benchmark/`):", "",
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


def _exact_programs(prog: list[Row], counts: dict[str, int], per_group: dict[str, int],
                    time_limit: float) -> list[str]:
    L: list[str] = []
    for s in SETTINGS:
        sub = [r for r in prog if r["setting"] == s and r["cones"] == "exact"]
        if sub:
            L += [f"## Program solves, exact cones, `{s}` accuracy", ""] + _program_table(sub, "backend", time_limit)
            L += [""]
    sub = [r for r in prog if r["setting"] == "default" and r["cones"] == "exact" and r["success"] is not None]
    if sub:
        L += ["Success rate per problem class (`default`):", ""]
        L += _matrix(sub, "backend", "analysis", _success_rate, [c for c in CLASSES if counts[c]]) + [""]
        if len(per_group) > 1:
            L += ["Success rate per suite group (`default`, all analyses):", ""]
            L += _matrix(sub, "backend", "group", _success_rate, list(per_group)) + [""]
    return L


def _pyramid_programs(prog: list[Row], time_limit: float) -> list[str]:
    L: list[str] = []
    for s in SETTINGS:
        sub = [r for r in prog if r["setting"] == s and r["cones"] != "exact"]
        if sub:
            L += [f"## Program solves, pyramids (all k, inner and outer), `{s}` accuracy", ""]
            L += _program_table(sub, "solver", time_limit) + [""]
    sub = [r for r in prog if r["setting"] == "default" and r["cones"] != "exact" and r["success"] is not None]
    if sub:
        specs = sorted({r["cones"] for r in sub}, key=cone_sort_key)
        L += ["Success rate per pyramid (`default`):", ""]
        L += _matrix(sub, "solver", "cones", _success_rate, specs) + [""]
        L += ["Shifted geometric mean time [us] per pyramid (`default`):", ""]
        L += _matrix(sub, "solver", "cones", lambda g: _us(time_stats(g, time_limit)["shgeom"]), specs) + [""]
    return L


def _analyses(api: list[Row]) -> list[str]:
    if not api:
        return []
    L = ["## Analyses (public functions), exact cones", ""]
    L += _api_table([r for r in api if r["cones"] == "exact"], "backend") + [""]
    poly = [r for r in api if r["cones"] != "exact"]
    if poly:
        L += ["## Analyses (public functions), pyramids, per LP/QP backend (all k)", "",
              "Errors here are mostly the pyramids' own (next section), not the solvers'.", ""]
        L += _api_table(poly, "solver") + [""]
    return L


def _polyhedral_table(errors: dict[str, dict[str, Any]]) -> list[str]:
    body = []
    for spec, e in sorted(errors.items(), key=lambda kv: cone_sort_key(kv[0])):
        mu = e["mu_err"][np.isfinite(e["mu_err"])]
        body.append([spec, e["fc_n"], _pct(e["misclassified"]), e["false_negative"], e["false_positive"],
                     e["mu_n"], _e(nan_median(mu)), _e(np.percentile(mu, 90) if mu.size else np.nan), _e(nan_max(mu)),
                     int(np.isinf(e["mu_err"]).sum()), _e(nan_median(e["dist_err"]))])
    return _table(["cones", "FC problems", "verdict wrong", "false neg.", "false pos.", "mu* problems",
                   "mu* err med", "mu* err p90", "mu* err max", "mu* finite/inf flips", "sum f_n err med"], body)


def _polyhedral_by_model(api: list[Row], solver: str) -> list[str]:
    poly_api = [r for r in api if r["solver"] == solver and r["cones"] != "exact" and r["success"] is not None]
    models = sorted({r["models"] for r in poly_api})
    L: list[str] = []
    fc = [r for r in poly_api if r["analysis"] == "force_closure" and r["verdict_error"] is not None]
    if fc and len(models) > 1:
        L += ["Force-closure verdicts wrong, per contact model:", ""]
        L += _matrix(fc, "cones", "models", lambda g: _pct(np.mean([r["verdict_error"] for r in g])), models)
        L += [""]
    mf = [r for r in poly_api if r["analysis"] == "min_friction" and np.isfinite(r["obj_error"])]
    if mf and len(models) > 1:
        L += ["Median relative mu* error, per contact model:", ""]
        L += _matrix(mf, "cones", "models", lambda g: _e(nan_median(column(g, "obj_error"))), models) + [""]
    return L


def _polyhedral(rows: list[Row], api: list[Row], out: Path) -> list[str]:
    errors = polyhedral_errors(rows)
    if not errors:
        return []
    solver = next(iter(errors.values()))["solver"]
    L = ["## Exact against polyhedral cones", "",
         f"Answers of the pyramid models (solved by `{solver}`) against the exact cones. Inner pyramids can only "
         "miss force closure (false negatives), outer ones only accept grasps that are not (false positives); "
         "inner mu* >= exact mu* >= outer mu*.", ""]
    L += _polyhedral_table(errors) + [""]
    L += _polyhedral_by_model(api, solver)
    if plot_polyhedral(errors, out / "polyhedral.png"):
        L += ["![exact against polyhedral](polyhedral.png)", ""]
    return L


def _profiles(prog: list[Row], out: Path) -> list[str]:
    L: list[str] = []
    if not available("matplotlib"):
        L += [f"Pictures are not drawn: they need matplotlib ({install_hint('matplotlib')}).", ""]
    L += ["## Performance profiles", "",
          "Dolan-More: the fraction of problems a backend solves (success as above) within `tau` times the fastest "
          "successful time on that problem; problems nobody solved are left out. A problem is a (grasp, analysis) "
          "pair, for the pyramids a (grasp, analysis, cone model) triple.", ""]
    for exact, name in ((True, "profile_exact.png"), (False, "profile_polyhedral.png")):
        if plot_profiles(prog, out / name, exact=exact):
            L += [f"![performance profile]({name})", ""]
    return L


def _failures(rows: list[Row]) -> list[str]:
    L: list[str] = []
    fails = [r for r in rows if r["success"] is False]
    if fails:
        L += ["## Failures by status", ""]
        body = [[f"`{b}`", s, st, len(g)] for (b, s, st), g in sorted(group_rows(fails, "backend", "setting",
                                                                                     "status").items())]
        L += _table(["backend", "setting", "status", "count"], body) + [""]
    unsup = sum(r["status"] == "unsupported" for r in rows)
    if unsup:
        L += [f"{unsup} rows `unsupported` (pyramids with k < 6 facets on soft contacts).", ""]
    return L


def write_report(out: str | os.PathLike[str], *, source: Optional[str] = None, command: Optional[str] = None,
                 time_limit: float = 1.0) -> Path:
    """Write ``report.md`` and the PNGs in ``out`` from its ``results.csv`` (all rows, all runs)."""
    out = Path(out)
    rows = load_results(out)
    meta = _write_meta(out, source, command, time_limit)
    prog = [r for r in rows if r["setting"] in SETTINGS]
    api = [r for r in rows if r["setting"] == API]
    counts = {c: len({r["problem"] for r in rows if r["analysis"] == c}) for c in CLASSES}
    per_group = {g: len({r["problem"] for r in sub}) for (g,), sub in sorted(group_rows(rows, "group").items())}
    L = (_header(meta, rows, counts, per_group) + _definitions(time_limit)
         + _exact_programs(prog, counts, per_group, time_limit) + _pyramid_programs(prog, time_limit)
         + _analyses(api) + _polyhedral(rows, api, out) + _profiles(prog, out) + _failures(rows))
    path = out / "report.md"
    path.write_text("\n".join(L))
    return path
