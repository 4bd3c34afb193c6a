"""One mesh of a labelling run, as it runs in a worker (this process, a pool process or a Dask worker).

:func:`label_mesh` takes a picklable :class:`MeshJob` and returns a picklable :class:`MeshOutcome`: the
grasp rows or the error.  It never raises for a bad mesh (anything an ``Exception`` covers is recorded),
so one broken file cannot stop a run; the driver (:mod:`graspopt.label.run`) writes the files.
"""

from __future__ import annotations

import math
import time
import traceback
from dataclasses import dataclass, field
from typing import Any

from .schema import grasp_rows
from .settings import LabelSettings

#: ``SynthesisResult.stats`` timing key -> stage of the labelling timings
STAGES = {"time_rays": "sampling", "time_collision": "collision", "time_scoring": "scoring",
          "time_sampling": "sampling", "time_local_search": "local_search"}


@dataclass(frozen=True)
class MeshJob:
    """A mesh to label: its path (as the workers see it), its name in the outputs and the settings."""

    path: str
    name: str
    settings: LabelSettings
    sha256: str | None = None


@dataclass(frozen=True)
class MeshOutcome:
    """What labelling one mesh gave: rows (``status == "ok"``) or the error (``"failed"``).

    ``timings`` holds seconds per stage: ``load`` (reading and repairing the mesh), the synthesis
    stages (:data:`STAGES`), ``synthesis_other`` (the rest of the synthesis: ranking, suppression)
    and ``total``.
    """

    name: str
    status: str
    rows: tuple[dict[str, Any], ...] = ()
    mesh_sha256: str | None = None
    error: str | None = None
    traceback: str | None = None
    reason: str = ""
    notes: tuple[str, ...] = ()
    timings: dict[str, float] = field(default_factory=dict)


def synthesize(obj: Any, s: LabelSettings) -> Any:
    """Run the synthesis pipeline of ``s`` on ``obj`` exactly as ``graspopt synthesize`` does."""
    from ..synthesis import ParallelJawGripper, synthesize_antipodal, synthesize_multifinger

    if s.fingers is not None:
        return synthesize_multifinger(obj, s.fingers, mu=s.mu, model=s.model, objective=s.objective,
                                      top_k=s.top_k, seed=s.seed)
    plane: Any = s.support_plane
    if isinstance(plane, tuple):
        plane = (plane[:3], plane[3:])
    cone = None if s.approach_cone is None else (s.approach_cone[:3], math.radians(s.approach_cone[3]))
    gripper = ParallelJawGripper(max_width=s.max_width, min_width=s.min_width)
    return synthesize_antipodal(obj, gripper, mu=s.mu, top_k=s.top_k, seed=s.seed, rank_by=s.objective,
                                support_plane=plane, approach_cone=cone, n_samples=s.n_samples,
                                max_samples=s.max_samples)


def _timings(stats: dict[str, Any], load: float, total: float) -> dict[str, float]:
    out = {"load": load}
    for key, stage in STAGES.items():
        if key in stats:
            out[stage] = out.get(stage, 0.0) + float(stats[key])
    synth = float(stats.get("time_total", total - load))
    out["synthesis_other"] = max(0.0, synth - sum(v for k, v in out.items() if k != "load"))
    out["total"] = total
    return out


def _short_traceback(exc: BaseException, frames: int = 4) -> str:
    """The exception's last ``frames`` frames, one line each (``file:line in function``)."""
    tb = traceback.extract_tb(exc.__traceback__)[-frames:]
    return "\n".join(f"{f.filename}:{f.lineno} in {f.name}" for f in tb)


def label_mesh(job: MeshJob) -> MeshOutcome:
    """Load ``job.path``, synthesise its grasps and return the rows (or the error, never raised)."""
    from ..mesh import ObjectMesh

    t0 = time.perf_counter()
    sha = job.sha256
    try:
        obj = ObjectMesh.load(job.path, units=job.settings.units)
        sha = obj.sha256
        t_load = time.perf_counter() - t0
        result = synthesize(obj, job.settings)
        rows = grasp_rows(result, job.name, job.settings.hash)
    except Exception as exc:   # a bad mesh of any kind is recorded, the run goes on
        return MeshOutcome(name=job.name, status="failed", mesh_sha256=sha, error=f"{type(exc).__name__}: {exc}",
                           traceback=_short_traceback(exc), timings={"total": time.perf_counter() - t0})
    total = time.perf_counter() - t0
    return MeshOutcome(name=job.name, status="ok", rows=tuple(rows), mesh_sha256=sha, reason=result.reason,
                       notes=tuple(obj.notes), timings=_timings(result.stats, t_load, total))


def quiet_label_mesh(job: MeshJob) -> MeshOutcome:
    """:func:`label_mesh` in a worker that has no initializer (Dask): :func:`start_worker` first."""
    start_worker()
    return label_mesh(job)


def start_worker() -> None:
    """Pool initializer: import what every mesh needs (so that the first mesh's ``load`` time is its
    own), and silence the mesh repair and units warnings, which each status record has in ``notes``."""
    import warnings

    import trimesh  # noqa: F401

    from .. import synthesis  # noqa: F401
    from ..mesh import MeshRepairWarning, MeshUnitsWarning

    warnings.simplefilter("ignore", MeshRepairWarning)
    warnings.simplefilter("ignore", MeshUnitsWarning)
