"""The problems of the benchmark: suites from files or seeded random grasps, and the variants run on them."""

from __future__ import annotations

import json
import os
import warnings
from dataclasses import dataclass, field, fields, is_dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, Iterable, Mapping, Optional, Sequence

import numpy as np
from numpy.typing import NDArray

from .._caches import lru
from .constants import CLASSES, GRAVITY, K_VALUES
from .references import reference_values

if TYPE_CHECKING:
    from ..grasp import Grasp


@dataclass(frozen=True, eq=False)
class Problem:
    """One benchmark problem: a grasp under one analysis, with reference answers.

    Attributes
    ----------
    id : str
        ``"<group>/<id in the suite>"``; the same grasp has the same id under every analysis.
    cls : str
        The analysis (one of :data:`CLASSES`).
    group : str
        The suite file the grasp comes from (e.g. ``"point4"``), or ``"random"``.
    grasp : Grasp
    wrench : ndarray
        External wrench (distribution) or direction (resistance), SI.
    ref : dict
        ``is_force_closure`` (bool), ``margin``, ``mu_star`` (``inf`` when no friction
        suffices), ``min_total_normal`` (N, ``None`` when the wrench cannot be held) and
        ``resistance``; missing wrench references are computed here (:func:`wrench_references`).
        Shared by the problems of one grasp.
    """

    id: str
    cls: str
    group: str
    grasp: Grasp
    wrench: NDArray[np.float64]
    ref: dict[str, Any] = field(default_factory=dict)

    @property
    def models(self) -> str:
        kinds = sorted(set(self.grasp.models))
        return kinds[0] if len(kinds) == 1 else "mixed"


@dataclass(frozen=True)
class Variant:
    """A backend with a cone model (``("exact", 0)``, ``("inner", k)`` or ``("outer", k)``)."""

    solver: str
    cones: tuple[str, int]

    @property
    def exact(self) -> bool:
        return self.cones[0] == "exact"

    @property
    def label(self) -> str:
        return self.solver if self.exact else f"{self.solver}@{self.cones[0]}-{self.cones[1]}"


def _float(v: Any) -> float:
    return np.inf if v in ("inf", "Infinity") else (np.nan if v is None else float(v))


def _repo_root() -> Path:
    return Path(__file__).resolve().parents[2]


def suite_dir(suite: str) -> Optional[Path]:
    """Folder of a named or given suite, if it exists.

    A folder path is taken as it is; a name (``"sampled"``) is looked up as
    ``problems/<name>`` in the working directory, its parents and the source tree.
    """
    if os.sep in suite or Path(suite).is_dir():
        return Path(suite) if Path(suite).is_dir() else None
    cwd = Path.cwd().resolve()
    cands = [base / "problems" / suite for base in (cwd, *cwd.parents, _repo_root())]
    return next((c for c in cands if c.is_dir()), None)


def _as_mapping(item: Any) -> Mapping[str, Any]:
    if isinstance(item, Mapping):
        return item
    if is_dataclass(item):
        return {f.name: getattr(item, f.name) for f in fields(item)}
    attrs: dict[str, Any] = vars(item)
    return attrs


def suite_problems(group: str, item: Any, classes: Sequence[str] = CLASSES) -> list[Problem]:
    """The :class:`Problem` of each analysis for one sampled-suite record.

    ``item`` is a JSON-lines dict or a loader's record (``graspopt.problemfile.SampledProblem``)
    with the schema's fields: ``id, points, normals, mu, model, torsion, reference, wrench,
    reference_values``.  A record without a wrench gets gravity on 200 g, and its wrench
    references are computed here.
    """
    from ..grasp import Grasp

    d = _as_mapping(item)
    g = d.get("grasp")
    g = g() if callable(g) else g
    if not isinstance(g, Grasp):
        g = Grasp.from_arrays(d["points"], d["normals"], mu=d["mu"], model=d["model"],
                              torsion=d.get("torsion", 0.0), reference=d.get("reference"))
    rv = _as_mapping(d.get("reference_values") or {})
    ref: dict[str, Any] = {"is_force_closure": bool(rv.get("is_force_closure")), "margin": _float(rv.get("margin")),
                           "mu_star": _float(rv.get("mu_star"))}
    w = d.get("wrench")
    if w is None:
        w = GRAVITY[:g.wrench_dim]
    else:
        w = np.asarray(w, dtype=float)
        ref["min_total_normal"] = None if rv.get("min_total_normal") is None else float(rv["min_total_normal"])
    if rv.get("resistance") is not None:
        ref["resistance"] = float(rv["resistance"])
    pid = f"{group}/{d.get('id')}"
    return [Problem(id=pid, cls=c, group=group, grasp=g, wrench=w, ref=ref) for c in classes]


def _read_group(path: Path) -> list[Any]:
    """Records of one suite file, through ``graspopt.problemfile.load_sampled`` when it is there."""
    try:
        from ..problemfile import load_sampled
    except ImportError:
        with open(path) as fh:
            return [json.loads(line) for line in fh if line.strip()]
    return list(load_sampled(path))


