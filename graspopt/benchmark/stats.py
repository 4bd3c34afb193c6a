"""Statistics of benchmark rows: shifted geometric means, performance profiles, polyhedral errors."""

from __future__ import annotations

from typing import Any, Optional

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .constants import API, REFERENCE_LP, SHIFT, Row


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


def group_rows(rows: list[Row], *keys: str) -> dict[tuple[Any, ...], list[Row]]:
    out: dict[tuple[Any, ...], list[Row]] = {}
    for r in rows:
        out.setdefault(tuple(r[k] for k in keys), []).append(r)
    return out


def column(rows: list[Row], key: str) -> NDArray[np.float64]:
    return np.array([r[key] for r in rows], dtype=float)


def nan_median(x: ArrayLike) -> float:
    a = np.asarray(x, dtype=float)
    a = a[~np.isnan(a)]
    return float(np.median(a)) if a.size else np.nan


def nan_max(x: ArrayLike) -> float:
    a = np.asarray(x, dtype=float)
    a = a[~np.isnan(a)]
    return float(a.max()) if a.size else np.nan


def time_stats(rows: list[Row], time_limit: float = 1.0) -> dict[str, float]:
    """Success rate, shifted geometric mean time (failures at ``time_limit``) and median time."""
    rows = [r for r in rows if r["success"] is not None]
    ok = np.array([bool(r["success"]) for r in rows])
    t = np.where(ok, column(rows, "time_s"), time_limit) if rows else np.array([])
    return {"n": len(rows), "success": float(ok.mean()) if rows else np.nan, "shgeom": shifted_geometric_mean(t),
            "median": nan_median(column(rows, "time_s")[ok]) if ok.any() else np.nan}


def cone_sort_key(spec: str) -> tuple[str, int]:
    """``"inner-8"`` -> ``("inner", 8)`` (pyramids sorted by kind, then edge count)."""
    kind, _, k = spec.partition("-")
    return (kind, int(k) if k else 0)


def polyhedral_errors(rows: list[Row], solver: Optional[str] = None) -> dict[str, dict[str, Any]]:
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
        counts = group_rows(api, "solver")
        solver = REFERENCE_LP if (REFERENCE_LP,) in counts else max(counts, key=lambda k: len(counts[k]),
                                                                    default=(None,))[0]
    out = {}
    for (spec,), g in group_rows([r for r in api if r["solver"] == solver], "cones").items():
        fc = [r for r in g if r["analysis"] == "force_closure" and r["ref_verdict"] != "" and r["verdict"] != ""]
        exact = np.array([r["ref_verdict"] == "True" for r in fc], dtype=bool)
        poly = np.array([r["verdict"] == "True" for r in fc], dtype=bool)
        mf = [r for r in g if r["analysis"] == "min_friction" and np.isfinite(r["ref_objective"])]
        fd = [r for r in g if r["analysis"] == "force_distribution"]
        kind, k = cone_sort_key(spec)
        out[spec] = {"kind": kind, "k": k, "solver": solver, "fc_n": len(fc),
                     "misclassified": float((exact != poly).mean()) if fc else np.nan,
                     "false_negative": int((exact & ~poly).sum()), "false_positive": int((~exact & poly).sum()),
                     "mu_n": len(mf), "mu_err": column(mf, "obj_error"), "dist_err": column(fd, "obj_error")}
    return out


def profile_matrix(rows: list[Row], item_keys: tuple[str, ...], nm: str) -> tuple[list[str], NDArray[np.float64]]:
    """(competitor names, time matrix) with one row per item attempted by every competitor."""
    by_item = group_rows(rows, *item_keys)
    names = sorted({r[nm] for r in rows})
    mat = []
    for g in by_item.values():
        t = {r[nm]: (r["time_s"] if r["success"] else np.inf) for r in g}
        if len(t) == len(names):  # every competitor attempted it
            mat.append([t[n] for n in names])
    return names, np.array(mat, dtype=float).reshape(-1, len(names))
