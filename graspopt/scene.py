"""3-D scenes of grasps as :class:`trimesh.Scene`: look at them in a notebook, or export them (GLB, glTF).

* :func:`grasp_scene` -- a :class:`~graspopt.Grasp`: contacts, normals, friction cones.
* :func:`synthesized_grasp_scene` -- one :class:`~graspopt.SynthesizedGrasp`: the
  same, plus the gripper's jaw and palm boxes at the grasp's pose (parallel-jaw
  grasps) or a sphere at each fingertip (multi-finger grasps).
* :func:`result_scene` -- the best grasps of a :class:`~graspopt.SynthesisResult`
  on their object mesh.

``SynthesizedGrasp.scene()`` and ``SynthesisResult.scene()`` call these.  In a
notebook ``scene.show()`` opens an interactive viewer; ``scene.export("grasps.glb")``
writes a file any glTF viewer (or Blender) opens.

What is drawn, with the conventions of :mod:`graspopt.grasp` (outward normals,
fingers push, metres):

``object``
    The object mesh, light grey and semi-transparent.
``<prefix>cone<i>``
    The friction cone of contact ``i``: an open cone (no base) with its apex
    at the contact, its axis along ``-normal`` (into the object, the
    direction the finger pushes) and half-angle ``atan(mu)`` (elliptic
    contacts: the elliptic cone, semi-axes ``mu`` along ``t1`` and ``mu2``
    along ``t2`` per unit normal force); its height is 8 % of the object
    size, or of four times the grasps' spread when that is smaller
    (``/ max(mu, mu2)`` when that exceeds 1, so that wide cones keep a
    bounded radius).  Frictionless contacts (``mu = 0``) get none.
``<prefix>normals``
    The outward normals as line segments from the contacts (a
    :class:`trimesh.path.Path3D`), 60 % of the cone height long.
``<prefix>jaw1``, ``<prefix>jaw2``, ``<prefix>palm``
    Parallel-jaw grasps: the gripper's boxes
    (:meth:`~graspopt.ParallelJawGripper.boxes`) moved by the grasp's ``pose``.
``<prefix>fingertip<i>``
    Multi-finger grasps: a sphere touching the surface at contact ``i`` from
    outside (centre at ``point + r * normal``).

``<prefix>`` is empty for a single grasp and ``grasp<k>/`` (``k`` from 0, best
first) in a result's scene.  Every grasp has its own colour; transparent parts
use glTF blending, so they stay transparent in exported files.

Only trimesh (a core dependency) is needed, imported when a scene is built.
"""

from __future__ import annotations

import os
from numbers import Integral, Real
from typing import TYPE_CHECKING, Any, Iterable, Optional, cast

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .errors import GraspInputError
from ._numbers import as_float
from ._cone_drawing import CONE_SEGMENTS, cone_height, cone_mesh, cone_rim, drawn_coefficients, drawn_frames, \
    fan_faces
from .grasp import Grasp

if TYPE_CHECKING:
    import trimesh

    from .mesh import ObjectMesh
    from .synthesis.gripper import ParallelJawGripper
    from .synthesis.results import SynthesisResult, SynthesizedGrasp

__all__ = ["grasp_scene", "synthesized_grasp_scene", "result_scene", "cone_mesh", "symbol_size"]

#: Colour-blind-safe grasp colours (Okabe & Ito), in rank order (:mod:`graspopt.viz` uses them too).
GRASP_COLORS = ("#0072B2", "#D55E00", "#009E73", "#CC79A7", "#E69F00", "#56B4E9", "#000000", "#F0E442")
OBJECT_RGBA = (190, 190, 190, 90)
CONE_FRACTION = 0.08      # cone height as a fraction of the symbol size (see symbol_size)
NORMAL_FRACTION = 0.6     # normal segments as a fraction of the cone height
TIP_FRACTION = 0.022      # fingertip radius as a fraction of the symbol size


# =========================================================================== geometry
def _material(rgba: ArrayLike) -> Any:
    from trimesh.visual import TextureVisuals
    from trimesh.visual.material import PBRMaterial

    rgba = np.asarray(rgba, dtype=np.uint8)
    mode = "BLEND" if rgba[3] < 255 else "OPAQUE"
    return TextureVisuals(material=PBRMaterial(baseColorFactor=rgba, alphaMode=mode, doubleSided=True,
                                               metallicFactor=0.0, roughnessFactor=0.8))