def load_suite(suite: str = "sampled", *, classes: Sequence[str] = CLASSES, n: Optional[int] = None,
               groups: Optional[Sequence[str]] = None, seed: int = 0) -> tuple[dict[str, list[Problem]], str]:
    """Problems per analysis: every grasp of the suite under each analysis in ``classes``.

    ``suite`` is ``"sampled"`` (the files ``problems/sampled/<group>.jsonl``), a folder holding
    such files, or ``"random"`` (:func:`random_suite`).  A missing suite falls back to
    ``"random"`` with a warning.  ``n`` grasps per group (file): the first ``n`` of a seeded
    permutation of the file (stable as ``n`` grows, spread over the whole file); ``groups``
    selects files by stem.

    Returns
    -------
    problems : dict
        analysis -> list of :class:`Problem`.
    source : str
        What was loaded (for the report).
    """
    if suite != "random":
        folder = suite_dir(suite)
        paths = sorted(folder.glob("*.jsonl")) if folder is not None else []
        if groups is not None:
            missing = set(groups) - {p.stem for p in paths}
            if missing:
                raise ValueError(f"--groups: no {sorted(missing)} in {folder}; have {[p.stem for p in paths]}")
            paths = [p for p in paths if p.stem in groups]
        if paths and folder is not None:   # (paths is empty without a folder)
            out: dict[str, list[Problem]] = {c: [] for c in classes}
            for path in paths:
                recs = _read_group(path)
                for i in np.random.default_rng(seed).permutation(len(recs))[:n]:
                    for prob in suite_problems(path.stem, recs[i], classes):
                        out[prob.cls].append(prob)
            shown = os.path.relpath(folder) if folder.resolve().is_relative_to(Path.cwd().resolve()) else folder
            return out, f"{shown}: {len(paths)} groups ({', '.join(p.stem for p in paths)}), " \
                        f"{'all' if n is None else n} grasps each"
        warnings.warn(f"suite {suite!r}: no <group>.jsonl files found; using seeded random grasps on "
                      "problems/meshes", stacklevel=2)
    return random_suite(classes=classes, n=20 if n is None else n, seed=seed), \
        f"random grasps on problems/meshes (seed {seed}), {20 if n is None else n} grasps"


def _mesh_paths() -> list[Path]:
    folder = suite_dir("meshes")
    if folder is not None:
        paths = sorted(folder.glob("*.obj"))
        if paths:
            return paths
    return [Path(__file__).resolve().parents[1] / "data" / "meshes" / "tm_fuze.obj"]


@lru("benchmark surface samples", 4)
def _surface_samples(seed: int
                     ) -> tuple[tuple[str, NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]], ...]:
    """(name, points, normals, centre of mass) of ~300 even surface samples per mesh."""
    from ..mesh import ObjectMesh

    out = []
    for p in _mesh_paths():
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            obj = ObjectMesh.load(p)
        pts, nrm, _ = obj.sample_surface(300, seed=seed)
        out.append((p.stem, pts, nrm, obj.center_mass))
    return tuple(out)


def random_suite(*, classes: Sequence[str] = CLASSES, n: int = 20, seed: int = 0) -> dict[str, list[Problem]]:
    """``n`` seeded random grasps on real meshes (group ``"random"``), with Clarabel reference values.

    Per grasp: a mesh from ``problems/meshes``, 2 to 8 contacts drawn from ~300 evenly
    spread surface samples, one contact model (point, soft, frictionless or a mix), ``mu``
    in [0.2, 1], torques about the centre of mass and an external wrench of gravity on
    0.1-1 kg in a random direction plus a small torque.  Every third grasp with a finite
    ``mu*`` gets ``mu`` within 0.1 % of it (a near-boundary case).  Prefix-stable in ``n``.
    """
    from ..grasp import Grasp
    from .. import min_friction

    meshes = _surface_samples(seed)
    rng = np.random.default_rng(seed)
    out: dict[str, list[Problem]] = {c: [] for c in classes}
    count = 0
    while count < n:
        name, pts, nrm, com = meshes[rng.integers(len(meshes))]
        m = int(rng.integers(2, 9))
        idx = rng.choice(len(pts), size=m, replace=False)
        kind = ("point", "soft", "frictionless", "mixed")[rng.integers(4)]
        models = list(rng.choice(["point", "soft", "frictionless"], size=m)) if kind == "mixed" else [kind] * m
        mu = float(rng.uniform(0.2, 1.0))
        direction = rng.normal(size=3)
        wrench = np.concatenate([9.81 * rng.uniform(0.1, 1.0) * direction / np.linalg.norm(direction),
                                 0.02 * rng.normal(size=3)])
        near = rng.choice([-1e-3, 1e-3])
        try:
            g = Grasp.from_arrays(pts[idx], nrm[idx], mu=mu, model=models, torsion=0.005, reference=com)
            mstar = min_friction(g).mu
            if count % 3 == 2 and np.isfinite(mstar) and mstar > 1e-3:
                g = g.with_mu(mstar * (1.0 + near))
            ref = reference_values(g, wrench)
        except Exception:  # coincident samples or an unsolvable draw: draw again
            continue
        for c in classes:
            out[c].append(Problem(id=f"random/{name}-{count:04d}", cls=c, group="random", grasp=g, wrench=wrench,
                                  ref=ref))
        count += 1
    return out


def variants(backends: Optional[Iterable[str]] = None, k_values: Sequence[int] = K_VALUES) -> list[Variant]:
    """Exact cones on every conic backend, pyramids ``(inner|outer, k)`` on every LP/QP backend.

    ``backends`` filters by solver name (``"highs"``) or by variant label (``"highs@inner-8"``).
    """
    from .. import available_backends
    from ..backends import supports_soc

    out = []
    for name in available_backends():
        if supports_soc(name):
            out.append(Variant(name, ("exact", 0)))
        else:
            out += [Variant(name, (kind, int(k))) for kind in ("inner", "outer") for k in k_values]
    if backends is not None:
        want = set(backends)
        unknown = want - {v.solver for v in out} - {v.label for v in out}
        if unknown:
            raise ValueError(f"--backends: not installed or unknown: {sorted(unknown)}; "
                             f"available: {available_backends()}")
        out = [v for v in out if v.solver in want or v.label in want]
    return out
