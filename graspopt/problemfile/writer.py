"""Writing a problem file: a :class:`~graspopt.problemfile.Problem` as ``graspopt.problem/1`` TOML text."""

from __future__ import annotations

import json
import math
import os
import re
from typing import Any, cast

import numpy as np

from ..cones.models import MODELS
from .schema import FORMAT, AnalysisSpec, Problem


def _toml_str(s: str) -> str:
    if "\n" in s and "'''" not in s and not s.endswith("'") and not re.search(r"[\x00-\x08\x0b-\x1f\x7f]", s):
        return "'''\n" + s + "'''"
    return json.dumps(s, ensure_ascii=False).replace("\x7f", "\\u007f")


def _toml_float(x: float | np.floating[Any]) -> str:
    x = float(x)
    if math.isnan(x):
        return "nan"
    if math.isinf(x):
        return "inf" if x > 0 else "-inf"
    return repr(x)


def _toml_value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, np.integer)):
        return str(int(v))
    if isinstance(v, (float, np.floating)):
        return _toml_float(v)
    if isinstance(v, str):
        return _toml_str(v)
    if isinstance(v, (list, tuple, np.ndarray)):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    raise TypeError(f"cannot write {type(v).__name__} as TOML")


def _comment_lines(text: str) -> list[str]:
    return [("# " + ln).rstrip() for ln in text.splitlines()]


def dumps_problem(problem: Problem, header: str | None = None) -> str:
    """The text of a problem file for ``problem`` (see :func:`dump_problem`)."""
    out: list[str] = _comment_lines(header) + [""] if header else []
    out += _top_level_lines(problem) + _limit_lines(problem)
    for i in range(problem.grasp.m):
        out += _contact_lines(problem, i)
    for a in problem.analyses:
        out += _analysis_lines(a)
    return "\n".join(out) + "\n"


def _contact_lines(problem: Problem, i: int) -> list[str]:
    """Contact ``i``'s ``[[contacts]]`` table: the parameters its model reads, and its tangent axis if any."""
    g = problem.grasp
    md = g.models[i]
    out = ["", "[[contacts]]", f"position = {_toml_value(g.points[i].tolist())}",
           f"normal = {_toml_value(g.normals[i].tolist())}", f"mu = {_toml_float(g.mu[i])}", f"model = {_toml_str(md)}"]
    params = MODELS[md].parameters
    if "torsion" in params:
        out.append(f"torsion = {_toml_float(g.torsion[i])}")
    if "mu2" in params:
        out.append(f"mu2 = {_toml_float(g.mu2[i])}")
    if g.tangent is not None:   # every contact's axis (the defaults included), so the frames read back exactly
        out.append(f"tangent = {_toml_value(g.tangent[i].tolist())}")
    return out


def _top_level_lines(problem: Problem) -> list[str]:
    out = [f"format = {_toml_str(FORMAT)}", f"name = {_toml_str(problem.name)}"]
    if problem.description:
        out.append(f"description = {_toml_str(problem.description)}")
    out.append(f"reference = {_toml_value(problem.grasp.reference.tolist())}")
    if problem.wrench is not None:
        out.append(f"wrench = {_toml_value(problem.wrench)}")
    return out


def _limit_lines(problem: Problem) -> list[str]:
    if problem.max_normal_force is None and problem.hand_jacobian is None:
        return []
    out = ["", "[limits]"]
    if problem.max_normal_force is not None:
        out.append(f"max_normal_force = {_toml_value(problem.max_normal_force)}")
    if problem.hand_jacobian is not None:
        out.append("hand_jacobian = [")
        out += [f"    {_toml_value(row)}," for row in problem.hand_jacobian]
        out.append("]")
        out.append(f"joint_torque_limits = {_toml_value(problem.joint_torque_limits)}")
    return out


def _analysis_lines(a: AnalysisSpec) -> list[str]:
    """One ``[[analysis]]`` table and its ``[analysis.expect.<quantity>]`` tables, every field explicit."""
    out = ["", "[[analysis]]", f"kind = {_toml_str(a.kind)}"]
    if a.label:
        out.append(f"label = {_toml_str(a.label)}")
    out.append("cones = " + ('"exact"' if a.cones[0] == "exact" else _toml_value(list(a.cones))))
    if a.tol is not None:
        out.append(f"tol = {_toml_float(a.tol)}")
    if a.kind == "min_friction":
        out.append(f"with_wrench = {_toml_value(a.with_wrench)}")
    if a.objective is not None:
        out.append(f"objective = {_toml_str(a.objective)}")
    if a.direction is not None:
        out.append(f"direction = {_toml_value(a.direction)}")
    for e in a.expect:
        out += ["", f"[analysis.expect.{e.quantity}]", f"value = {_toml_value(e.value)}"]
        if e.rtol is not None:
            out.append(f"rtol = {_toml_float(e.rtol)}")
            out.append(f"atol = {_toml_float(cast(float, e.atol))}")   # set together with rtol
        out.append(f"source = {_toml_str(e.source)}")
        for k in ("derivation", "citation", "solver", "note"):
            if getattr(e, k):
                out.append(f"{k} = {_toml_str(getattr(e, k))}")
    return out


def dump_problem(problem: Problem, path: str | os.PathLike[str], header: str | None = None) -> str:
    """Write ``problem`` as a ``graspopt.problem/1`` TOML file; returns the path.

    Every field is written explicitly (defaults expanded), so
    ``load_problem(dump_problem(p, f)) == p``.  ``header`` (optional) is
    written first as ``#`` comment lines, e.g. a derivation.  The file is
    written to a temporary name and renamed, so it is never half-written.
    """
    from .._files import atomic_write, check_output_file

    path = check_output_file(path, "path")
    text = dumps_problem(problem, header)
    atomic_write(path, lambda fh: fh.write(text))
    return path
