"""Many lift tests of one object: a process pool, a progress bar, each result written as it arrives.

Rows go to ``out`` (``.jsonl`` or ``.csv``) one per trial, flushed at once, so an
interrupted run keeps every finished trial; run again with the same arguments
and the trials already in the file are read back instead of simulated.
"""

from __future__ import annotations

import csv
import hashlib
import json
import os
from concurrent.futures import Future, ProcessPoolExecutor, as_completed
from dataclasses import asdict, fields, replace
from multiprocessing import get_context
from typing import Any, Iterator, Mapping, Sequence, TextIO

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .._numbers import as_float_array, as_int
from .._optional import require
from ..errors import GraspInputError
from ..mesh import ObjectMesh, as_object_mesh
from ..synthesis.gripper import ParallelJawGripper
from ._input import Checked, as_pose, checked
from .geometry import SimGeometry, sim_geometry
from .settings import BulletSetting, Schedule, SimSetting
from .trial import DENSITY, MAX_FORCE, LiftResult, simulate

_RESULT_FIELDS = [f.name for f in fields(LiftResult)]


def _poses(poses: ArrayLike) -> NDArray[np.float64]:
    P = as_float_array(poses, "poses")
    if P.ndim != 3 or P.shape[1:] != (4, 4):
        raise GraspInputError(f"poses: must have shape (n, 4, 4), got {P.shape}")
    for i, T in enumerate(P):
        as_pose(T, f"poses[{i}]")
    return P


def _tags(tags: Sequence[Mapping[str, Any]] | None, n: int) -> list[dict[str, Any]]:
    if tags is None:
        return [{} for _ in range(n)]
    if len(tags) != n:
        raise GraspInputError(f"tags: expected one mapping per pose ({n}), got {len(tags)}")
    clash = set().union(*(t.keys() for t in tags)) & set(_RESULT_FIELDS + ["index", "config", "pose"])
    if clash:
        raise GraspInputError(f"tags: names {sorted(clash)} are taken by the result's columns")
    return [dict(t) for t in tags]


def _config(geometry: SimGeometry, c: Checked) -> str:
    """A short hash of everything a trial depends on but its index (and so its pose and seed)."""
    text = repr((geometry.key, c.gripper, c.mu, c.mass, c.shake, c.seed, c.setting, c.max_force, c.density, c.up,
                 c.schedule))
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def _pose_text(pose: NDArray[np.float64]) -> str:
    return " ".join(f"{v:.17g}" for v in pose.ravel())


def _row(index: int, config: str, pose: NDArray[np.float64], tag: dict[str, Any], r: LiftResult) -> dict[str, Any]:
    return {"index": index, "config": config, **tag, **asdict(r), "pose": _pose_text(pose)}


def _result(row: Mapping[str, Any]) -> LiftResult:
    """A :class:`LiftResult` from a row read back (CSV cells are strings)."""
    def value(name: str, raw: Any) -> Any:
        if raw is None or raw == "":
            return None
        if name == "success":
            return raw if isinstance(raw, bool) else raw == "True"
        if name in ("reason", "setting", "image"):
            return str(raw)
        if name in ("contacts_closed", "contacts_end"):
            return int(raw)
        return float(raw)
    return LiftResult(**{name: value(name, row.get(name)) for name in _RESULT_FIELDS})


def _read(out: str) -> Iterator[dict[str, Any]]:
    with open(out, newline="") as fh:
        if out.endswith(".csv"):
            yield from csv.DictReader(fh)
        else:
            yield from (json.loads(line) for line in fh if line.strip())


def _header(out: str) -> list[str] | None:
    if not out.endswith(".csv") or not os.path.exists(out) or os.path.getsize(out) == 0:
        return None
    with open(out, newline="") as fh:
        return next(csv.reader(fh), None)


class _Writer:
    """Appends one row per trial to a CSV or JSONL file, flushed after each row."""

    def __init__(self, out: str, columns: list[str]) -> None:
        header = _header(out)
        if header is not None and header != columns:
            raise GraspInputError(f"out: {out!r} has the columns {header}, not {columns} (other tags?)")
        self._fh: TextIO = open(out, "a", newline="")
        self._w = csv.DictWriter(self._fh, fieldnames=columns) if out.endswith(".csv") else None
        if self._w is not None and header is None:
            self._w.writeheader()

    def write(self, row: dict[str, Any]) -> None:
        if self._w is not None:
            self._w.writerow(row)
        else:
            self._fh.write(json.dumps(row) + "\n")
        self._fh.flush()

    def close(self) -> None:
        self._fh.close()


