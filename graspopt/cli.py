"""The ``graspopt`` command.

Exit codes: 0 success; 1 an analysis failed or a problem file's expectation was not met; 2 a user error
(bad option, missing or unreadable file, bad output path, missing optional package), reported in one
line on stderr; 130 interrupted (Ctrl-C), with no partial output file left behind.

The ``synthesize`` sub-command is in :mod:`graspopt._cli_synthesize`, ``label`` in
:mod:`graspopt.label._cli`, ``bench`` in :mod:`graspopt.benchmark.cli` and ``evaluate-poses`` in
:mod:`graspopt.poses._cli`; their names are found here too.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import warnings
from typing import TYPE_CHECKING, Any, NoReturn, Sequence, TextIO

import numpy as np

from ._cli_synthesize import (FINGER_OBJECTIVES, PARALLEL_OBJECTIVES, _fmt, _run_synthesis, add_synthesize_parser,
                              synthesize)
from ._files import atomic_write, check_output_file, check_output_folder
from ._interrupt import interrupts_repeat
from .errors import GraspInputError, MissingDependency, SolverError

if TYPE_CHECKING:
    from .problemfile import CheckResult, SolveReport


class _Formatter(argparse.ArgumentDefaultsHelpFormatter):
    """Shows ``(default: X)`` for every option with a value default; help texts of options without one
    say what happens instead."""

    def _get_help_string(self, action: argparse.Action) -> str:
        text = action.help or ""
        d = action.default
        if d is None or d is False or d is argparse.SUPPRESS or "(default" in text or not action.option_strings:
            return text
        return text + " (default: %(default)s)"


class _Parser(argparse.ArgumentParser):
    """Argument errors in one line (no usage dump), exit 2."""

    def error(self, message: str) -> NoReturn:
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


# ---------------------------------------------------------------------------------------------- demo

def demo(args: argparse.Namespace) -> int:
    """Analyse the built-in example grasps and print a table (optionally JSON)."""
    from . import distribute_forces, force_closure, min_friction
    from .examples import examples

    rows = []
    for ex in examples():
        g = ex.grasp
        fc = force_closure(g, backend=args.backend)
        mf = min_friction(g, backend=args.backend)
        wrench = np.zeros(g.wrench_dim)
        wrench[2 if g.dim == 3 else 1] = -9.81 * 0.2  # a 200 g object under gravity
        dist = distribute_forces(g, wrench, objective="min_max_normal", max_normal_force=50.0,
                                 backend=args.backend)
        rows.append({
            "name": ex.name, "m": g.m, "models": sorted(set(g.models)), "force_closure": fc.is_force_closure,
            "margin": fc.margin, "mu_star": mf.mu, "mu_lower": mf.lower, "expected": ex.expected,
            "holds_200g": dist.feasible,
            "max_normal_force_N": float(dist.normal_forces.max()) if dist.normal_forces is not None else None,
            "forces_N": dist.forces.tolist() if dist.forces is not None else None,
            "certificate": None if fc.certificate is None else fc.certificate.tolist(),
        })
    head = f"{'grasp':<52} {'FC':>5} {'margin':>8} {'mu*':>8} {'200 g: max f_n [N]':>19}"
    print(head)
    print("-" * len(head))
    for r in rows:
        hold = _fmt(r["max_normal_force_N"]) if r["holds_200g"] else "cannot hold"
        print(f"{r['name']:<52} {str(r['force_closure']):>5} {_fmt(r['margin']):>8} "
              f"{_fmt(r['mu_star']):>8} {hold:>19}")
    print("\nexact second-order friction cones, Clarabel; every verdict checked in numpy "
          "(witness forces or a separating wrench).")
    if args.json:
        atomic_write(args.json, lambda fh: json.dump(rows, fh, indent=2, default=float))
        print(f"wrote {args.json}")
    return 0


def demo_all(args: argparse.Namespace) -> int:
    """The default job: the analysis table, then both synthesis pipelines on the built-in mesh."""
    from ._optional import available, install_hint

    check_output_folder(args.out_dir, "--out-dir")
    if args.json:
        check_output_file(args.json, "--json")
    demo(args)
    os.makedirs(args.out_dir, exist_ok=True)
    from .examples import bottle_mesh

    mesh = bottle_mesh()
    plots = available("matplotlib")
    if not plots:
        print(f"\n(pictures skipped: they need matplotlib: {install_hint('matplotlib')})")

    def out(name: str) -> str:
        return os.path.join(args.out_dir, name)
    print(f"\nantipodal parallel-jaw grasps on the built-in mesh ({os.path.basename(mesh)}, a 21 cm bottle "
          "standing on a table):")
    if available("fcl"):
        _run_synthesis(mesh, fingers=None, gripper_kw={}, mu=0.5, top_k=10, seed=0, units=None, model="point",
                       objective="margin", support_plane="below", approach_cone=None, n_samples=600,
                       max_samples=None, out=out("grasps.json"), plot=out("grasps.png") if plots else None,
                       progress=False)
    else:
        print(f"skipped: collision-checked parallel-jaw synthesis needs python-fcl: {install_hint('fcl')}")
    print("\n3-finger grasps (point contacts, mu = 0.5):")
    _run_synthesis(mesh, fingers=3, gripper_kw={}, mu=0.5, top_k=5, seed=0, units=None, model="point",
                   objective="margin", support_plane=None, approach_cone=None, n_samples=600, max_samples=None,
                   out=out("hands.json"), plot=out("hands.png") if plots else None, progress=False)
    return 0


# ---------------------------------------------------------------------------------------------- solve

def _cell(v: Any) -> str:
    """A value in the ``graspopt solve`` table: booleans lower-case, floats to 10 significant digits."""
    if v is None:
        return "-"
    if isinstance(v, (bool, np.bool_)):
        return str(bool(v)).lower()
    if isinstance(v, (int, np.integer)):
        return str(int(v))
    x = float(v)
    if math.isnan(x):
        return "nan"
    if math.isinf(x):
        return "inf" if x > 0 else "-inf"
    return f"{x:.10g}"


def _expected_cell(c: CheckResult) -> str:
    """An expected value and its tolerances, e.g. ``0.5 (rtol 1e-06, atol 1e-09)``."""
    tol = [f"{name} {t:.0e}" for name, t in (("rtol", c.rtol), ("atol", c.atol)) if t]
    return _cell(c.expected) + (f" ({', '.join(tol)})" if tol else "")


def solve_table(report: SolveReport) -> list[str]:
    """The lines ``graspopt solve`` prints for a :class:`~graspopt.problemfile.SolveReport`: table, summary."""
    table = []
    for r in report.rows:
        err = r.outcome.error
        value = "error: " + err.split("\n")[0][:60] if err is not None else _cell(r.value)
        verdict = "-" if r.passed is None else ("pass" if r.passed else "FAIL")
        table.append((r.outcome.path or "-", r.analysis, r.quantity or "-", value,
                      "-" if r.check is None else _expected_cell(r.check), verdict))
    head = ("file", "analysis", "quantity", "value", "expected", "pass")
    widths = [min(max([len(h)] + [len(t[k]) for t in table]), 60) for k, h in enumerate(head)]

    def line(cols: Sequence[str]) -> str:
        return "  ".join(c[:w].ljust(w) for c, w in zip(cols, widths)).rstrip()

    summary = (f"{len(report.files)} file(s), {report.expectations} expectation(s): "
               f"{report.expectations - report.not_met} met, {report.not_met} not met; {report.errors} analysis "
               f"error(s); {report.seconds:.2f} s (backend {report.backend})")
    return [line(head), line(["-" * w for w in widths])] + [line(t) for t in table] + ["", summary]


def solve_files(paths: Sequence[str], backend: str | None = None, out: str | None = None,
                stream: TextIO | None = None) -> int:
    """Run problem files, print the table to ``stream`` (stdout) and optionally write the JSON results.

    Returns the exit status: 0 when every expectation is met and no analysis
    failed, 1 otherwise.  Malformed files raise
    :class:`~graspopt.problemfile.ProblemFileError` before anything runs.
    """
    from .problemfile import run_files

    stream = sys.stdout if stream is None else stream
    report = run_files(paths, backend)
    for text in solve_table(report):
        print(text, file=stream)
    if out:
        data = report.to_json()
        atomic_write(check_output_file(out, "out"), lambda fh: json.dump(data, fh, indent=1))
        print(f"wrote {out}", file=stream)
    return report.exit_status


def solve_command(args: argparse.Namespace) -> int:
    """``graspopt solve FILE... [--backend NAME] [--out results.json]`` (and ``--format``)."""
    from .problemfile import format_text

    if args.format:
        print(format_text())
        return 0
    if not args.files:
        raise GraspInputError("FILE: give one or more problem files or folders (or --format for the format)")
    if args.out:
        check_output_file(args.out, "--out")
    return solve_files(args.files, backend=args.backend, out=args.out)


def add_solve_parser(subparsers: Any) -> Any:
    """Add the ``solve`` sub-command to an ``argparse`` sub-parsers object; returns its parser."""
    p = subparsers.add_parser(
        "solve", help="run problem files (TOML; 'graspopt solve --format' prints the format) and check their "
                      "expected results",
        description="Run the analyses of graspopt problem files, print a table (file, analysis, value, expected, "
                    "pass) and exit 1 when any expected result is not met or an analysis fails (2 for a "
                    "malformed file). 'graspopt solve --format' prints the file format.")
    p.add_argument("files", nargs="*", metavar="FILE", help="problem files, or directories of *.toml files")
    p.add_argument("--format", action="store_true", help="print the problem-file format and exit")
    p.add_argument("--backend", default=None, help="solver backend (default: clarabel)")
    p.add_argument("--out", default=None, help="also write the results to this JSON file (default: no file)")
    p.set_defaults(func=solve_command)
    return p


# ---------------------------------------------------------------------------------------------- parser


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of the ``graspopt`` command (every option shows its default)."""
    from . import __version__
    from .benchmark import add_bench_parser
    from .label._cli import add_label_parser
    from .poses._cli import add_evaluate_poses_parser

    fmt = _Formatter
    parser = _Parser(prog="graspopt", formatter_class=fmt,
                     description="Grasp analysis and synthesis with exact friction cones. Run 'graspopt demo' "
                                 "for a tour on built-in examples.",
                     epilog="Exit codes: 0 ok, 1 an analysis failed or an expectation was not met, 2 user error, "
                            "130 interrupted.")
    parser.add_argument("--version", action="version", version=f"graspopt {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    p = sub.add_parser("demo", formatter_class=fmt,
                       help="analyse built-in example grasps and synthesise grasps on a built-in mesh",
                       description="Analyse the built-in example grasps (verdicts, minimum friction, forces that "
                                   "hold 200 g), then find parallel-jaw and 3-finger grasps on a built-in bottle "
                                   "mesh and write them as JSON and PNG.")
    p.add_argument("--backend", default="clarabel", help="solver backend")
    p.add_argument("--json", default=None, help="also write the analysis table to this JSON file (default: no file)")
    p.add_argument("--out-dir", default="graspopt_demo", help="folder for the demo's JSON and PNG files")
    p.set_defaults(func=demo_all)
    add_synthesize_parser(sub)
    add_label_parser(sub)
    add_solve_parser(sub)
    add_bench_parser(sub)
    add_evaluate_poses_parser(sub)
    for action in sub.choices.values():
        action.formatter_class = fmt
    return parser


def _one_line_warnings(message: Any, category: type, filename: str, lineno: int, file: Any = None,
                       line: Any = None) -> None:
    print(f"graspopt: warning: {message}", file=sys.stderr)


def main(argv: Sequence[str] | None = None) -> int:
    """Run the ``graspopt`` command; returns the exit code."""
    parser = build_parser()
    args = parser.parse_args(list(sys.argv[1:] if argv is None else argv))
    if getattr(args, "func", None) is None:
        parser.print_help()
        return 0
    old = warnings.showwarning
    warnings.showwarning = _one_line_warnings
    try:
        with interrupts_repeat():
            return int(args.func(args))
    except KeyboardInterrupt:
        print("graspopt: interrupted", file=sys.stderr)
        return 130
    except (ValueError, MissingDependency) as exc:   # GraspInputError and friends: one line, no traceback
        print(f"graspopt: error: {exc}", file=sys.stderr)
        return 2
    except OSError as exc:
        where = f"{exc.filename}: " if exc.filename else ""
        print(f"graspopt: error: {where}{exc.strerror or exc}", file=sys.stderr)
        return 2
    except SolverError as exc:
        print(f"graspopt: solver error: {exc}", file=sys.stderr)
        return 1
    finally:
        warnings.showwarning = old


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