def _rgba(color: str, alpha: int = 255) -> tuple[int, int, int, int]:
    h = color.lstrip("#")
    return int(h[0:2], 16), int(h[2:4], 16), int(h[4:6], 16), alpha


def _color(k: int) -> str:
    return GRASP_COLORS[k % len(GRASP_COLORS)]


def symbol_size(object_size: Optional[float], point_sets: Iterable[NDArray[np.float64]]) -> float:
    """Length (metres) that sets the size of cones, normals and fingertips.

    The object's size (bounding-box diagonal), but at most four times the
    largest spread (bounding-box diagonal) of the drawn grasps' contacts, so
    that small grasps on a large object keep small symbols; without an
    object, that spread (0.05 m for lone contacts).
    """
    spread = max((float(np.linalg.norm(np.ptp(np.asarray(p, dtype=float), axis=0))) for p in point_sets
                  if len(p) > 1), default=0.0)
    if object_size is None:
        return spread if spread > 0 else 0.05
    return min(float(object_size), 4.0 * spread) if spread > 0 else float(object_size)


# =========================================================================== checks
def _check_obj(obj: Any) -> Optional[ObjectMesh]:
    from .mesh import ObjectMesh

    if obj is not None and not isinstance(obj, ObjectMesh):
        raise GraspInputError(f"obj: expected an ObjectMesh or None, got {type(obj).__name__}")
    return obj


def check_mu(mu: Any) -> Optional[float]:
    """``None``, or the friction coefficient to draw cones for: a finite number >= 0."""
    if mu is None:
        return None
    real = not isinstance(mu, bool) and isinstance(mu, Real)   # a separate test, so that mypy keeps mu as Any below
    value = as_float(mu, "mu") if real else np.nan               # as_float refuses ints too large for a float
    if not real or not (np.isfinite(value) and value >= 0):
        raise GraspInputError(f"mu: must be None or a finite number >= 0, got {mu!r}")
    return value