def _trial(geometry: SimGeometry, c: Checked) -> LiftResult:
    return simulate(geometry, c)


def lift_tests(obj: ObjectMesh | Any, poses: ArrayLike, gripper: ParallelJawGripper | None = None, mu: float = 0.5,
               mass: float | None = None, shake: bool = True, seed: int = 0,
               setting: str | SimSetting | BulletSetting | None = None, *, max_force: float = MAX_FORCE,
               density: float = DENSITY, up: ArrayLike = (0.0, 0.0, 1.0), schedule: Schedule | None = None,
               cache_dir: str | os.PathLike[str] | None = None, workers: int = 1,
               out: str | os.PathLike[str] | None = None, tags: Sequence[Mapping[str, Any]] | None = None,
               progress: bool = False, engine: str = "mujoco") -> list[LiftResult]:
    """:func:`~graspopt.sim.lift_test` of each pose in ``poses`` (shape ``(n, 4, 4)``), in pose order.

    Trial ``i`` uses shake seed ``seed + i``; a trial's result does not depend on
    ``workers``.  The object's collision geometry is computed once, here.

    Parameters
    ----------
    obj, gripper, mu, mass, shake, setting, max_force, density, up, schedule, cache_dir, engine
        As for :func:`~graspopt.sim.lift_test`.
    poses : array (n, 4, 4)
    seed : int
    workers : int
        Processes (``1``: in this process).  Workers are spawned, so a script
        calling this needs the ``if __name__ == "__main__":`` guard.
    out : str or PathLike, optional
        ``.jsonl`` or ``.csv`` file: one row per trial (``index``, ``config``, the
        ``tags``, the result's fields, the pose as 16 numbers), appended and
        flushed as each trial ends.  ``config`` hashes the object's geometry and
        every argument but the poses (the setting names the engine): rows with this call's ``config`` and a
        trial's index and pose are read back, not rerun, so one file can collect the
        trials of several objects and settings (with the same tag names).
    tags : sequence of mappings, optional
        Extra columns for each pose's row.
    progress : bool
        Show a progress bar (tqdm).

    Returns
    -------
    list of LiftResult
    """
    P = _poses(poses)
    c = checked(np.eye(4), gripper, mu, mass, shake, seed, setting, None, max_force, density, up, schedule, engine)
    require(c.engine, "graspopt.sim")
    workers = as_int(workers, "workers", 1)
    row_tags = _tags(tags, len(P))
    geometry = sim_geometry(as_object_mesh(obj), cache_dir)
    jobs = {i: replace(c, pose=P[i], seed=c.seed + i) for i in range(len(P))}
    config = _config(geometry, c)
    results: dict[int, LiftResult] = {}
    path = None if out is None else os.fspath(out)
    if path is not None and os.path.exists(path):
        for row in _read(path):
            i = int(row["index"])
            if row.get("config") == config and i in jobs and row.get("pose") == _pose_text(P[i]):
                results[i] = _result(row)
    todo = [i for i in jobs if i not in results]
    columns = ["index", "config", *sorted(set().union(*(t.keys() for t in row_tags))), *_RESULT_FIELDS, "pose"]
    writer = None if path is None else _Writer(path, columns)
    try:
        for i, r in _execute(geometry, jobs, todo, workers, progress, len(results)):
            results[i] = r
            if writer is not None:
                writer.write(_row(i, config, P[i], row_tags[i], r))
    finally:
        if writer is not None:
            writer.close()
    return [results[i] for i in range(len(P))]


def _execute(geometry: SimGeometry, jobs: dict[int, Checked], todo: list[int], workers: int, progress: bool,
             done: int) -> Iterator[tuple[int, LiftResult]]:
    from tqdm import tqdm

    bar = tqdm(total=len(jobs), initial=done, disable=not progress, unit="trial")
    try:
        if workers == 1 or len(todo) <= 1:
            for i in todo:
                yield i, _trial(geometry, jobs[i])
                bar.update(1)
            return
        with ProcessPoolExecutor(max_workers=workers, mp_context=get_context("spawn")) as pool:
            futures: dict[Future[LiftResult], int] = {pool.submit(_trial, geometry, jobs[i]): i for i in todo}
            for f in as_completed(futures):
                yield futures[f], f.result()
                bar.update(1)
    finally:
        bar.close()
