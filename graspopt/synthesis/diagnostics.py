"""Why a parallel-jaw search returned what it did: the rejection stages, the units check, the reason text."""

from __future__ import annotations

from typing import Any

#: object size / gripper opening outside this range suggests the mesh is not in metres
SIZE_RATIO = (0.05, 30.0)
#: stop when this many sampling rounds in a row added no distinct grasp
SATURATION = 2
#: the stages of :func:`~graspopt.synthesize_antipodal` in the order candidates meet them (the keys of
#: ``stats["rejected"]``), with what a rejection there means
STAGES = {
    "no_exit": "rays found no opposite surface within 1.5 x the gripper opening (max_width): the object is "
               "wider than the gripper there",
    "width": "pairs do not fit the gripper opening [min_width, max_width]",
    "antipodal": "pairs fail the antipodal test",
    "duplicate": "pairs duplicate better ones",
    "approach": "axes allow no approach inside approach_cone",
    "support_plane": "candidates reach below the support plane with every allowed approach",
    "collision": "candidates collide with the object for every allowed approach",
    "not_checked": "candidates were not checked",
    "suppressed": "grasps duplicate better ones",
    "below_top_k": "grasps ranked below top_k",
}
#: the stages that say something about the object and the gripper (not duplicates or the ranking cut)
PHYSICAL = ("no_exit", "width", "antipodal", "approach", "support_plane", "collision")


def units_note(size: float, max_width: float) -> str:
    """A warning text when an object of ``size`` (metres) and the gripper opening do not fit (likely units)."""
    ratio = size / max_width
    lo, hi = SIZE_RATIO
    if lo <= ratio <= hi:
        return ""
    rel = f"{ratio:.3g}x" if ratio > 1 else f"1/{1 / ratio:.3g}"
    return (f"the object is {size:.4g} m across, {rel} the gripper's {max_width:g} m opening: "
            "is the mesh in metres? (ObjectMesh.load(path, units='mm') for millimetres)")


def reason(stats: dict[str, Any], found: int, top_k: int, max_samples: int, units: str) -> str:
    """Why fewer than ``top_k`` grasps were found ("" when they were): what stopped the sampling, and
    the stage that rejected the most candidates."""
    if found >= top_k:
        return ""
    rej = {k: v for k, v in stats["rejected"].items() if v and k in PHYSICAL}
    worst = max(rej, key=lambda k: rej[k]) if rej else None
    if stats.get("saturated"):
        why = f"the last {SATURATION} sampling rounds found no new distinct grasp"
    elif stats["rounds"] * stats["n_samples"] >= max_samples:
        why = f"the sample budget max_samples={max_samples} is spent"
    else:
        why = "every candidate scored"
    head = f"found {found} of top_k={top_k} distinct grasps after {stats['samples']} surface samples ({why})"
    tail = f"; most rejections: {rej[worst]} {STAGES[worst]}" if worst else ""
    return head + tail + (f"; {units}" if units else "")