def _spatial(grasp: Grasp) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Points and normals in 3-D (a planar grasp lies in the plane z = 0)."""
    p, n = grasp.points, grasp.normals
    if grasp.dim == 2:
        p = np.column_stack([p, np.zeros(len(p))])
        n = np.column_stack([n, np.zeros(len(n))])
    return p, n


def _object_geometry(obj: ObjectMesh) -> "trimesh.Trimesh":
    m: trimesh.Trimesh = obj.mesh.copy()
    m.visual = _material(OBJECT_RGBA)
    return m


# =========================================================================== building blocks
def _add_contacts(scene: trimesh.Scene, prefix: str, points: NDArray[np.float64], normals: NDArray[np.float64],
                  cone: tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]], size: float,
                  color: str) -> None:
    """Cones and normal segments of one grasp; ``cone`` is ``(frames, mu, mu2)`` of the drawn cones."""
    import trimesh

    frames, mu, mu2 = cone
    length = CONE_FRACTION * size
    rim, _ = cone_rim(points, frames, mu, mu2, cone_height(length, mu, mu2), CONE_SEGMENTS, closed=False)
    for k in np.flatnonzero(mu > 0):   # one small mesh per contact (a handful per grasp)
        mesh = trimesh.Trimesh(np.vstack([points[k][None], rim[k]]), fan_faces(CONE_SEGMENTS), process=False)
        mesh.visual = _material(_rgba(color, 140))
        scene.add_geometry(mesh, geom_name=f"{prefix}cone{k}", node_name=f"{prefix}cone{k}")
    from trimesh.path.entities import Line

    seg = np.stack([points, points + NORMAL_FRACTION * length * normals], axis=1)            # (m, 2, 3)
    lines = [Line(np.array([2 * i, 2 * i + 1])) for i in range(len(points))]
    path = trimesh.path.Path3D(entities=lines, vertices=seg.reshape(-1, 3), process=False,
                               colors=np.tile(np.array([_rgba("#555555")], dtype=np.uint8), (len(lines), 1)))
    scene.add_geometry(path, geom_name=f"{prefix}normals", node_name=f"{prefix}normals")


def _add_gripper(scene: trimesh.Scene, prefix: str, gripper: ParallelJawGripper, pose: NDArray[np.float64],
                 width: float, color: str) -> None:
    import trimesh

    boxes = gripper.boxes(np.array([float(width)]))[0]                           # (3, [lo, hi], 3)
    for name, (lo, hi) in zip(("jaw1", "jaw2", "palm"), boxes):
        local = np.eye(4)
        local[:3, 3] = 0.5 * (lo + hi)
        box = trimesh.creation.box(extents=hi - lo, transform=pose @ local)
        box.visual = _material(_rgba(color, 170))
        scene.add_geometry(box, geom_name=f"{prefix}{name}", node_name=f"{prefix}{name}")


def _add_fingertips(scene: trimesh.Scene, prefix: str, points: NDArray[np.float64], normals: NDArray[np.float64],
                    radius: float, color: str) -> None:
    import trimesh

    for i in range(len(points)):
        ball = trimesh.creation.icosphere(subdivisions=2, radius=radius)
        ball.apply_translation(points[i] + radius * normals[i])
        ball.visual = _material(_rgba(color, 200))
        scene.add_geometry(ball, geom_name=f"{prefix}fingertip{i}", node_name=f"{prefix}fingertip{i}")


def _add_synthesized(scene: trimesh.Scene, prefix: str, g: SynthesizedGrasp, gripper: Optional[ParallelJawGripper],
                     mu: Optional[float], size: float, color: str) -> None:
    p, n = _spatial(g.grasp)
    _add_contacts(scene, prefix, p, n, (drawn_frames(g.grasp), *drawn_coefficients(g.grasp, mu)), size, color)
    if g.pose is not None and g.width is not None:
        from .synthesis.gripper import ParallelJawGripper

        _add_gripper(scene, prefix, gripper if gripper is not None else ParallelJawGripper(),
                     np.asarray(g.pose, dtype=float), float(g.width), color)
    else:
        _add_fingertips(scene, prefix, p, n, TIP_FRACTION * size, color)


def _new_scene(obj: Optional[ObjectMesh]) -> "trimesh.Scene":
    import trimesh

    scene = trimesh.Scene()
    if obj is not None:
        scene.add_geometry(_object_geometry(obj), geom_name="object", node_name="object")
    return scene


# =========================================================================== public functions
def grasp_scene(grasp: Grasp | SynthesizedGrasp, mu: Optional[float] = None,
                obj: Optional[ObjectMesh] = None) -> "trimesh.Scene":
    """A scene of a grasp's contacts: friction cones and outward normals (and the object, if given).

    Parameters
    ----------
    grasp : Grasp
        Spatial, or planar (drawn in the plane z = 0).  A
        :class:`~graspopt.SynthesizedGrasp` is drawn by its contacts only.
    mu : float, optional
        Friction of the drawn cones; default each contact's ``mu``.
    obj : ObjectMesh, optional
        Drawn semi-transparent; it also sets the cones' size.

    Returns
    -------
    trimesh.Scene
        Geometry ``cone<i>``, ``normals`` (and ``object``).
    """
    from .synthesis.results import SynthesizedGrasp

    if isinstance(grasp, SynthesizedGrasp):
        grasp = grasp.grasp
    if not isinstance(grasp, Grasp):
        raise GraspInputError(f"grasp: expected a Grasp, got {type(grasp).__name__}")
    mu = check_mu(mu)
    obj = _check_obj(obj)
    p, n = _spatial(grasp)
    scene = _new_scene(obj)
    _add_contacts(scene, "", p, n, (drawn_frames(grasp), *drawn_coefficients(grasp, mu)),
                  symbol_size(obj.size if obj is not None else None, [p]), _color(0))
    return scene


def synthesized_grasp_scene(grasp: SynthesizedGrasp, obj: Optional[ObjectMesh] = None, *,
                            gripper: Optional[ParallelJawGripper] = None,
                            mu: Optional[float] = None) -> "trimesh.Scene":
    """A scene of one synthesised grasp: cones, normals, and the gripper's boxes or the fingertips.

    Parameters
    ----------
    grasp : SynthesizedGrasp
    obj : ObjectMesh, optional
        Drawn semi-transparent; it also sets the size of cones and fingertips.
    gripper : ParallelJawGripper, optional
        For a parallel-jaw grasp (``pose`` and ``width`` set), the gripper
        whose boxes are drawn; default ``ParallelJawGripper()``.
    mu : float, optional
        Friction of the drawn cones; default each contact's ``mu``.

    Returns
    -------
    trimesh.Scene
        Geometry ``cone<i>``, ``normals``, then ``jaw1``/``jaw2``/``palm`` or
        ``fingertip<i>`` (and ``object``).
    """
    from .synthesis.gripper import ParallelJawGripper
    from .synthesis.results import SynthesizedGrasp

    if not isinstance(grasp, SynthesizedGrasp):
        raise GraspInputError(f"grasp: expected a SynthesizedGrasp, got {type(grasp).__name__}"
                              + ("; use grasp_scene for a Grasp" if isinstance(grasp, Grasp) else ""))
    if gripper is not None and not isinstance(gripper, ParallelJawGripper):
        raise GraspInputError(f"gripper: expected a ParallelJawGripper or None, got {type(gripper).__name__}")
    mu = check_mu(mu)
    obj = _check_obj(obj)
    scene = _new_scene(obj)
    size = symbol_size(obj.size if obj is not None else None, [_spatial(grasp.grasp)[0]])
    _add_synthesized(scene, "", grasp, gripper, mu, size, _color(0))
    return scene


def _result_mesh(result: SynthesisResult, obj: Any) -> ObjectMesh:
    """The mesh to draw a result on: ``obj``, else ``result.object_mesh``, else ``result.mesh_source`` loaded."""
    from .mesh import ObjectMesh

    if obj is not None:
        return cast("ObjectMesh", _check_obj(obj))
    if isinstance(result.object_mesh, ObjectMesh):
        return result.object_mesh
    src = result.mesh_source
    if not src or not os.path.isfile(src):
        where = f"its mesh file {src!r} does not exist" if src else "it records no mesh file"
        raise GraspInputError(f"obj: the result holds no mesh and {where}; pass obj=ObjectMesh.load(...)")
    try:
        loaded = ObjectMesh.load(src, scale=float(result.mesh_scale or 1.0))
    except GraspInputError as exc:
        raise GraspInputError(f"obj: cannot load the result's mesh file {src!r} ({exc})") from None
    if result.mesh_sha256 and loaded.sha256 != result.mesh_sha256:
        raise GraspInputError(f"obj: the mesh file {src!r} has changed since the grasps were computed "
                              "(its sha256 differs); pass obj= the mesh they were computed on")
    return loaded


def _result_gripper(result: SynthesisResult) -> ParallelJawGripper:
    from .synthesis.gripper import ParallelJawGripper

    params = (result.parameters or {}).get("gripper")
    if isinstance(params, dict):
        try:
            return ParallelJawGripper(**params)
        except (TypeError, GraspInputError) as exc:
            raise GraspInputError(f"parameters.gripper: cannot rebuild the gripper ({exc})") from None
    return ParallelJawGripper()


def result_scene(result: SynthesisResult, obj: Optional[ObjectMesh] = None,
                 top: Optional[int] = None) -> "trimesh.Scene":
    """A scene of a synthesis result's best grasps on their object mesh.

    Parameters
    ----------
    result : SynthesisResult
    obj : ObjectMesh, optional
        The object.  Default: ``result.object_mesh``, else the file
        ``result.mesh_source`` (loaded with ``result.mesh_scale``; it must
        still have the recorded sha256).
    top : int, optional
        How many of the best grasps to draw (>= 1); default all.

    Returns
    -------
    trimesh.Scene
        Geometry ``object`` and, for grasp ``k`` (from 0, best first),
        ``grasp<k>/cone<i>``, ``grasp<k>/normals`` and
        ``grasp<k>/jaw1``/``jaw2``/``palm`` (with the run's gripper, from
        ``result.parameters["gripper"]``) or ``grasp<k>/fingertip<i>``.

    Raises
    ------
    GraspInputError
        ``obj: ...`` when no mesh is given and none can be found.
    """
    from .synthesis.results import SynthesisResult

    if not isinstance(result, SynthesisResult):
        raise GraspInputError(f"result: expected a SynthesisResult, got {type(result).__name__}")
    if top is not None and (isinstance(top, bool) or not isinstance(top, Integral) or top < 1):
        raise GraspInputError(f"top: must be None or an integer >= 1, got {top!r}")
    obj = _result_mesh(result, obj)
    grasps = result.grasps if top is None else result.grasps[:int(top)]
    gripper = _result_gripper(result) if any(g.pose is not None for g in grasps) else None
    scene = _new_scene(obj)
    size = symbol_size(obj.size, [_spatial(g.grasp)[0] for g in grasps])
    for k, g in enumerate(grasps):
        _add_synthesized(scene, f"grasp{k}/", g, gripper, None, size, _color(k))
    return scene
