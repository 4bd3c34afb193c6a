"""The benchmark's pictures (matplotlib, optional): performance profiles and exact against polyhedral cones."""

from __future__ import annotations

import os
from typing import Any, Optional

import numpy as np

from .._optional import available
from .constants import FLOOR, MU_FLOOR, SETTINGS, Row
from .stats import performance_profile, profile_matrix


def plot_profiles(rows: list[Row], path: str | os.PathLike[str], *, exact: bool = True) -> Optional[str]:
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
        names, mat = profile_matrix(sub, ("problem", "analysis") if exact else ("problem", "analysis", "cones"),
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
