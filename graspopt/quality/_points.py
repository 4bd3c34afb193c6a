"""The point sets of the expanding polytope (:mod:`graspopt.quality._epa`): points of the grasp wrench
space, added with a per-candidate tolerance so that near-duplicates do not inflate the hulls."""

from __future__ import annotations

from typing import cast

import numpy as np
from numpy.typing import NDArray

from ._model import WrenchModel, spread_z


class Points:
    """The point set of the expanding polytope.

    L1: rows ``(contact c, z)`` -> point ``B_c (1, s_c z)``; a new ``z`` within
    its angle tolerance of an existing ``z`` of the same contact (or of an
    earlier candidate) is dropped.  L-infinity: explicit points (sums),
    dropped when within the tolerance times their size of an existing point.
    Every point carries a ``tag``: the index of the direction cap it was added
    for (:mod:`graspopt.quality._regions`), or -1 for the global hull.  With
    ``by_tag`` (regional rounds, and earlier once several caps exist) candidates
    are compared with points of their own tag only: each tag is its own hull's set.
    """

    def __init__(self, model: WrenchModel, norm: str) -> None:
        self.model, self.norm = model, norm
        self.c = np.zeros(0, dtype=np.int64)
        self.Z = np.zeros((0, 3))
        self.P = np.zeros((0, model.D))
        self.tag = np.zeros(0, dtype=np.int64)
        self.by_tag = False   # compare candidates with points of their own tag only (see the class docstring)

    def _append_tags(self, tag: int | NDArray[np.int64], n: int, keep: NDArray[np.bool_]) -> None:
        self.tag = np.concatenate([self.tag, np.broadcast_to(np.asarray(tag, dtype=np.int64), (n,))[keep]])

    def subset(self, idx: NDArray[np.intp]) -> "Points":
        """A new set holding the points ``idx`` of this one."""
        out = Points(self.model, self.norm)
        out.P, out.tag = self.P[idx], self.tag[idx]
        if len(self.c):
            out.c, out.Z = self.c[idx], self.Z[idx]
        return out

    def truncate(self, n: int) -> None:
        """Keep the first ``n`` points."""
        self.c, self.Z, self.P, self.tag = self.c[:n], self.Z[:n], self.P[:n], self.tag[:n]

    def add_z(self, c: NDArray[np.int64], Z: NDArray[np.float64], tol: float | NDArray[np.float64],
              tag: int | NDArray[np.int64] = -1) -> int:
        if len(c) == 0:
            return 0
        model = self.model
        tol = np.broadcast_to(np.asarray(tol, dtype=float), (len(c),))
        if model.V is not None:  # snap to the pyramid's vertex of the closest direction
            tol = np.full(len(c), 1e-9)  # distinct vertices are never merged (finite sets)
            Vc = model.V[c]
            vals = np.einsum("pj,pvj->pv", Z, Vc) / np.maximum(np.linalg.norm(Vc, axis=2), 1e-300)
            vals = np.where(cast("NDArray[np.bool_]", model.Vmask)[c], vals, -np.inf)   # set with V
            Z = model.V[c, vals.argmax(axis=1)]
        ct = np.cos(tol)
        nz = np.linalg.norm(Z, axis=1)
        un = Z / np.maximum(nz, 1e-300)[:, None]
        zero = nz == 0
        tg = np.broadcast_to(np.asarray(tag, dtype=np.int64), (len(c),))
        if not self.by_tag:
            tg = np.zeros(len(c), dtype=np.int64)
        def close(a_c: NDArray[np.int64], a_un: NDArray[np.float64], a_zero: NDArray[np.bool_],
                  a_tag: NDArray[np.int64]) -> NDArray[np.float64]:
            same = (c[:, None] == a_c[None, :]) & (tg[:, None] == a_tag[None, :])
            cos = np.where(same, un @ a_un.T, -2.0)
            return np.where(zero[:, None] & a_zero[None, :] & same, 1.0, cos)
        # only points of the candidates' tags can match
        rows = np.flatnonzero(np.isin(self.tag, tg)) if self.by_tag else np.arange(len(self.c))
        if len(rows):
            en = self.Z[rows]
            en_n = np.linalg.norm(en, axis=1)
            near = close(self.c[rows], en / np.maximum(en_n, 1e-300)[:, None], en_n == 0,
                         self.tag[rows] if self.by_tag else np.zeros(len(rows), dtype=np.int64))
            new = ~(near >= ct[:, None]).any(axis=1)
        else:
            new = np.ones(len(c), dtype=bool)
        earlier = np.tril(close(c, un, zero, tg) >= ct[:, None], -1).any(axis=1)
        keep: NDArray[np.bool_] = np.asarray(new & ~earlier, dtype=bool)
        if not keep.any():
            return 0
        self._append_tags(tag, len(c), keep)
        self.c = np.concatenate([self.c, c[keep]])
        self.Z = np.vstack([self.Z, Z[keep]])
        self.P = np.vstack([self.P, model.contact_points(c[keep], Z[keep])])
        return int(keep.sum())

    def add_points(self, P: NDArray[np.float64], dist: float | NDArray[np.float64] = 0.0,
                   tag: int | NDArray[np.int64] = -1) -> int:
        """Add the points that are not duplicates of existing ones and lie farther than their ``dist``
        (absolute, per candidate) from every earlier kept candidate."""
        if len(P) == 0:
            return 0
        size = np.maximum(np.linalg.norm(P, axis=1), 1e-300)
        tg = np.broadcast_to(np.asarray(tag, dtype=np.int64), (len(P),)) if self.by_tag else np.zeros(len(P), np.int64)
        if len(self.P):
            dist_all = np.linalg.norm(P[:, None, :] - self.P[None, :, :], axis=2)
            if self.by_tag:
                dist_all = np.where(tg[:, None] == self.tag[None, :], dist_all, np.inf)
            new = dist_all.min(axis=1) > 1e-11 * size
        else:
            new = np.ones(len(P), dtype=bool)
        lim = np.maximum(np.broadcast_to(np.asarray(dist, dtype=float), (len(P),)), 1e-11 * size)
        dd = np.linalg.norm(P[:, None, :] - P[None, :, :], axis=2)
        dd = np.where(tg[:, None] == tg[None, :], dd, np.inf)
        earlier = np.tril(dd <= lim[:, None], -1).any(axis=1)
        keep: NDArray[np.bool_] = np.asarray(new & ~earlier, dtype=bool)
        self._append_tags(tag, len(P), keep)
        self.P = np.vstack([self.P, P[keep]])
        return int(keep.sum())

    def add_support(self, U: NDArray[np.float64], hc: NDArray[np.float64], Z: NDArray[np.float64],
                    tol: float | NDArray[np.float64], dist: float | NDArray[np.float64] = 0.0,
                    tag: int | NDArray[np.int64] = -1) -> int:
        """The support points of directions ``U`` (``hc`` (q, m), ``Z`` (q, m, 3) from the model).

        L1: dropped within the angle ``tol`` of a point of the same contact; L-infinity: within ``dist``.
        """
        if self.norm == "L1":
            i = hc.argmax(axis=1)
            return self.add_z(i, Z[np.arange(len(i)), i], tol, tag)
        return self.add_points(self.model.sum_points(Z, (hc > 0).astype(float)), dist, tag)

    def add_local(self, u: NDArray[np.float64], delta: float, frac: float = 0.9,
                  x: NDArray[np.float64] | None = None, dist: float = 0.0, tag: int = -1) -> int:
        """Points around the touching points of the direction ``u``: every contact within ``frac`` of the
        maximum (L1) or every active contact (L-infinity), its maximiser and neighbours at angle ``delta``
        (for pyramids: the next-best vertices)."""
        model = self.model
        val, hc, Z = model.support(u[None], self.norm)
        hc, Z = hc[0], Z[0]
        if self.norm == "L1":
            act = np.flatnonzero(hc >= frac * hc.max())
        else:
            act = np.flatnonzero(hc > -0.05 * max(val[0], 1e-300))
        cands_c, cands_z = [act], [Z[act]]
        if x is not None:  # flat contacts: where the radial program's forces touch the cone
            lay = model.layout
            fn = x[lay.offset[act]]
            ft = np.zeros((len(act), 3))
            for j in range(3):
                has = model.k[act] > j
                ft[has, j] = x[lay.offset[act[has]] + 1 + j] / model.s[act[has], j]
            nt = np.linalg.norm(ft, axis=1)
            ok = (fn > 1e-9) & (nt > 1e-9 * np.maximum(fn, 1e-300)) & (model.k[act] >= 2)
            cands_c.append(act[ok])
            cands_z.append(ft[ok] / nt[ok, None])
        c0 = np.concatenate(cands_c)
        z0 = np.concatenate(cands_z)
        if model.V is None:  # neighbours of the touching points (not of the flat contacts' force points)
            row, zs = spread_z(cands_z[0], model.k[act], delta)
            cs, zz = np.concatenate([c0, act[row]]), np.vstack([z0, zs])
        else:  # pyramids: the 3 best vertices of every active contact
            g0 = u @ model.Bn.T
            gt = np.einsum("d,mjd->mj", u, model.Bt) * model.s
            vals = np.einsum("mj,mvj->mv", gt, model.V) + g0[:, None]
            vals = np.where(cast("NDArray[np.bool_]", model.Vmask), vals, -np.inf)   # set with V
            top = np.argsort(-vals[act], axis=1)[:, :3]
            ok = np.isfinite(np.take_along_axis(vals[act], top, axis=1))
            cs = np.repeat(act, top.shape[1])[ok.ravel()]
            zz = model.V[cs, top.ravel()[ok.ravel()]]
        if self.norm == "L1":
            return self.add_z(cs, zz, 0.3 * delta, tag)
        # L-infinity: vary one contact at a time around the support configuration
        on = (hc > 0).astype(float)
        base = np.repeat(Z[None], len(cs), axis=0)
        base[np.arange(len(cs)), cs] = zz
        ons = np.repeat(on[None], len(cs), axis=0)
        ons[np.arange(len(cs)), cs] = 1.0
        P = [model.sum_points(base, ons)]
        near0 = np.flatnonzero(np.abs(hc) <= 0.05 * max(val[0], 1e-300))
        if len(near0):  # toggle contacts on the on/off boundary
            tog = np.repeat(on[None], len(near0), axis=0)
            tog[np.arange(len(near0)), near0] = 1.0 - tog[np.arange(len(near0)), near0]
            P.append(model.sum_points(np.repeat(Z[None], len(near0), axis=0), tog))
        return self.add_points(np.vstack(P), dist, tag)
