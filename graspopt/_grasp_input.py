"""Validation of the per-contact inputs of :meth:`graspopt.Grasp.from_arrays` (errors name the field and contact)."""

from __future__ import annotations

from typing import Mapping, NamedTuple, Optional, Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ._numbers import as_float_array
from .cones.models import MODEL_NAMES as MODELS, MODELS as _REGISTRY
from .errors import GraspInputError

MU_ZERO = 1e-9  # friction coefficients below this are treated as exactly zero
COINCIDENT_RTOL = 1e-9
UNIT_RTOL = 1e-15      # normals all this close to unit length are kept as given (renormalising changes ulps)
TANGENT_ATOL = 1e-12   # unit tangents this close to orthogonal are kept (t . n of a projected axis rounds to ~1e-15)


class Fields(NamedTuple):
    """The validated fields of a :class:`graspopt.Grasp` and the scales measured on the way."""

    points: NDArray[np.float64]
    normals: NDArray[np.float64]
    mu: NDArray[np.float64]
    models: tuple[str, ...]
    torsion: NDArray[np.float64]
    reference: NDArray[np.float64]
    mu2: NDArray[np.float64]
    tangent: Optional[NDArray[np.float64]]
    extent: float               # max |p_ij|
    span: Optional[float]       # the largest coordinate range (None for one contact)
    reach: Optional[float]      # a bound on max |p_ij - reference_j| (None for one contact)


def _first_bad(mask: NDArray[np.bool_] | np.bool_) -> int:
    return int(np.flatnonzero(mask)[0])


def per_contact(value: ArrayLike, m: int, field: str) -> NDArray[np.float64]:
    arr = as_float_array(value, field)
    if arr.ndim == 0:
        arr = np.full(m, float(arr))
    if arr.shape != (m,):
        raise GraspInputError(f"{field}: expected a scalar or shape ({m},), got shape {arr.shape}")
    bad = ~np.isfinite(arr)
    if bad.any():
        raise GraspInputError(f"{field}[{_first_bad(bad)}]: must be finite, got {arr[bad][0]}")
    return arr


def validate_models(model: str | Sequence[str], m: int, d: int) -> tuple[str, ...]:
    """The model name per contact, each registered (and spatial-only models in 3-D only)."""
    if isinstance(model, str):
        models = (model,) * m
    else:
        try:
            models = tuple(model)
        except TypeError:
            raise GraspInputError(f"model: expected a string or a sequence of strings, got {model!r}") from None
        if len(models) != m:
            raise GraspInputError(f"model: expected {m} entries, got {len(models)}")
    if models.count(models[0]) == m:   # one model for every contact (the usual case): check it once
        _check_model(models[0], 0, d)
    else:
        for i, name in enumerate(models):
            _check_model(name, i, d)
    return models


def _check_model(name: object, i: int, d: int) -> None:
    if not isinstance(name, str) or name not in _REGISTRY:
        raise GraspInputError(f"model[{i}]: unknown contact model {name!r}; use one of {MODELS}")
    if d == 2 and _REGISTRY[name].planar is None:
        raise GraspInputError(f"model[{i}]: {name!r} contacts are spatial only (planar grasp given)")


def _model_rows(models: tuple[str, ...]) -> dict[str, NDArray[np.int64]]:
    """The contacts of each model present."""
    if models.count(models[0]) == len(models):
        return {models[0]: np.arange(len(models))}
    names = np.array(models)
    return {name: np.flatnonzero(names == name) for name in set(models)}


def _neutral(values: NDArray[np.float64], neutral: NDArray[np.float64] | float, param: str,
             rows: Mapping[str, NDArray[np.int64]]) -> NDArray[np.float64]:
    """``values`` with the contacts whose model does not read ``param`` reset to ``neutral``."""
    unused = [r for name, r in rows.items() if param not in _REGISTRY[name].parameters]
    if not unused:
        return values
    out: NDArray[np.float64] = values.copy()
    idx = np.concatenate(unused)
    out[idx] = neutral[idx] if isinstance(neutral, np.ndarray) else neutral
    return out


