"""Where the meshes of a run are labelled: in this process, in a process pool, or on a Dask cluster.

Each executor is a generator of :class:`~graspopt.label._task.MeshOutcome` in completion order, so
that the driver writes every mesh's files as soon as it is done: stopping a run (Ctrl-C, a killed
process) loses only the meshes in progress.  Closing the generator cancels what has not started.
"""

from __future__ import annotations

from typing import Iterator, Sequence

from ._task import MeshJob, MeshOutcome, label_mesh, start_worker


def lost(job: MeshJob, exc: BaseException) -> MeshOutcome:
    """The outcome of a mesh whose worker failed outside :func:`label_mesh` (a process that died)."""
    return MeshOutcome(name=job.name, status="failed", mesh_sha256=job.sha256,
                       error=f"worker failed: {type(exc).__name__}: {exc}")


def serial(jobs: Sequence[MeshJob]) -> Iterator[MeshOutcome]:
    """One mesh after the other, in this process."""
    for job in jobs:
        yield label_mesh(job)


def process_pool(jobs: Sequence[MeshJob], workers: int) -> Iterator[MeshOutcome]:
    """A pool of ``workers`` spawned processes (spawn: safe with threads and on every platform)."""
    import concurrent.futures as cf      # here, not at import: ``import graspopt`` stays light
    import multiprocessing
    ctx = multiprocessing.get_context("spawn")
    pool = cf.ProcessPoolExecutor(max_workers=workers, mp_context=ctx, initializer=start_worker)
    try:
        pending = {pool.submit(label_mesh, job): job for job in jobs}
        for fut in cf.as_completed(pending):
            try:
                yield fut.result()
            except Exception as exc:   # BrokenProcessPool: a worker died; its mesh and the rest fail
                yield lost(pending[fut], exc)
    finally:
        pool.shutdown(wait=True, cancel_futures=True)
