"""The sampled suites: ``problems/sampled/<class>.jsonl`` of a graspopt checkout, one grasp per line.

Each line is one JSON object with the keys of :data:`SAMPLED_SCHEMA_KEYS`
(``problems/sampled/README.md`` describes them); conventions are those of
:mod:`graspopt.grasp`.
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .._numbers import as_float, as_float_array
from ..errors import GraspInputError
from ..grasp import Grasp
from .schema import ProblemFileError

SAMPLED_SCHEMA_KEYS = ("id", "points", "normals", "mu", "model", "torsion", "reference", "wrench", "reference_values")
REFERENCE_KEYS = ("is_force_closure", "margin", "mu_star", "min_total_normal")


@dataclass(frozen=True, eq=False)
class SampledProblem:
    """One line of a sampled suite (``problems/sampled/<class>.jsonl``).

    Attributes
    ----------
    id : str
    cls : str
        The class (file stem), e.g. ``"point4"``.
    points, normals : ndarray (m, 3)
        Contact points (metres) and outward normals on a mesh.
    mu : float or ndarray (m,)
        Friction coefficient(s).
    model : str or tuple of str
        Contact model (one for all contacts, or one per contact).
    torsion : float or ndarray (m,)
        Soft-finger torsional length(s), metres.
    reference : ndarray (3,)
        Torque reference point (the object's centre of mass).
    wrench : ndarray (6,) or None
        External wrench for the distribution reference value.
    reference_values : dict
        ``is_force_closure`` (bool), ``margin`` (float), ``mu_star`` (float,
        ``inf`` when no friction suffices) and ``min_total_normal`` (float, or
        ``None`` when the wrench cannot be balanced).
    """

    id: str
    cls: str
    points: NDArray[np.float64]
    normals: NDArray[np.float64]
    mu: Any
    model: Any
    torsion: Any
    reference: NDArray[np.float64]
    wrench: NDArray[np.float64] | None
    reference_values: dict[str, Any]

    def grasp(self) -> Grasp:
        """The :class:`~graspopt.Grasp` of this problem."""
        return Grasp.from_arrays(self.points, self.normals, mu=self.mu, model=self.model, torsion=self.torsion,
                                 reference=self.reference)


def sampled_dir() -> Path:
    """The ``problems/sampled`` folder of this checkout (or of the working directory)."""
    for cand in (Path(__file__).resolve().parents[2] / "problems" / "sampled", Path.cwd() / "problems" / "sampled"):
        if cand.is_dir():
            return cand
    raise ProblemFileError("problems/sampled", 0, "path", "no problems/sampled folder next to graspopt or in the "
                           "working directory")


def sampled_classes() -> list[str]:
    """Names of the sampled classes present (file stems of ``problems/sampled/*.jsonl``)."""
    return sorted(p.stem for p in sampled_dir().glob("*.jsonl"))


def _sampled_path(path_or_class: str | os.PathLike[str]) -> Path:
    p = Path(path_or_class)
    if p.is_file():
        return p
    if p.suffix == "" and p.parent == Path("."):
        cand = sampled_dir() / f"{p.name}.jsonl"
        if cand.is_file():
            return cand
        raise ProblemFileError(str(cand), 0, "path", f"no sampled class {p.name!r}; have {sampled_classes()}")
    raise ProblemFileError(str(p), 0, "path", "no such sampled-suite file")


def load_sampled(path_or_class: str | os.PathLike[str]) -> list[SampledProblem]:
    """Read a sampled suite: a ``.jsonl`` path, or a class name such as ``"point4"``.

    Each line is one JSON object with the keys of
    :data:`SAMPLED_SCHEMA_KEYS` (see ``problems/sampled/README.md``);
    ``"inf"`` stands for an infinite ``mu_star``.

    Raises
    ------
    ProblemFileError
        Missing file, or a line that is not JSON or lacks a field
        (``<file>:<line>: <field>: ...``).
    """
    path = _sampled_path(path_or_class)
    with open(path, encoding="utf-8") as fh:
        return [_parse_line(text, str(path), lineno) for lineno, text in enumerate(fh, 1) if text.strip()]


def _parse_line(text: str, path: str, lineno: int) -> SampledProblem:
    """One line of a suite (the class is the file stem)."""
    try:
        d = json.loads(text)
    except json.JSONDecodeError as exc:
        raise ProblemFileError(path, lineno, "(line)", f"not JSON ({exc.msg})") from None
    if not isinstance(d, dict):
        raise ProblemFileError(path, lineno, "(line)", "expected a JSON object")
    for k in SAMPLED_SCHEMA_KEYS:
        if k not in d:
            raise ProblemFileError(path, lineno, k, "missing field")
    for k in REFERENCE_KEYS:
        if k not in d["reference_values"]:
            raise ProblemFileError(path, lineno, f"reference_values.{k}", "missing field")
    try:
        reference_values = _reference_values(d["reference_values"])
        return SampledProblem(
            id=str(d["id"]), cls=Path(path).stem, points=as_float_array(d["points"], "points"),
            normals=as_float_array(d["normals"], "normals"), mu=_scalar_or_array(d["mu"], "mu"),
            model=d["model"] if isinstance(d["model"], str) else tuple(d["model"]),
            torsion=_scalar_or_array(d["torsion"], "torsion"), reference=as_float_array(d["reference"], "reference"),
            wrench=None if d["wrench"] is None else as_float_array(d["wrench"], "wrench"),
            reference_values=reference_values)
    except GraspInputError as exc:
        field, _, what = str(exc).partition(": ")
        raise ProblemFileError(path, lineno, field, what) from None
    except (TypeError, ValueError) as exc:
        raise ProblemFileError(path, lineno, "(line)", f"bad value ({exc})") from None


def _scalar_or_array(v: Any, name: str) -> Any:
    """A JSON number as it is (one value for every contact), anything else as a float array."""
    return v if type(v) in (int, float) else as_float_array(v, name)


def _number_or_inf(v: Any, name: str) -> float:
    return float(v) if v in ("inf", "-inf") else as_float(v, name)


def _reference_values(rv: dict[str, Any]) -> dict[str, Any]:
    total = rv["min_total_normal"]
    return {"is_force_closure": bool(rv["is_force_closure"]),
            "margin": _number_or_inf(rv["margin"], "reference_values.margin"),
            "mu_star": _number_or_inf(rv["mu_star"], "reference_values.mu_star"),
            "min_total_normal": None if total is None else _number_or_inf(total, "reference_values.min_total_normal")}