def tangents(tangent: ArrayLike, nrm: NDArray[np.float64]) -> NDArray[np.float64]:
    """Unit first tangent axes: ``tangent`` projected onto each contact's tangent plane."""
    m, d = nrm.shape
    if d != 3:
        raise GraspInputError("tangent: only for spatial grasps (a planar contact has one tangent)")
    t = as_float_array(tangent, "tangent")
    if t.shape != (m, 3):
        raise GraspInputError(f"tangent: expected shape ({m}, 3) like normals, got {t.shape}")
    bad = ~np.isfinite(t).all(axis=1)
    if bad.any():
        raise GraspInputError(f"tangent[{_first_bad(bad)}]: contains NaN or inf")
    size = np.sqrt((t * t).sum(axis=1))
    along = (t * nrm).sum(axis=1)
    if np.abs(size - 1.0).max() <= UNIT_RTOL and np.abs(along).max() <= TANGENT_ATOL:
        kept: NDArray[np.float64] = t.copy()   # unit and tangent already (e.g. a grasp's own): kept bit for bit
        return kept
    proj = t - along[:, None] * nrm
    plen = np.sqrt((proj * proj).sum(axis=1))
    bad = ~(plen > 1e-6 * size)
    if bad.any():
        raise GraspInputError(f"tangent[{_first_bad(bad)}]: zero or parallel to the normal (no tangent direction)")
    out: NDArray[np.float64] = proj / plen[:, None]
    return out


def check_coincident(pts: NDArray[np.float64]) -> tuple[float, float | None]:
    """Raise when two contacts coincide; returns ``max |p_ij|`` and the largest coordinate range (None for m = 1).

    In units of the extent, so that neither squares (1e-300 m apart) nor differences (1e308) leave the
    float range: points closer than 1e-9 of max(spread, extent) coincide.
    """
    m = pts.shape[0]
    extent = float(np.abs(pts).max())
    if m == 1:
        return extent, None
    u = pts / extent if extent > 0 else pts
    diff = u[:, None, :] - u[None, :, :]
    dist = np.sqrt(np.add.reduce(diff * diff, axis=2))
    span = float(np.ptp(u, axis=0).max())
    close = dist <= COINCIDENT_RTOL * max(span, 1.0)
    close[np.diag_indices(m)] = False
    if close.any():
        i, j = np.argwhere(close)[0]
        raise GraspInputError(f"points[{j}]: coincides with points[{i}]")
    return extent, span * extent


