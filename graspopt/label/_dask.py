"""Labelling on an existing Dask distributed cluster (the ``dask`` extra: ``pip install "graspopt[dask]"``).

The workers must import the same graspopt and read the mesh files at the paths the client gives (a
shared file system); the grasp rows come back to the client, which writes every output file.  A
cluster started here from an address is closed at the end; a ``distributed.Client`` passed in is left
open.
"""

from __future__ import annotations

from typing import Any, Iterator, Sequence

from .._optional import require
from ..errors import GraspInputError
from ._executors import lost
from ._task import MeshJob, MeshOutcome, quiet_label_mesh

FEATURE = "labelling on a Dask cluster"


def check_scheduler(scheduler: Any) -> Any:
    """``scheduler`` if it is an address (``"tcp://host:port"``) or a client-like object; the
    ``distributed`` package is required either way."""
    if isinstance(scheduler, str):
        if "://" not in scheduler:
            raise GraspInputError(f"scheduler: expected an address like 'tcp://host:8786', got {scheduler!r}")
    elif not (hasattr(scheduler, "submit") and hasattr(scheduler, "map")):
        raise GraspInputError(f"scheduler: expected an address or a distributed.Client, got "
                              f"{type(scheduler).__name__}")
    require("distributed", FEATURE, verb="needs")
    return scheduler


def dask_cluster(jobs: Sequence[MeshJob], scheduler: Any) -> Iterator[MeshOutcome]:
    """Every job as one Dask task, outcomes in completion order."""
    distributed = require("distributed", FEATURE, verb="needs")
    own = isinstance(scheduler, str)
    client = distributed.Client(scheduler) if own else scheduler
    futures: list[Any] = []
    try:
        futures = client.map(quiet_label_mesh, list(jobs), pure=False)
        job_of = {f.key: job for f, job in zip(futures, jobs)}
        for fut in distributed.as_completed(futures):
            try:
                yield fut.result()
            except Exception as exc:   # the worker died or the task could not run
                yield lost(job_of[fut.key], exc)
    finally:
        unfinished = [f for f in futures if not f.done()]
        if unfinished:
            client.cancel(unfinished)
        if own:
            client.close()
