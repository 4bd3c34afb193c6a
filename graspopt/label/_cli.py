"""The ``graspopt label`` sub-command: :func:`graspopt.label` from the command line.

The grasp options are those of ``graspopt synthesize`` (:func:`graspopt._cli_synthesize.add_grasp_options`).
Options given on the command line override a ``--settings`` file, which overrides the defaults.  Exit
status 0 when every mesh was labelled or skipped, 1 when some failed (each one is in its status record),
2 for a user error (see :mod:`graspopt.cli`).
"""

from __future__ import annotations

import argparse
import os
from typing import Any

from .._cli_synthesize import _numbers, _positive_int, add_grasp_options
from ..errors import GraspInputError
from .schema import FORMATS


def _shown_defaults(actions: list[argparse.Action]) -> list[str]:
    """Make the defaults of ``actions`` ``None`` (so that a given option is told from a default one),
    keeping the default in the help text; returns their destinations."""
    for a in actions:
        if a.default is not None and a.help and "(default" not in a.help:
            a.help = f"{a.help} (default: {a.default})"
        a.default = None
    return [a.dest for a in actions]


def add_label_parser(subparsers: Any) -> Any:
    """Add the ``label`` sub-command to an ``argparse`` sub-parsers object; returns its parser."""
    p = subparsers.add_parser(
        "label", help="label every mesh of a folder with grasps (Parquet or JSON lines, one file per mesh)",
        description="Run the grasp synthesis of 'graspopt synthesize' on every mesh file of MESH_DIR and write "
                    "one grasp file (one row per grasp) and one status record per mesh to --out. Reruns skip "
                    "meshes already labelled with the same settings; a failing mesh is recorded and the run "
                    "goes on (exit status 1 at the end). Lengths in metres.")
    p.add_argument("mesh_dir", metavar="MESH_DIR", help="folder of mesh files (any format trimesh reads)")
    p.add_argument("--out", required=True, metavar="OUT_DIR", help="output folder (created if missing)")
    where = p.add_mutually_exclusive_group()
    where.add_argument("--workers", type=_positive_int, default=1, help="processes of a local process pool")
    where.add_argument("--scheduler", default=None, metavar="tcp://HOST:PORT",
                       help="run on this Dask cluster (needs graspopt[dask]; default: locally)")
    p.add_argument("--settings", default=None, metavar="FILE.toml|json",
                   help="grasp settings file (keys: the grasp options below with '_' for '-'; default: none)")
    p.add_argument("--format", choices=FORMATS, default=None,
                   help="grasp file format (default: parquet when pyarrow is installed, else jsonl)")
    p.add_argument("--limit", type=_positive_int, default=None, help="only the first N meshes (default: all)")
    p.add_argument("--shard", default=None, metavar="i/n",
                   help="only every n-th mesh from the i-th (0-based), to split a folder between machines "
                        "(default: all)")
    grasp = p.add_argument_group("grasp options (as for 'graspopt synthesize')")
    dests = _shown_defaults(add_grasp_options(grasp))
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=label_command, grasp_options=dests)
    return p


def _overrides(args: argparse.Namespace) -> dict[str, Any]:
    """The settings given on the command line, as :class:`LabelSettings` fields."""
    given = {d: getattr(args, d) for d in args.grasp_options if getattr(args, d) is not None}
    if given.pop("gripper", None) == "parallel":
        if "fingers" in given:
            raise GraspInputError("--fingers: give --gripper parallel or --fingers N, not both")
        given["fingers"] = None
    plane = given.get("support_plane")
    if plane is not None and plane != "below":
        given["support_plane"] = tuple(_numbers(plane, 6, "--support-plane"))
    if "approach_cone" in given:
        given["approach_cone"] = tuple(_numbers(given["approach_cone"], 4, "--approach-cone"))
    return given


def label_command(args: argparse.Namespace) -> int:
    """``graspopt label MESH_DIR --out OUT_DIR ...``: label the meshes, print a summary."""
    from .run import label
    from .settings import LabelSettings

    if not os.path.isdir(args.mesh_dir):
        raise GraspInputError(f"MESH_DIR: no such folder: {args.mesh_dir!r}")
    base = LabelSettings() if args.settings is None else LabelSettings.load(args.settings)
    settings = base.replace(**_overrides(args))
    summary = label(args.mesh_dir, args.out, settings=settings, workers=args.workers, scheduler=args.scheduler,
                    limit=args.limit, shard=args.shard, progress=not args.quiet, format=args.format)
    print(f"{summary.done} mesh(es) labelled, {summary.skipped} up to date, {summary.failed} failed; "
          f"{summary.grasps} grasps in {summary.wall_time:.1f} s ({summary.grasps_per_second:.1f} grasps/s); "
          f"{summary.format} files in {summary.out_dir}")
    if summary.stage_fractions:
        print("time: " + ", ".join(f"{k} {100 * v:.0f}%" for k, v in summary.stage_fractions.items()))
    for name, error in summary.failures:
        print(f"failed: {name}: {error.splitlines()[0] if error else ''}")
    return 1 if summary.failed else 0
