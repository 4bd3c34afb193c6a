"""``results.csv``: writing cells, resuming after an interruption, reading rows back."""

from __future__ import annotations

import csv
import os
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from .constants import COLUMNS, Row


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


def load_results(path: str | os.PathLike[str]) -> list[Row]:
    """Rows of a ``results.csv`` (a file or its folder) as dicts with numbers parsed.

    Numeric columns become floats (empty -> NaN), ``success``/``verdict_error`` bools or
    ``None``.
    """
    path = Path(path)
    if path.is_dir():
        path = path / "results.csv"
    nums = ("m", "time_s", "solver_time_s", "iterations", "primal_residual", "cone_violation", "dual_residual",
            "gap", "farkas_violation", "objective", "ref_objective", "obj_error", "solves")
    out: list[Row] = []
    with open(path, newline="") as fh:
        r: Row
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