def points_normals(points: ArrayLike, normals: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Validated private copies of the points and the unit normals."""
    pts = as_float_array(points, "points")
    if pts is points or pts.base is not None:
        pts = pts.copy()  # the grasp freezes its arrays: never the caller's memory
    nrm = as_float_array(normals, "normals")
    if pts.ndim != 2 or pts.shape[1] not in (2, 3):
        raise GraspInputError(f"points: expected shape (m, 3) or (m, 2), got {pts.shape}")
    if pts.shape[0] == 0:
        raise GraspInputError("points: no contacts given")
    if nrm.shape != pts.shape:
        raise GraspInputError(f"normals: expected shape {pts.shape} like points, got {nrm.shape}")
    for name, arr in (("points", pts), ("normals", nrm)):
        bad = ~np.isfinite(arr).all(axis=1)
        if bad.any():
            raise GraspInputError(f"{name}[{_first_bad(bad)}]: contains NaN or inf")
    length = np.sqrt(np.add.reduce(nrm * nrm, axis=1))   # np.linalg.norm(nrm, axis=1), bit for bit
    bad = length < 1e-12
    if bad.any():
        raise GraspInputError(f"normals[{_first_bad(bad)}]: zero-length normal")
    dev = length - 1.0
    if np.maximum.reduce(np.abs(dev, out=dev)) > UNIT_RTOL:
        huge = length == np.inf   # |n|^2 overflowed (the components are finite)
        unit = nrm / length[:, None]
        if huge.any():
            unit[huge] = normals_of_huge(nrm[huge])
        nrm = unit
    elif nrm is normals or nrm.base is not None:
        nrm = nrm.copy()    # already unit: kept bit for bit (renormalising moves a third of them by 1 ulp)
    return pts, nrm


def normals_of_huge(rows: NDArray[np.float64]) -> NDArray[np.float64]:
    """Unit vectors along finite rows whose squared length overflows (measured in units of their largest entry)."""
    scaled = rows / np.abs(rows).max(axis=1, keepdims=True)
    out: NDArray[np.float64] = scaled / np.sqrt((scaled * scaled).sum(axis=1))[:, None]
    return out


def _friction(mu: ArrayLike, m: int, field: str) -> NDArray[np.float64]:
    mus = per_contact(mu, m, field)
    bad = mus < 0
    if bad.any():
        raise GraspInputError(f"{field}[{_first_bad(bad)}]: friction coefficient must be >= 0, got {mus[bad][0]}")
    return np.where(mus < MU_ZERO, 0.0, mus)  # 1/mu must stay representable in the cone rows


def parameters(models: tuple[str, ...], m: int, mu: ArrayLike, mu2: ArrayLike | None,
                torsion: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """``(mu, mu2, torsion)`` per contact, checked by each contact's model."""
    mus = _friction(mu, m, "mu")
    tors = per_contact(torsion, m, "torsion")
    if tors is torsion or tors.base is not None:
        tors = tors.copy()   # the grasp freezes its arrays: never the caller's memory
    mu2s = mus if mu2 is None else _friction(mu2, m, "mu2")
    rows = _model_rows(models)
    fields = {"mu": mus, "mu2": mu2s, "torsion": tors}
    for name, r in rows.items():
        check = _REGISTRY[name].check
        if check is not None:
            check(fields, r)
    bad = tors < 0
    if bad.any():
        raise GraspInputError(f"torsion[{_first_bad(bad)}]: must be >= 0, got {tors[bad][0]}")
    if mu2s is not mus:
        mu2s = _neutral(mu2s, mus, "mu2", rows)
        if np.array_equal(mu2s, mus):
            mu2s = mus
    return mus, mu2s, _neutral(tors, 0.0, "torsion", rows)


def _reference(reference: ArrayLike | None, pts: NDArray[np.float64]) -> NDArray[np.float64]:
    """The torque reference point: given (checked, copied) or the centroid of ``pts``."""
    if reference is None:
        ref: NDArray[np.float64] = pts.mean(axis=0)
        if not np.isfinite(ref).all():   # the sum overflowed (coordinates near the float limit)
            ref = (pts * 0.5).mean(axis=0) * 2.0
        return ref
    d = pts.shape[1]
    ref = as_float_array(reference, "reference")
    if ref.shape != (d,):
        raise GraspInputError(f"reference: expected shape ({d},), got {ref.shape}")
    if not np.isfinite(ref).all():
        raise GraspInputError("reference: contains NaN or inf")
    copied: NDArray[np.float64] = ref.copy()
    return copied


def checked_fields(points: ArrayLike, normals: ArrayLike, mu: ArrayLike, model: str | Sequence[str],
                   torsion: ArrayLike, reference: ArrayLike | None, mu2: ArrayLike | None,
                   tangent: ArrayLike | None) -> Fields:
    """Every field of :meth:`graspopt.Grasp.from_arrays` checked in turn; the first bad one raises, named."""
    pts, nrm = points_normals(points, normals)
    m, d = pts.shape
    models = validate_models(model, m, d)
    mus, mu2s, tors = parameters(models, m, mu, mu2, torsion)
    tan = None if tangent is None else tangents(tangent, nrm)
    ref = _reference(reference, pts)
    extent, span = check_coincident(pts)
    reach = span if reference is None or span is None else float(np.abs(pts - ref).max())
    return Fields(pts, nrm, mus, models, tors, ref, mu2s, tan, extent, span, reach)
