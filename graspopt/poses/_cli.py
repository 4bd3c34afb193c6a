"""The ``graspopt evaluate-poses`` sub-command: :func:`graspopt.evaluate_poses` on a file of poses.

Pose files (``.npy``, ``.json``, ``.csv``), one pose per entry, metres:

* 4x4 transforms: ``(N, 4, 4)`` or ``(N, 16)`` (row-major) arrays; a JSON list of nested 4x4 lists or of
  16 numbers (or ``{"poses": [...]}``); CSV rows of 16 numbers (a header row is skipped);
* ``--convention graspnet`` also reads graspnetAPI ``GraspGroup`` rows of 17 numbers ``[score, width,
  height, depth, rotation (9), translation (3), object id]`` (``GraspGroup.save_npy`` files), and JSON
  objects ``{"rotation": 3x3, "translation": 3, "depth": d}``; plain 4x4 transforms then use ``--depth``.
"""

from __future__ import annotations

import argparse
import csv
import json
import os
import time
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .._files import atomic_write, check_output_file
from ..errors import GraspInputError
from . import conventions as cv

F = NDArray[np.float64]


def _rows_from_json(data: Any) -> Any:
    if isinstance(data, dict):
        if "poses" not in data:
            raise GraspInputError("POSES: a JSON object must hold a 'poses' list")
        data = data["poses"]
    if not isinstance(data, list):
        raise GraspInputError("POSES: expected a JSON list of poses")
    if data and isinstance(data[0], dict):     # graspnet objects
        try:
            return {"rotation": [d["rotation"] for d in data], "translation": [d["translation"] for d in data],
                    "depth": [d["depth"] for d in data]}
        except (KeyError, TypeError):
            raise GraspInputError("POSES: graspnet entries need 'rotation', 'translation' and 'depth'") from None
    return data


def _rows_from_csv(path: str) -> list[list[float]]:
    rows = []
    with open(path, newline="", encoding="utf-8") as fh:
        for k, row in enumerate(csv.reader(fh)):
            if not row or all(not c.strip() for c in row):
                continue
            try:
                rows.append([float(c) for c in row])
            except ValueError:
                if k == 0:
                    continue        # a header
                raise GraspInputError(f"POSES: row {k + 1} of {path!r} is not all numbers") from None
    return rows


def read_pose_file(path: str, convention: str, depth: float = 0.02, pad_radius: float = 0.01) -> F:
    """graspopt poses (N, 4, 4) from a pose file in ``convention`` (module docstring)."""
    if not os.path.isfile(path):
        raise GraspInputError(f"POSES: no such file: {path!r}")
    ext = os.path.splitext(path)[1].lower()
    if ext == ".npy":
        data: Any = np.load(path, allow_pickle=False)
    elif ext == ".json":
        with open(path, encoding="utf-8") as fh:
            try:
                data = _rows_from_json(json.load(fh))
            except json.JSONDecodeError as exc:
                raise GraspInputError(f"POSES: {path!r} is not valid JSON ({exc.msg}, line {exc.lineno})") from None
    elif ext == ".csv":
        data = _rows_from_csv(path)
    else:
        raise GraspInputError(f"POSES: unknown file type {ext!r}; use .npy, .json or .csv")
    if isinstance(data, dict):
        if convention != "graspnet":
            raise GraspInputError("POSES: rotation/translation/depth entries need --convention graspnet")
        return cv.from_graspnet(data["rotation"], data["translation"], data["depth"], pad_radius=pad_radius)
    arr = np.asarray(data, dtype=float) if not isinstance(data, np.ndarray) else data
    if arr.ndim == 2 and arr.shape[1] == 17 and convention == "graspnet":
        return cv.from_graspnet_array(arr, pad_radius=pad_radius)
    if arr.ndim == 2 and arr.shape[1] == 16:
        arr = arr.reshape(-1, 4, 4)
    return cv.to_graspopt(arr, convention, depth=depth, pad_radius=pad_radius)


