"""Batched minimum friction: a certified bracket on ``mu*`` per grasp, from safeguarded Newton steps.

First, one compiled pass per grasp (:mod:`graspopt.batch._mf_batch`) runs the whole search of
:mod:`graspopt.batch._mf_kernel` in numba: for three point contacts the closed forms of the contacts'
plane and of a squeezed pair, then one barrier path whose trial coefficient follows Newton's
estimate, and Newton on the optimality conditions for point contacts.  Its witness and dual wrench are
mapped to the world frame and measured again from the caller's arrays
(:mod:`graspopt.batch._mf_verify`: the witness balanced, the wrench in every dual cone at the lower
end), and only those measured roots give bracket ends.  The grasps whose checked bracket is not yet
below ``rel_gap`` go on with the per-trial search below, whose ends are computed here, in numpy.

Every kernel solve of the margin program at a trial coefficient ``mu`` (``nu
= 1 / mu``) gives, after the numpy checks, up to two bracket ends in closed
form and one Newton step:

* a **witness** (internal force with unit normal sum, every contact pushing
  with at least ``MIN_PUSH`` of the total) lies strictly inside every cone of
  coefficient ``mu > root``, ``root = max_i ||f_t,i|| / f_n,i`` (soft fingers:
  ``||f_t|| / sqrt(f_n^2 - (tau / gamma)^2)``): an upper end;
* the **dual wrench** ``c`` (normalised frame) with ``g_i = W_i' c`` lies in
  every dual cone for ``mu <= min_i sqrt(g_n^2 - (gamma g_tau)^2) / ||g_t||``
  when every ``g_n >= 0``: a lower end (a contact whose ``|g_i|`` is below
  ``IDLE_RTOL`` of the largest counts as idle).  Below ``mu*`` this root lies
  above the trial, so every trial on that side raises the lower end;
* the **slope** of the optimal margin ``s*(nu)``: by the envelope theorem
  ``d s* / d nu = mu sum_i g_t,i . f_t,i`` (the dual's tangential parts
  against the optimal tangential forces), so ``nu - s* / slope`` is Newton's
  estimate of the root ``nu* = 1 / mu*``.

The next trial is Newton's estimate, kept inside the certified bracket (its
geometric midpoint when the estimate leaves it).  Once a Newton step is short
(``FINAL_STEP``), the trial goes just beside the estimate (``1 +- rel_gap /
4``), on the side of the bracket end that is further from it, so that the
witness or the dual wrench of that one solve closes that end.  Grasps whose
bracket is not below ``rel_gap`` after ``max_solves`` trials, whose trials
leave the kernel's range of coefficients, or whose solve the checks reject,
go to :func:`graspopt.min_friction` (unless ``fallback=False``).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .._optional import require
from ..errors import GraspInputError
from ._check import witness_margins
from ._force_closure import SINGLE, _subset
from .._grasp_input import COINCIDENT_RTOL
from ._launch import launch
from ._frames import MU_RANGE, TORSION_RANGE, VARIABLES, Batch, checked_arrays, prepare, raise_coincident

KERNEL = "kernel"
MIN_PUSH = 1e-9        # a witness counts only if every contact pushes with this share of the total or more
GROWTH = 8.0           # trial factor while only one end of the bracket is known
IDLE_RTOL = 1e-8       # a contact with |W_i' c| below this share of the largest is idle for the certificate
FINAL_STEP = 1e-3      # a Newton step shorter than this (relative) starts the final approach
NEWTON_PAD = 1e-3      # Newton trials keep this fraction of the bracket's log-width away from its ends
STALL_FRACTIONS = (0.5, 0.25, 0.75)   # where trials land in the log-bracket after trials that tightened nothing
MAX_STALLS = 3         # such trials in a row before the grasp goes to the single-grasp path
PLATEAU = 1e-9         # |s*| below this with no witness: on a plateau s* = 0 (mu* is its upper edge)
GAP_STOP = 1e-8       # barrier path's duality gap per contact (smaller gaps lose the dual's accuracy to cancellation)


@dataclass(frozen=True, eq=False)
class BatchMinFriction:
    """Brackets of :func:`graspopt.batch.min_friction`, one row per grasp.

    Attributes
    ----------
    mu : ndarray (N,)
        Certified upper end: a witness (checked in numpy) shows force closure for every common
        coefficient above it; ``inf`` when no finite coefficient was shown to suffice.
    lower : ndarray (N,)
        Certified lower end: at ``lower`` a wrench separates (every contact's ``W_i' c`` in its dual
        cone); 0 when none was found.
    gap : ndarray (N,)
        ``mu / lower - 1`` (``inf`` when ``lower`` is 0, 0 when both ends are 0 or both infinite).
    status : ndarray (N,) of str
        ``"kernel"`` or ``"single grasp"`` (bracket from :func:`graspopt.min_friction`, or, with
        ``fallback=False``, the kernel's unfinished bracket).
    solves : ndarray (N,)
        Trial coefficients per grasp: those of the compiled search (0 where a closed form settled
        the bracket) plus the kernel solves of the per-trial search.
    """

    mu: NDArray[np.float64]
    lower: NDArray[np.float64]
    gap: NDArray[np.float64]
    status: NDArray[np.str_]
    solves: NDArray[np.int64]

    def __len__(self) -> int:
        return len(self.mu)

    @property
    def kernel_fraction(self) -> float:
        """Share of the grasps whose bracket the kernel closed."""
        return float(np.mean(self.status == KERNEL)) if len(self.status) else 1.0


def min_friction(points: ArrayLike, normals: ArrayLike, *, model: str = "point", torsion: ArrayLike | None = None,
                 tol: float = 1e-6, rel_gap: float = 1e-6, max_solves: int = 12,
                 fallback: bool = True) -> BatchMinFriction:
    """Smallest common friction coefficient giving force closure, for ``N`` grasps at once.

    The program and conventions of :func:`graspopt.min_friction` (force closure, every point or soft
    contact with the same ``mu``; outward surface normals, forces pushing inward, SI units, torques
    about the grasp's normalised frame, which does not change the answer), with the bracket ends
    computed from kernel solves (see the module :mod:`graspopt.batch`) and measured again from the inputs.

    Parameters
    ----------
    points, normals : array_like (N, m, 3)
        Contact points (metres) and outward unit surface normals.
    model : {"point", "soft"}
    torsion : float or array_like, optional
        Soft fingers: torsion lengths in metres (scalar, (N,) or (N, m)).
    tol : float
        Margin tolerance of the separating wrenches, as in :func:`graspopt.force_closure`.
    rel_gap : float
        Target ``mu / lower - 1`` (at least 1e-9).
    max_solves : int
        Trial coefficients of the compiled search, and kernel solves of the per-trial search after it,
        per grasp before it goes to :func:`graspopt.min_friction`.
    fallback : bool
        Send unsettled grasps to :func:`graspopt.min_friction` (default); ``False`` returns their
        current bracket with ``status == "single grasp"``.

    Returns
    -------
    BatchMinFriction
        ``lower <= mu* <= mu`` for every grasp, both ends certified.

    Raises
    ------
    GraspInputError
        Bad shapes, non-finite values, a model other than point or soft, bad ``tol``/``rel_gap``.
    MissingDependency
        numba is not installed (``pip install "graspopt[batch]"``).
    """
    require("numba", "graspopt.batch")
    if model not in ("point", "soft"):
        raise GraspInputError(f"model: min_friction takes 'point' or 'soft', got {model!r}")
    if not (np.isfinite(rel_gap) and rel_gap >= 1e-9):
        raise GraspInputError(f"rel_gap: must be a finite number >= 1e-9, got {rel_gap}")
    if not (np.isfinite(tol) and tol > 0):
        raise GraspInputError(f"tol: must be a positive finite number, got {tol}")
    if isinstance(max_solves, bool) or int(max_solves) != max_solves or max_solves < 1:
        raise GraspInputError(f"max_solves: must be a positive integer, got {max_solves}")
    P, n, _, tor = checked_arrays(points, normals, 1.0, model, torsion)
    N, m, _ = P.shape
    hi, lo, solves = _compiled_search(P, n, tor, model, tol, rel_gap, int(max_solves))
    rest = np.flatnonzero(~_closed(lo, hi, rel_gap))
    out_status = np.full(N, KERNEL, dtype=object)
    if len(rest):
        st = _per_trial(prepare(P[rest], n[rest], 1.0, model, tor[rest] if model == "soft" else None, rest),
                        tol, rel_gap, int(max_solves), lo[rest], hi[rest], solves[rest])
        todo = np.flatnonzero(~st.converged())
        out_status[rest[todo]] = SINGLE
        if fallback and len(todo):
            st.take_single(todo, model)
        lo[rest], hi[rest], solves[rest] = st.lo, st.hi, st.solves
    lower = np.minimum(lo, hi)
    with np.errstate(divide="ignore", invalid="ignore"):
        gap = np.where(lower > 0, hi / np.where(lower > 0, lower, 1.0) - 1.0, np.inf)
    gap = np.where((hi == lower) & ((lower == 0) | np.isinf(lower)), 0.0, gap)
    return BatchMinFriction(mu=hi, lower=lower, gap=gap, status=out_status.astype(str), solves=solves)


def _closed(lo: NDArray[np.float64], hi: NDArray[np.float64], rel_gap: float) -> NDArray[np.bool_]:
    """Per grasp, whether the bracket [lo, hi] is finite, positive and below rel_gap."""
    out: NDArray[np.bool_] = (lo > 0) & np.isfinite(hi) & (hi <= lo * (1.0 + rel_gap))
    return out


def _compiled_search(P: NDArray[np.float64], n: NDArray[np.float64], tor: NDArray[np.float64], model: str,
                     tol: float, rel_gap: float, max_solves: int
                     ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.int64]]:
    """The compiled search with its checks (:mod:`graspopt.batch._mf_batch`) on every grasp: the checked
    (upper, lower) ends and the trials per grasp (ends that cross beyond rounding are dropped: one of
    them holds only to tolerance).  ``GraspInputError`` for a grasp with coincident contacts."""
    from ..analysis._kernel_route import CERTIFICATE_ATOL
    from . import _mf_batch, _mf_kernel
    from ._mf_single import CROSSING_RTOL

    opts = np.array([rel_gap, max_solves, _mf_kernel.MAX_NEWTON, min(10.0 * tol, CERTIFICATE_ATOL),
                     TORSION_RANGE[0], TORSION_RANGE[1]])
    with launch(len(P)):
        _, hi, lo, trials, coincident = _mf_batch.brackets(P, n, tor, VARIABLES[model], opts, COINCIDENT_RTOL)
    raise_coincident(coincident, P.shape[1])
    cross = lo > hi * (1.0 + CROSSING_RTOL)
    return np.where(cross, np.inf, hi), np.where(cross, 0.0, lo), trials


def _per_trial(b: Batch, tol: float, rel_gap: float, max_solves: int, lo: NDArray[np.float64],
               hi: NDArray[np.float64], solves: NDArray[np.int64]) -> "_Search":
    """The per-trial search (module docstring) on the grasps of b from the checked brackets [lo, hi]."""
    from . import _kernel

    m = b.mu.shape[1]
    st = _Search(b, tol, rel_gap)
    st.lo, st.hi, st.solves = lo.copy(), hi.copy(), solves.copy()
    st.failed |= ~b.kernel_ok
    both = (lo > 0) & np.isfinite(hi)
    with np.errstate(invalid="ignore"):
        st.trial = np.where(both, np.sqrt(np.where(both, lo * hi, 1.0)),
                            np.where(np.isfinite(hi), hi / GROWTH, np.where(lo > 0, lo * GROWTH, 1.0)))
    for _ in range(max_solves):
        act = np.flatnonzero(~st.converged() & ~st.failed)
        if not len(act):
            break
        sub = _at(b, act, st.trial[act])
        with launch(len(act)):
            status, s, _, y, c, _ = _kernel.margins(sub.scaled, m, sub.d, GAP_STOP / m)
        st.update(act, sub, status == _kernel.DECIDED, s, y * sub.scale, c)
    return st


def _at(batch: Batch, rows: NDArray[np.intp], mu: NDArray[np.float64]) -> Batch:
    """The grasps ``rows`` with every contact at friction ``mu`` (per grasp)."""
    sub = replace(_subset(batch, rows), mu=np.repeat(mu[:, None], batch.mu.shape[1], axis=1))
    return replace(sub, scaled=np.ascontiguousarray(sub.basis * sub.scale[:, None, :]))


class _Search:
    """Brackets, trials and solve counts (local to one call)."""

    def __init__(self, batch: Batch, tol: float, rel_gap: float) -> None:
        N = len(batch.mu)
        self.batch, self.tol, self.rel_gap = batch, tol, rel_gap
        self.lo, self.hi = np.zeros(N), np.full(N, np.inf)
        self.trial = np.ones(N)
        self.solves = np.zeros(N, dtype=np.int64)
        self.failed = np.zeros(N, dtype=bool)
        self.stalls = np.zeros(N, dtype=np.int64)

    def converged(self) -> NDArray[np.bool_]:
        out: NDArray[np.bool_] = (self.lo > 0) & np.isfinite(self.hi) & (self.hi <= self.lo * (1.0 + self.rel_gap))
        return out

    def update(self, act: NDArray[np.intp], sub: Batch, decided: NDArray[np.bool_], s: NDArray[np.float64],
               x: NDArray[np.float64], c: NDArray[np.float64]) -> None:
        """Take the solves at ``self.trial[act]``: tighten the brackets and choose the next trials."""
        self.solves[act] += 1
        x = x.copy()
        x[decided] = balanced(_subset(sub, np.flatnonzero(decided)), x[decided])   # rank-certain rows only
        yes = decided & witness_margins(sub, x)[1]   # balanced with a positive normal sum
        hi_root = np.where(yes, witness_root(sub, x), np.inf)
        lo_root = np.where(decided, certificate_root(sub, c), -np.inf)
        tighter = (hi_root < self.hi[act]) | (lo_root > self.lo[act])
        self.hi[act] = np.minimum(self.hi[act], hi_root)
        self.lo[act] = np.maximum(self.lo[act], lo_root)
        self.stalls[act] = np.where(tighter, 0, self.stalls[act] + 1)
        self.failed[act[~decided | (self.stalls[act] >= MAX_STALLS)]] = True
        est = 1.0 / newton_nu(sub, s, x, c)
        # on a plateau s* = 0 (a sub-grasp squeezes, the whole grasp does not) Newton's root is its lower
        # edge; mu* is the upper one: search above the trial
        flat = decided & ~(hi_root < np.inf) & (np.abs(s) < PLATEAU)
        last = self.trial[act]
        nxt = next_trial(self.lo[act], self.hi[act], last, est, self.stalls[act], self.rel_gap)
        hi = self.hi[act]
        self.trial[act] = np.where(flat, np.where(np.isfinite(hi), np.sqrt(last * hi), GROWTH * last), nxt)
        out = (self.trial[act] < MU_RANGE[0]) | (self.trial[act] > MU_RANGE[1]) | ~np.isfinite(self.trial[act])
        self.failed[act[out & ~self.converged()[act]]] = True

    def take_single(self, rows: NDArray[np.intp], model: str) -> None:
        from ..analysis.min_friction import min_friction as single
        from ..grasp import Grasp

        b = self.batch
        for g in rows:
            grasp = Grasp.from_arrays(b.points[g], b.normals[g], mu=1.0, model=model,
                                      torsion=b.torsion[g] if model == "soft" else 0.0)
            r = single(grasp, tol=self.tol)
            self.hi[g], self.lo[g] = r.mu, r.lower


def next_trial(lo: NDArray[np.float64], hi: NDArray[np.float64], last: NDArray[np.float64],
               est: NDArray[np.float64], stalls: NDArray[np.int64], rel_gap: float) -> NDArray[np.float64]:
    """Next trial coefficient per grasp from the bracket ``[lo, hi]``, the last trial, Newton's estimate
    and the trials in a row that tightened nothing."""
    both = (lo > 0) & np.isfinite(hi)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        # one end unknown: Newton's estimate when it moves outwards by at most GROWTH, else a GROWTH step
        up = np.where((est > last) & (est < GROWTH * last), est, GROWTH * np.maximum(last, lo))
        down = np.where((est < last) & (est > last / GROWTH), est, np.minimum(last, hi) / GROWTH)
        trial = np.where(np.isinf(hi), up, down)
        # both ends known: Newton's estimate (kept NEWTON_PAD of the log-width inside), else a split
        ratio = np.where(both, hi / np.where(lo > 0, lo, 1.0), 1.0)
        pad = ratio ** NEWTON_PAD
        inside = np.isfinite(est) & (est > lo) & (est < hi) & (stalls == 0)
        frac = np.asarray(STALL_FRACTIONS)[stalls % len(STALL_FRACTIONS)]
        inner = np.where(inside, np.clip(est, lo * pad, hi / pad), lo * ratio ** frac)
        # final approach: just beside the estimate, on the side of the end that is further from it
        short = inside & (np.abs(est - last) < FINAL_STEP * est)
        side = np.where(hi / est > est / lo, 1.0 + 0.25 * rel_gap, 1.0 - 0.25 * rel_gap)
        inner = np.where(short, np.clip(est * side, lo, hi), inner)
    out: NDArray[np.float64] = np.where(both, inner, trial)
    return out


def newton_nu(sub: Batch, s: NDArray[np.float64], x: NDArray[np.float64], c: NDArray[np.float64]
              ) -> NDArray[np.float64]:
    """Newton's estimate of the root ``nu*`` of the optimal margin ``s*(nu)`` (NaN without a slope)."""
    N, m = sub.mu.shape
    d = sub.d
    g = np.einsum("gdn,gd->gn", sub.basis, c).reshape(N, m, d)
    f = x.reshape(N, m, d)
    mu = sub.mu[:, 0]
    slope = mu * np.einsum("gij,gij->g", g[:, :, 1:3], f[:, :, 1:3])
    with np.errstate(divide="ignore", invalid="ignore"):
        out: NDArray[np.float64] = np.where(slope < 0, 1.0 / mu - s / slope, np.nan)
    return out


def balanced(sub: Batch, x: NDArray[np.float64]) -> NDArray[np.float64]:
    """The local forces ``x`` minus their least-squares correction onto ``W x = 0`` (normalised frame).

    The kernel balances to about 1e-12 of the forces; a witness root is exact only for an exactly
    balanced force, so the residual is removed here (to rounding) before the root is read off."""
    W = sub.basis
    r = np.einsum("gdn,gn->gd", W, x)
    with np.errstate(all="ignore"):
        try:
            y = np.linalg.solve(np.einsum("gdn,gen->gde", W, W), r[:, :, None])[:, :, 0]
        except np.linalg.LinAlgError:    # a rank-deficient basis: no correction (the checks then judge x)
            return x
    out: NDArray[np.float64] = x - np.einsum("gdn,gd->gn", W, y)
    finite = np.asarray(np.isfinite(out).all(axis=1))
    return np.where(finite[:, None], out, x)


def witness_root(sub: Batch, x: NDArray[np.float64]) -> NDArray[np.float64]:
    """Per grasp, the smallest common mu at which the local forces x lie in every cone (inf if none)."""
    N, m = sub.mu.shape
    r = x.reshape(N, m, sub.d)
    fn = r[:, :, 0]
    total = fn.sum(axis=1)
    ft = np.sqrt((r[:, :, 1:3] ** 2).sum(axis=2))
    room = fn ** 2
    if sub.d == 4:
        gamma = np.ldexp(sub.torsion, -sub.exponent[:, None])
        room = room - (r[:, :, 3] / gamma) ** 2
    push = (fn >= MIN_PUSH * total[:, None]).all(axis=1) & (room > 0).all(axis=1)
    with np.errstate(divide="ignore", invalid="ignore"):
        root = (ft / np.sqrt(np.where(room > 0, room, 1.0))).max(axis=1)
    out: NDArray[np.float64] = np.where(push, root, np.inf)
    return out


def certificate_root(sub: Batch, c: NDArray[np.float64]) -> NDArray[np.float64]:
    """Per grasp, the largest common mu at which the wrench c lies in every dual cone: ``g_n >=
    ||(mu g_t, gamma g_tau)||`` for every contact (-inf if at none, e.g. a negative ``g_n``)."""
    N, m = sub.mu.shape
    norm = np.sqrt((c * c).sum(axis=1))
    good = np.isfinite(norm) & (norm > 0)
    unit = c / np.where(good, norm, 1.0)[:, None]
    g = np.einsum("gdn,gd->gn", sub.basis, unit).reshape(N, m, sub.d)
    gn = g[:, :, 0]
    room = gn ** 2
    if sub.d == 4:
        gamma = np.ldexp(sub.torsion, -sub.exponent[:, None])
        room = room - (gamma * g[:, :, 3]) ** 2
    gt = np.sqrt((g[:, :, 1:3] ** 2).sum(axis=2))
    # a contact the wrench does not involve (|g_i| at rounding level) constrains nothing
    size = np.sqrt((g ** 2).sum(axis=2))
    idle = size <= IDLE_RTOL * size.max(axis=1, keepdims=True)
    with np.errstate(divide="ignore", invalid="ignore"):
        per = np.where(gt > 0, np.sqrt(np.maximum(room, 0.0)) / np.where(gt > 0, gt, 1.0), np.inf)
    per = np.where(idle, np.inf, per)
    ok = (idle | ((gn >= 0) & (room >= 0))).all(axis=1) & good
    out: NDArray[np.float64] = np.where(ok, per.min(axis=1), -np.inf)
    return out