def _positive(text: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not (np.isfinite(v) and v > 0):
        raise argparse.ArgumentTypeError(f"must be positive, got {text}")
    return v


def add_evaluate_poses_parser(subparsers: Any) -> Any:
    """Add the ``evaluate-poses`` sub-command to an ``argparse`` sub-parsers object; returns its parser."""
    p = subparsers.add_parser(
        "evaluate-poses", help="label parallel-jaw gripper poses from another planner with graspopt's scores",
        description="Close a parallel-jaw gripper on MESH from every pose of POSES (from full opening; each jaw "
                    "stops at its first touch) and write one CSV row per pose: status (ok, no_contact, "
                    "collision, too_narrow), closed width, antipodal angle and the requested scores. "
                    "Lengths in metres.")
    p.add_argument("mesh", metavar="MESH", help="object mesh file (any format trimesh reads)")
    p.add_argument("poses", metavar="POSES", help="pose file: .npy, .json or .csv (see the docs)")
    p.add_argument("--convention", choices=cv.CONVENTIONS, default="graspopt", help="frame convention of POSES")
    p.add_argument("--mu", type=_positive, default=0.5, help="friction coefficient")
    p.add_argument("--out", required=True, metavar="OUT.csv", help="output CSV file")
    p.add_argument("--scores", default="force_closure",
                   help="comma-separated scores: force_closure, min_friction, epsilon, robust_contacts, robust_pose")
    p.add_argument("--robust-samples", type=int, default=32,
                   help="robust_contacts (contacts slid along the surface, friction varied) and robust_pose "
                        "(gripper pose, friction, mass properties varied, jaws closed again): samples per pose")
    p.add_argument("--seed", type=int, default=0, help="robust_contacts, robust_pose: seed of the samples")
    p.add_argument("--max-force", type=_positive, default=None,
                   help="robust_pose: each pad's largest normal force in newtons, for the weight test "
                        "(robust_pose_hold; left empty without it)")
    p.add_argument("--mass", type=_positive, default=None,
                   help="robust_pose: object mass in kg (default: 1000 kg/m^3 times the mesh volume)")
    p.add_argument("--contacts", choices=("centroid", "patch"), default="centroid",
                   help="one soft contact per pad at its patch centroid, or every patch point")
    p.add_argument("--depth", type=float, default=0.02,
                   help="graspnet 4x4 poses: how far the fingertips reach beyond the grasp point")
    p.add_argument("--max-width", type=_positive, default=0.085, help="gripper's full opening")
    p.add_argument("--min-width", type=float, default=0, help="gripper's smallest opening")
    p.add_argument("--units", default=None, help="units of the mesh file (m, cm, mm, in; default: metres)")
    p.set_defaults(func=evaluate_poses_command)
    return p


def evaluate_poses_command(args: argparse.Namespace) -> int:
    """Run ``graspopt evaluate-poses``; returns the exit status (0)."""
    from ..mesh import ObjectMesh
    from ..synthesis.gripper import ParallelJawGripper
    from .evaluate import evaluate_poses

    out = check_output_file(args.out, "--out")
    gripper = ParallelJawGripper(max_width=args.max_width, min_width=args.min_width)
    scores = tuple(s.strip() for s in args.scores.split(",") if s.strip())
    poses = read_pose_file(args.poses, args.convention, depth=args.depth, pad_radius=gripper.pad_radius)
    obj = ObjectMesh.load(args.mesh, units=args.units)
    t = time.perf_counter()
    res = evaluate_poses(obj, poses, gripper, args.mu, scores=scores, contacts=args.contacts,
                         robust_samples=args.robust_samples, seed=args.seed, max_force=args.max_force, mass=args.mass)
    dt = time.perf_counter() - t
    text = res.to_csv()
    atomic_write(out, lambda fh: fh.write(text))
    counts = ", ".join(f"{s} {int((res.status == s).sum())}" for s in ("ok", "collision", "no_contact", "too_narrow"))
    fc = f"; force closure {int(res.force_closure.sum())}" if "force_closure" in scores else ""
    ok = res.status == "ok"
    if "robust_contacts" in scores and ok.any():
        fc += f"; mean robust force closure {float(res.robust_force_closure[ok].mean()):.3f}"
    if "robust_pose" in scores and ok.any():
        fc += f"; mean pose-level robust force closure {float(res.robust_pose_force_closure[ok].mean()):.3f}"
    print(f"{len(res)} poses in {dt:.2f} s: {counts}{fc}")
    print(f"wrote {args.out}")
    return 0
