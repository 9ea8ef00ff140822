"""Gaps, tooth pairs, the least gap and the interference margin (MODEL.md §7).

gap_R(phi) = r_c * min over R of (theta_CS(R) - theta_FS(R; phi)), R over the radii both flanks span
(theta clockwise from +y2); gap_L(phi) = gap_R(-phi). Against the fitted CS the minimum is exact
(`fitted_gap`: closed-form candidate points, see there). Against the conjugate CS (a table of points)
the FS flank is sampled along u and mapped to S2; the minimum is taken over those samples that lie in
the common span, over the two ends of the span (interpolated on the FS flank) and, where the least
sample is interior, over the vertex of the parabola through it and its neighbours (`gap_candidates`).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from types import SimpleNamespace

import numpy as np

from .profile import FlexsplineTooth
from .roots import bounded_steps, bracketed_roots, brent_steps, lockstep, mapped
from .spline import FlankTable
from .wave import NeutralCurve, to_s2


@dataclass(frozen=True)
class PairBacklash:
    phi: np.ndarray          # pose of pair j, rad
    gap_left: np.ndarray     # mm, NaN where the flank is not engaged
    gap_right: np.ndarray
    backlash: np.ndarray
    engaged: np.ndarray


@dataclass(frozen=True)
class LocalGap:
    """A least gap of the right flank over the path: value (mm; NaN: never engaged), its pose phi1 and phi
    (rad), and kind: "grid" (a grid pose), "edge" (an end of engagement), "zoom" (an interior minimum)."""

    value: float
    phi1: float
    phi: float
    kind: str


@dataclass(frozen=True)
class BacklashResult:
    pairs: PairBacklash
    max: float
    mean: float
    std: float
    least_gap: LocalGap      # the least gap of either flank over every engaged pose
    margin: LocalGap         # the interference margin: the least gap beyond the contact basin's walls
    g0: float                # the basin's least gap (mm)
    basin: tuple             # phi (rad) of the first and the last primary contact
    walls: tuple             # phi (rad) of the entry and the exit wall; NaN: that side has none
    engaged_pairs: int
    curve_phi: np.ndarray    # the right flank's gap on the pose grid, for figures
    curve_gap: np.ndarray
    minima: tuple = ()       # the refined local least gaps (gap mm, phi1 rad, "zoom" or "edge", beyond the walls)


class GapModel:
    """The right flank's gap against one CS flank, at any poses: exact against the fitted CS
    (`fitted_gap`), on n_u flank samples against the conjugate CS (a table of points: `gap_candidates`)."""

    def __init__(self, tooth: FlexsplineTooth, wave: NeutralCurve, cs: FlankTable, r_c: float, n_u: int):
        self.tooth, self.wave, self.cs, self.r_c = tooth, wave, cs, r_c
        self.exact = getattr(cs, "constants", None) is not None
        self.u = np.linspace(0.0, tooth.l3, n_u)
        self.x1, self.y1 = tooth.point(self.u)

    def _flank_xy(self, phi1):
        """x2, y2 (n_pose, n_u) of the FS samples at poses phi1."""
        kin = self.wave.kinematics(np.asarray(phi1, dtype=float)[:, None])
        return to_s2(kin, self.x1[None, :], self.y1[None, :])

    def _flank_s2(self, phi1, angles: bool = True):
        """R (n_pose, n_u) of the FS samples at poses phi1 and, with angles, their theta."""
        x2, y2 = self._flank_xy(phi1)
        return np.hypot(x2, y2), (np.arctan2(x2, y2) if angles else None)

    def fitted(self, phi1) -> dict:
        """`fitted_gap` at poses phi1 (the fitted CS only)."""
        cs = self.cs
        kin = self.wave.kinematics(np.atleast_1d(np.asarray(phi1, dtype=float)))
        return fitted_gap(self.tooth, kin, cs.constants, cs.r_tangent, *cs.span)

    def gap_slope(self, phi1):
        """(gap_R (mm), d gap_R / d phi1 (mm per rad)) at poses phi1, against the fitted CS."""
        ex = self.fitted(phi1)
        return self.r_c * ex["gap"], self.r_c * ex["slope"]

    def overlap(self, phi1):
        """Length of the common radial span (negative: no overlap)."""
        if self.exact:
            kin = self.wave.kinematics(np.atleast_1d(np.asarray(phi1, dtype=float)))
            return fitted_overlap(self.tooth, kin, *self.cs.span)
        R, _ = self._flank_s2(np.atleast_1d(phi1), angles=False)
        lo_cs, hi_cs = self.cs.span
        return np.minimum(R.max(axis=1), hi_cs) - np.maximum(R.min(axis=1), lo_cs)

    def candidates(self, phi1):
        """The values the gap is the least of, at poses phi1 (rad): see `gap_candidates`."""
        phi1 = np.atleast_1d(np.asarray(phi1, dtype=float))
        x2, y2 = self._flank_xy(phi1)
        lo_cs, hi_cs = self.cs.span
        return gap_candidates(x2, y2, lo_cs, hi_cs, lambda R, rows: self.cs.theta_at(R))

    def gap(self, phi1):
        """gap_R at poses phi1 (mm), NaN where the flanks share no radius."""
        if self.exact:
            return self.r_c * self.fitted(phi1)["gap"]
        cands, engaged = self.candidates(phi1)
        best = np.min(np.concatenate([v for _, v, _ in cands], axis=1), axis=1)
        return np.where(engaged, self.r_c * best, np.nan)

    def active(self, phi1):
        """For each pose: (kind, index) of the candidate that is the gap (see `candidates`; the sampled
        gap only)."""
        cands, _ = self.candidates(phi1)
        vals = np.concatenate([v for _, v, _ in cands], axis=1)
        j = np.argmin(vals, axis=1)
        n_s = cands[0][1].shape[1]
        out = []
        for i, jj in enumerate(j):
            if jj < n_s:
                out.append(("sample", int(jj)))
            else:
                name, _, idx = cands[1 + jj - n_s]
                out.append((name, int(idx[i])))
        return out


def gap_candidates(x2, y2, lo_cs, hi_cs, theta_at):
    """The values the gap is the least of, for the FS flank samples x2, y2 (n_pose, n_u) in S2 against a CS
    flank spanning [lo_cs, hi_cs] (scalars, or one per pose), as (kind, values (n_pose, m), index):

    - "sample": theta_CS(R) - theta_FS at each FS sample inside the common span (index: the sample);
    - "vertex": the parabola through the least sample and its neighbours (index: the middle sample);
    - "edge_lo", "edge_hi": the ends of the common span, the FS flank interpolated between the
      samples k-1 and k (index: k).
    Values are +inf where a candidate does not apply; the gap is r_c times the least of them. Only
    the poses where the flanks share radii are worked out (the others have no gap). theta_at(R, rows):
    theta_CS at radii R (an array whose first axis is the poses `rows`). Returns (candidates, engaged).
    """
    n, n_u = x2.shape
    R_all = np.hypot(x2, y2)
    lo_all = np.maximum(R_all.min(axis=1), lo_cs)
    hi_all = np.minimum(R_all.max(axis=1), hi_cs)
    engaged = hi_all >= lo_all
    e = np.nonzero(engaged)[0]
    R, th = R_all[e], np.arctan2(x2[e], y2[e])
    lo, hi = lo_all[e], hi_all[e]
    d = theta_at(R, e) - th
    inside = (R >= lo[:, None]) & (R <= hi[:, None])
    dm = np.where(inside, d, np.inf)
    k = np.argmin(dm, axis=1) if len(e) else np.zeros(0, int)
    rows = np.arange(len(e))
    kk = np.clip(k, 1, n_u - 2)
    y0, y1, y2 = dm[rows, kk - 1], dm[rows, kk], dm[rows, kk + 1]
    with np.errstate(invalid="ignore"):
        curv = y0 - 2.0 * y1 + y2
        vertex = y1 - (y2 - y0) ** 2 / (8.0 * curv)
    ok = (k == kk) & np.isfinite(y0) & np.isfinite(y2) & (curv > 0.0)

    def full(values, fill=np.inf):
        out = np.full((n, *values.shape[1:]), fill, dtype=values.dtype)
        out[e] = values
        return out

    out = [("sample", full(dm), None), ("vertex", full(np.where(ok, vertex, np.inf))[:, None], full(kk, 1))]
    for name, edge in (("edge_lo", lo), ("edge_hi", hi)):
        val, ke = _edge_value(R, th, edge, theta_at(edge, e))
        out.append((name, full(val)[:, None], full(ke, 1)))
    return out, engaged


def _edge_value(R, th, edge, theta_cs_edge):
    n = R.shape[1]
    k = np.clip((R > edge[:, None]).sum(axis=1), 1, n - 1)   # R[k-1] > edge >= R[k] where monotone
    rows = np.arange(R.shape[0])
    Ra, Rb = R[rows, k - 1], R[rows, k]
    with np.errstate(invalid="ignore", divide="ignore"):
        w = np.clip((Ra - edge) / (Ra - Rb), 0.0, 1.0)
    th_fs = th[rows, k - 1] + w * (th[rows, k] - th[rows, k - 1])
    val = theta_cs_edge - th_fs
    valid = (Ra >= edge) & (Rb <= edge) & np.isfinite(val)
    return np.where(valid, val, np.inf), k


def analyse_backlash(model: GapModel, z_f: int, n_pose: int, basin, tol: float) -> BacklashResult:
    """Backlash of the tooth pairs j = 0 .. Zf/4, and the least gap and the margin over the path (poses
    over [-90, 90] deg, n_pose of them, refined: `least_gaps`) for the primary contacts' poses basin
    (phi1 of the first and the last) and the wall height tol (mm)."""
    wave = model.wave
    j = np.arange(z_f // 4 + 1)
    phi_j = j * 2.0 * math.pi / z_f
    phi1_j = wave.phi1_of_phi(phi_j)
    g_r = model.gap(phi1_j)
    g_l = model.gap(-phi1_j)
    engaged = np.isfinite(g_r) & np.isfinite(g_l)
    blash = np.where(engaged, g_r + g_l, np.nan)
    pairs = PairBacklash(phi_j, g_l, g_r, blash, engaged)
    e = blash[engaged]
    grid = np.linspace(-0.5 * math.pi, 0.5 * math.pi, n_pose)
    curve = model.gap(grid)
    lg = least_gaps(grid, curve[None, :], np.reshape(basin, (1, 2)), tol, lambda r, x: model.gap(x),
                    lambda r, x: model.overlap(x), lambda r, x: (model.gap_slope if model.exact else model.gap)(x))
    cd = lg.cand
    minima = tuple((float(v), float(x), GAP_KINDS[k], bool(c)) for v, x, k, c in
                   zip(cd["value"], cd["phi1"], cd["kind"], cd["counted"]) if k != 0)

    def phi(x):
        return float(wave.phi_of_phi1(x)) if math.isfinite(x) else math.nan

    def local(v, x, k):
        return LocalGap(float(v[0]), float(x[0]), phi(float(x[0])), GAP_KINDS[k[0]] if k[0] >= 0 else "none")

    return BacklashResult(pairs, float(e.max()) if e.size else math.nan,
                          float(e.mean()) if e.size else math.nan, float(e.std()) if e.size else math.nan,
                          local(lg.least, lg.least_phi1, lg.least_kind), local(lg.margin, lg.margin_phi1, lg.margin_kind),
                          float(lg.g0[0]), tuple(phi(v) for v in lg.basin[0]), tuple(phi(v) for v in lg.walls[0]),
                          int(engaged.sum()), wave.phi_of_phi1(grid), curve, minima)


# -- the least gap and the interference margin over the path (MODEL.md §7) ------------------------------------
GAP_KINDS = ("grid", "edge", "zoom")       # a least gap at a grid pose, an end of engagement, a zoomed minimum


@dataclass(frozen=True)
class LeastGaps:
    """The least gap and the margin of nd designs, each (nd,) (NaN, kind -1: the flank is never engaged).

    least, least_phi1, least_kind: the least gap_R (mm) over every engaged pose, its pose, its kind
    (index of GAP_KINDS); margin, margin_phi1, margin_kind: the least gap_R beyond the walls of the contact
    basin; g0: the basin's least gap; basin (nd, 2): phi1 of the first and last primary contact; walls
    (nd, 2): phi1 of the entry and the exit wall (NaN: that side never rises contact_tolerance above g0, so
    the basin extends over it); cuts (nd, 2): the margin counts the poses <= cuts[:, 0] or >= cuts[:, 1].
    cand: every candidate (rows, value, phi1, kind, counted: beyond the walls), the least gap's
    elements and, where counted, the margin's (the smooth variant's)."""

    least: np.ndarray
    least_phi1: np.ndarray
    least_kind: np.ndarray
    margin: np.ndarray
    margin_phi1: np.ndarray
    margin_kind: np.ndarray
    g0: np.ndarray
    basin: np.ndarray
    walls: np.ndarray
    cuts: np.ndarray
    cand: dict


def contact_walls(grid, curve, edge_rows, edge_slot, edge_x, edge_g, basin, g0, tol):
    """The walls of the contact basin of nd designs (MODEL.md §7), on their gap curves curve (nd, ng)
    at the poses grid (ng,) (NaN: not engaged) with the exact ends of engagement (edge_rows, edge_slot:
    between grid poses slot and slot + 1, at pose edge_x with gap edge_g).

    Walking outward from the basin [basin[:, 0], basin[:, 1]] (phi1), the wall is the first local maximum
    of the gap at least tol above g0 - an end of engagement is a local maximum where the gap rises into
    it; grid poses and ends of engagement form one sequence, broken where the flank is not engaged.
    Returns walls (nd, 2): the entry wall (phi1 below the basin) and the exit wall (above; NaN where the
    side never rises by tol)."""
    nd, ng = curve.shape
    L = 2 * ng - 1                       # slot 2i: grid pose i; slot 2i + 1: an end of engagement after it
    V = np.full((nd, L), np.nan)
    X = np.empty((nd, L))
    V[:, 0::2], X[:, 0::2] = curve, grid
    X[:, 1::2] = 0.5 * (grid[:-1] + grid[1:])
    V[edge_rows, 2 * edge_slot + 1], X[edge_rows, 2 * edge_slot + 1] = edge_g, edge_x
    point = np.isfinite(V)
    # a run of engagement: the points with no non-engaged grid pose between them
    run = np.cumsum(~point & (np.arange(L) % 2 == 0), axis=1)
    slots = np.arange(L)
    prev = np.maximum.accumulate(np.where(point, slots, -1), axis=1)
    prev = np.c_[np.full(nd, -1), prev[:, :-1]]
    nxt = np.minimum.accumulate(np.where(point, slots, L)[:, ::-1], axis=1)[:, ::-1]
    nxt = np.c_[nxt[:, 1:], np.full(nd, L)]
    rows = np.arange(nd)[:, None]

    def neighbour(j):
        ok = (j >= 0) & (j < L)
        jj = np.clip(j, 0, L - 1)
        same = ok & (run[rows, jj] == run)
        return np.where(same, V[rows, jj], -np.inf)

    with np.errstate(invalid="ignore"):
        peak = point & (V >= neighbour(prev)) & (V >= neighbour(nxt)) & (V >= (g0 + tol)[:, None])
    entry = peak & (X < basin[:, :1])
    exit_ = peak & (X > basin[:, 1:])
    walls = np.full((nd, 2), np.nan)
    has_in, has_out = entry.any(axis=1), exit_.any(axis=1)
    walls[has_in, 0] = X[has_in, L - 1 - np.argmax(entry[has_in, ::-1], axis=1)]
    walls[has_out, 1] = X[has_out, np.argmax(exit_[has_out], axis=1)]
    return walls


def least_gaps(grid, curve, basin, tol, gap, overlap, zoom_gap, n_local: int = 3) -> LeastGaps:
    """The least gap and the interference margin (MODEL.md §7) of nd designs from their gap curves
    curve (nd, ng) at the poses grid (ng, phi1; NaN: not engaged), refined: the exact ends of engagement
    (roots of the common span's length), and the n_local lowest interior local minima of the grid,
    inside and beyond the walls each, zoomed (`zoom_minima`).

    basin (nd, 2): phi1 of each design's first and last primary contact; tol (mm): how far above the
    basin's least gap a wall stands. gap(rows, x): gap_R (mm) of the designs rows at the poses x (NaN:
    not engaged); overlap(rows, x): the common radial span's length (negative: none); zoom_gap(rows, x):
    gap(rows, x) or (gaps, slopes d gap/d phi1), as `zoom_minima` takes it. One driver for one design
    (`analyse_backlash`) and for many (`batch`)."""
    nd, ng = curve.shape
    basin = np.asarray(basin, dtype=float).reshape(nd, 2)
    finite = np.isfinite(curve)
    c = np.where(finite, curve, np.inf)
    # ends of engagement: the pose where the common span closes, found exactly; the gap there, or just
    # inside the engaged side; and the gaps at the basin's ends (its least gap g0)
    er, ei = np.nonzero(np.diff(finite.astype(int), axis=1) != 0)
    roots = bracketed_roots(lambda x, idx: overlap(er[idx], x), grid[ei], grid[ei + 1], subset=True)
    inner = np.where(finite[er, ei], roots - 1e-12, roots + 1e-12)
    bd = np.nonzero(np.all(np.isfinite(basin), axis=1))[0]
    g_all = _nonempty(gap, np.r_[er, er, bd, bd], np.r_[roots, inner, basin[bd, 0], basin[bd, 1]])
    n_e = er.size
    g_root, g_inner, g_b = g_all[:n_e], g_all[n_e:2 * n_e], g_all[2 * n_e:].reshape(2, -1)
    ge = np.where(np.isfinite(g_root), g_root, g_inner)
    xe = np.where(np.isfinite(g_root), roots, inner)
    fe = np.isfinite(ge)
    er, ei, ge, xe = er[fe], ei[fe], ge[fe], xe[fe]
    in_basin = (grid[None, :] >= basin[:, :1]) & (grid[None, :] <= basin[:, 1:])
    g0 = np.min(np.where(in_basin, c, np.inf), axis=1)
    g0[bd] = np.fmin(g0[bd], np.fmin(g_b[0], g_b[1]))
    g0 = np.where(np.isfinite(g0), g0, np.nan)
    walls = contact_walls(grid, curve, er, ei, xe, ge, basin, g0, tol)
    # counted: at or beyond a wall; a side without one counts whole, and the basin with it
    cuts = np.c_[np.where(np.isnan(walls[:, 0]), basin[:, 1], walls[:, 0]),
                 np.where(np.isnan(walls[:, 1]), basin[:, 0], walls[:, 1])]
    cuts = np.where(np.isnan(basin), np.c_[np.full(nd, np.inf), np.full(nd, -np.inf)], cuts)

    def counted(rows, x):
        return (x <= cuts[rows, 0]) | (x >= cuts[rows, 1])

    # interior local minima: the n_local lowest inside the walls and the n_local lowest beyond them
    loc = finite[:, 1:-1] & (c[:, 1:-1] <= c[:, :-2]) & (c[:, 1:-1] <= c[:, 2:])
    beyond = counted(np.arange(nd)[:, None], grid[None, 1:-1])
    picks = []
    for group in (loc & ~beyond, loc & beyond):
        top = np.argsort(np.where(group, c[:, 1:-1], np.inf), axis=1, kind="stable")[:, :n_local]
        r = np.repeat(np.arange(nd), top.shape[1])
        sel = group[r, top.ravel()]
        picks.append((r[sel], top.ravel()[sel] + 1))
    zr = np.concatenate([p[0] for p in picks])
    zi = np.concatenate([p[1] for p in picks])
    order = np.lexsort((zi, zr))
    zr, zi = zr[order], zi[order]
    zg, zx = np.zeros(0), np.zeros(0)
    if zr.size:
        zg, zx = zoom_minima(lambda x, idx: zoom_gap(zr[idx], x), grid[zi - 1], grid[zi + 1], grid[zi], subset=True)
    fz = np.isfinite(zg)
    # the candidates: every engaged grid pose, the ends of engagement, the zoomed minima
    gr, gi = np.nonzero(finite)
    rows = np.r_[gr, er, zr[fz]]
    value = np.r_[curve[gr, gi], ge, zg[fz]]
    x = np.r_[grid[gi], xe, zx[fz]]
    kind = np.r_[np.zeros(gr.size, int), np.ones(er.size, int), np.full(int(fz.sum()), 2)]
    cand = {"rows": rows, "value": value, "phi1": x, "kind": kind, "counted": counted(rows, x)}
    least = _least_of(rows, value, x, kind, np.ones(rows.size, dtype=bool), nd)
    margin = _least_of(rows, value, x, kind, cand["counted"], nd)
    return LeastGaps(*least, *margin, g0, basin, walls, cuts, cand)


def _nonempty(fun, rows, x):
    """fun(rows, x), or no values where there are no poses (the gap functions need at least one)."""
    return fun(rows, x) if x.size else np.zeros(0)


def _least_of(rows, value, x, kind, use, nd):
    """(value, phi1, kind) of the least of the candidates `use` of each design (the first on ties, in the
    order grid, edge, zoom); NaN and -1 for a design with none."""
    r, v, xx, k = rows[use], value[use], x[use], kind[use]
    order = np.lexsort((v, r))
    first = order[np.r_[True, r[order][1:] != r[order][:-1]]] if order.size else order
    out_v, out_x, out_k = np.full(nd, np.nan), np.full(nd, np.nan), np.full(nd, -1)
    out_v[r[first]], out_x[r[first]], out_k[r[first]] = v[first], xx[first], k[first]
    return out_v, out_x, out_k


def zoom_minima(gap, lo, hi, mid=None, xatol: float = 1e-9, probe: float = 1e-6, subset: bool = False,
                max_steps: int = 8):
    """Interior local minima of the gap in the brackets [lo_i, hi_i] around the grid's local minima mid_i.
    gap(x) - with subset gap(x, idx), the brackets idx only - gives the gaps at poses x (one per bracket;
    NaN: not engaged), or (gaps, slopes d gap/d phi1). Returns the least gap of each bracket (inf where it
    has no interior minimum) and its pose.

    With slopes (the exact gap), the minimum is the root of the slope in the half of the bracket that the
    slope at mid points into, where it changes sign from - to + (`roots.bracketed_roots`: a few
    evaluations to roundoff where the gap is smooth; at most max_steps where the least gap's point jumps
    along the flank - a kink -, which leaves it within ~1e-4 rad of the kink: the margins of 600 random
    designs within 1.2e-4 um of 24 steps). Otherwise, and where the slope does not change sign so over
    a bracket engaged at both ends (a touching flank: a gap within the fit's noise of zero, wiggling):
    bounded Brent (`roots.bounded_steps`; with slopes at most max_steps + 1 evaluations, keeping its
    best point) in the bracket's own coordinate t = (x - lo) / (hi - lo), a
    minimum that is not interior (at an end of the bracket, or where the flank is not engaged `probe` of
    the bracket beside it) dropped - those are the grid's and the edges' values. An end of engagement in
    a bracket is an edge's value: it has no slope root."""
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    m = lo.size
    every = np.arange(m)

    def call(x, idx):
        out = gap(x, idx) if subset else gap(x)
        return (np.asarray(out, dtype=float), None) if not isinstance(out, tuple) else out

    def cut(out, k):
        return [tuple(None if o is None else o[j * m:(j + 1) * m] for o in out) for j in range(k)]

    best_g, best_x = np.full(lo.shape, np.inf), 0.5 * (lo + hi)
    # one call for the bracket's ends (and mid); then the slope roots and the bounded minima together
    # (`roots.lockstep`: one call a step); then one for the gaps at the roots and beside the minima
    ends = [lo, hi] if mid is None else [lo, hi, np.asarray(mid, float)]
    parts = cut(call(np.concatenate(ends), np.tile(every, len(ends))), len(ends))
    (g_lo, s_lo), (g_hi, s_hi) = parts[:2]
    brent = np.isfinite(g_lo) & np.isfinite(g_hi)
    c = np.zeros(0, dtype=int)
    steps = []
    if s_lo is not None and mid is not None:
        g_mid, s_mid = parts[2]
        # the half of the bracket the slope at mid points into; its far end, if engaged
        right = s_mid < 0.0
        far, g_far, s_far = np.where(right, hi, lo), np.where(right, g_hi, g_lo), np.where(right, s_hi, s_lo)
        a, b = np.where(right, mid, far), np.where(right, far, mid)
        sa, sb = np.where(right, s_mid, s_far), np.where(right, s_far, s_mid)
        change = np.isfinite(g_far) & (sa < 0.0) & (sb > 0.0)
        c = np.nonzero(change)[0]
        steps.append(mapped(brent_steps(a[c], b[c], sa[c], sb[c], maxiter=max_steps),
                            lambda x, idx: x, lambda out, idx: out[1], ids=c))
        brent &= ~change
    b_i = np.nonzero(brent)[0]
    lo_b, w_b = lo[b_i], hi[b_i] - lo[b_i]

    def far_if_not(out, idx):
        return np.where(np.isfinite(out[0]), out[0], FAR)

    steps.append(mapped(bounded_steps(np.zeros(b_i.shape), np.ones(b_i.shape), xatol=xatol,
                                      maxfun=max_steps + 1 if s_lo is not None else 500),
                        lambda t, idx: lo_b[idx] + t * w_b[idx], far_if_not, ids=b_i))
    solved = lockstep(call, *steps)
    x_c = solved[0] if c.size else np.zeros(0)
    t, g = solved[-1]
    # the gaps at the roots, and beside each bounded minimum (probe of its bracket either side)
    nb = b_i.size
    if c.size + nb == 0:
        return best_g, best_x
    t_side = np.r_[np.clip(t - probe, 0.0, 1.0), np.clip(t + probe, 0.0, 1.0)]
    g_fin, _ = call(np.r_[x_c, np.tile(lo_b, 2) + t_side * np.tile(w_b, 2)], np.r_[c, b_i, b_i])
    if c.size:
        g_c = g_fin[:c.size]
        best_g[c], best_x[c] = np.where(np.isfinite(g_c), g_c, np.inf), x_c
    if nb:
        side = g_fin[c.size:]
        interior = (t > probe) & (t < 1.0 - probe) & (g < FAR)
        interior &= np.isfinite(side[:nb]) & np.isfinite(side[nb:])
        best_g[b_i], best_x[b_i] = np.where(interior, g, np.inf), lo_b + t * w_b
    return best_g, best_x


FAR = 1e30           # a pose where the flank is not engaged, to the minimiser of the least gap


def soft_extreme(values, tau: float, sense: str):
    """Log-sum-exp soft minimum ("min") or maximum ("max") of finite values with temperature tau (their
    unit), and its weights: d(value)/d(values). It lies within tau log(n) of the hard extreme, on the
    far side (below a minimum, above a maximum), and is smooth in the values."""
    v = np.asarray(values, dtype=float)
    s = -1.0 if sense == "min" else 1.0
    z = s * v / tau
    top = z.max()
    e = np.exp(z - top)
    total = e.sum()
    return float(s * tau * (top + np.log(total))), e / total


def smooth_elements(result: BacklashResult) -> list[tuple[float, float, str]]:
    """The local least gaps the smooth margin is made of: each refined local minimum and end of
    engagement beyond the walls (continuous in the design while it exists, unlike grid poses, which enter
    and leave the engaged range), and the margin itself where it is a grid value."""
    els = [(v, x, k) for v, x, k, counted in result.minima if counted]
    m = result.margin
    if m.kind == "grid" or not els:
        els.append((m.value, m.phi1, m.kind))
    return els


def smooth_metrics(result: BacklashResult, tau: float) -> dict[str, float]:
    """The smooth variants (mm; tau in mm) of the backlash maximum (log-sum-exp over the engaged pairs)
    and of the interference margin (log-sum-exp minimum over `smooth_elements`).
    `BacklashSensitivity.smooth_summary` differentiates the same."""
    p = result.pairs
    return {"max": soft_extreme(p.backlash[p.engaged], tau, "max")[0],
            "margin": soft_extreme([v for v, _, _ in smooth_elements(result)], tau, "min")[0]}


# -- the exact gap against the fitted CS ----------------------------------------------------------------------
# The fitted CS is two circles and a line, and so is the FS flank in S2 at any pose (a rigid motion of
# it): the least of theta_CS(R) - theta_FS over the FS points whose radius lies in the CS span is at an
# end of a flank segment, where the flank crosses an end of the span, or where the FS flank, turned about
# O2, touches a CS piece (d/du = 0 there: the curves are tangent) - or, on the line against the CS line,
# where the flank crosses a CS tangent radius. Each of those points has a closed form; they are found per
# FS segment in S1 relative to O2 (a rotation about O2 changes none of the distances they follow from),
# kept where they lie on their segment, and the least theta_CS(R) - theta of them is the gap.
SPAN_TOL = 1e-9          # mm: a candidate this far outside the CS span (rounding) still counts
EXACT_KINDS = ("stationary", "span_lo", "span_hi")
SIGNS = np.array([1.0, -1.0]).reshape(2, 1, 1, 1)          # the two solutions of a cos a = c
# the segments and kinds of the candidates, in their order in _fitted_candidates: the convex, then the
# concave arc (each: 8 tangencies to the CS arcs, then 2 x (2 to the CS line, crossings of lo and hi,
# nearest and farthest)); the line (8 tangencies, the crossings of lo, hi and the two CS tangent radii,
# two roots each, nearest); the ends A, B, C, D
ARC_KINDS = np.r_[np.zeros(8, int), np.tile([0, 0, 1, 2, 0, 0], 2)]
LINE_KINDS = np.r_[np.zeros(8, int), [1, 2, 0, 0, 1, 2, 0, 0], [0]]
CAND_SEG = np.r_[np.zeros(20, int), np.full(20, 2), np.full(17, 1), [0, 0, 2, 2]]
CAND_KIND = np.r_[ARC_KINDS, ARC_KINDS, LINE_KINDS, np.zeros(4, int)]
EXTREME_ROWS = np.array([12, 13, 32, 33, 56, 57, 58, 59, 60])   # nearest, farthest of each arc; the line's foot; A-D


def _rows(t, n):
    """The tooth fields the exact gap reads, one row per pose (n,)."""
    def b(v):
        v = np.asarray(v, dtype=float)
        return v if v.shape == (n,) else np.broadcast_to(v, (n,))
    ns = {f: b(getattr(t, f)) for f in ("rho_a", "rho_f", "gamma", "psi_a", "psi_d", "l1", "l2", "l3")}
    ns.update({f: tuple(b(c) for c in getattr(t, f)) for f in ("O_a", "O_f", "B")})
    return SimpleNamespace(**ns)


def _o2_in_s1(kin):
    """cos beta, sin beta and O2 in S1 at the poses of kin: M21^-1 (0, 0)."""
    beta = np.asarray(kin.beta, dtype=float)
    cb, sb = np.cos(beta), np.sin(beta)
    tx, ty = kin.rho * np.sin(kin.g), kin.rho * np.cos(kin.g)
    return cb, sb, -(cb * tx - sb * ty), -(sb * tx + cb * ty)


def _on_arc(dx, dy, sg, cg, psi_end):
    """Whether the direction (dx, dy) ~ (cos psi, sin psi) lies within the arc's range psi in [gamma, psi_end]
    (shorter than pi)."""
    return (cg * dy - sg * dx >= 0.0) & (dx * np.sin(psi_end) - dy * np.cos(psi_end) >= 0.0)


def _fitted_candidates(t, o2x, o2y, circles, d_line, lo, hi, rt):
    """Candidate points of the exact gap, relative to O2 in S1: (px, py, valid, seg, kind), each (m, n)
    but seg and kind (m,); kind indexes EXACT_KINDS (1, 2: where the flank crosses an end of the span).
    The candidates of a kind are worked out together, a row of the (m, n) arrays each."""
    sg, cg = np.sin(t.gamma), np.cos(t.gamma)
    kc = np.stack([c[0] for c in circles])                 # (2, n): the CS arcs' centre distances, radii
    rc = np.stack([c[1] for c in circles])
    blocks = []
    for seg in (0, 2):
        blocks.append(_arc_candidates(seg, t, o2x, o2y, sg, cg, kc, rc, d_line, lo, hi))
    # the line: B + s (sin g, -cos g), 0 <= s <= l2 - l1; outward normal n = (cos g, sin g) = e(theta_n)
    wx, wy = t.B[0] - o2x, t.B[1] - o2y
    b = wx * sg - wy * cg
    df = wx * cg + wy * sg
    with np.errstate(invalid="ignore"):
        # tangent to a CS arc: the arc's centre at distance r from the turned line, on either side
        tr = SIGNS[:, 0] * rc                              # (2, 2, n): either side; CS arc
        c = (df + tr) / kc
        s_ = SIGNS * np.sqrt(1.0 - c * c)                  # (2, 2, 2, n): and the turn
        px_t = kc * (cg * c + sg * s_) - tr * cg
        py_t = kc * (sg * c - cg * s_) - tr * sg
        s_t = ((px_t - wx) * sg - (py_t - wy) * cg).reshape(8, -1)
        # at a radius (the span's ends, the CS tangent radii), and nearest to O2
        Rb = np.stack([lo, hi, rt[:, 0], rt[:, 1]])
        q = np.sqrt(b * b - wx * wx - wy * wy + Rb * Rb)
    s_all = np.concatenate([s_t, -b + q, -b - q, -b[None]])
    blocks.append((wx + s_all * sg, wy - s_all * cg, (s_all >= 0.0) & (s_all <= t.l2 - t.l1)))
    # the ends of the segments: A, B, C, D
    ends_r = np.stack([t.rho_a, t.rho_a, -t.rho_f, -t.rho_f])
    ends_psi = np.stack([t.psi_a, t.gamma, t.gamma, t.psi_d])
    ends_cx = np.stack([t.O_a[0], t.O_a[0], t.O_f[0], t.O_f[0]])
    ends_cy = np.stack([t.O_a[1], t.O_a[1], t.O_f[1], t.O_f[1]])
    blocks.append((ends_cx + ends_r * np.cos(ends_psi) - o2x, ends_cy + ends_r * np.sin(ends_psi) - o2y,
                   np.ones(ends_r.shape, dtype=bool)))
    px = np.concatenate([bk[0] for bk in blocks])
    py = np.concatenate([bk[1] for bk in blocks])
    valid = np.concatenate([bk[2] for bk in blocks])
    return px, py, valid, CAND_SEG, CAND_KIND


def _arc_candidates(seg, t, o2x, o2y, sg, cg, kc, rc, d_line, lo, hi):
    """The candidates of `_fitted_candidates` on the FS arc seg (0 convex, 2 concave), the arc being
    centre + sgn rho (cos psi, sin psi) with psi from gamma to its end's angle: (px, py, on the arc), each
    (m, n), in the order of ARC_KINDS. Each is K + lam e(theta_K -+ a) (K: the centre, from O2; e(theta): the unit vector
    at theta, clockwise from +y), or, for a tangency to a CS arc, on the line of the two centres."""
    cx, cy = (t.O_a if seg == 0 else t.O_f)
    rho, sgn, psi_end = (t.rho_a, 1.0, t.psi_a) if seg == 0 else (t.rho_f, -1.0, t.psi_d)
    kx, ky = cx - o2x, cy - o2y
    kn = np.hypot(kx, ky)
    ux, uy = kx / kn, ky / kn                              # e(theta_K)
    with np.errstate(invalid="ignore", divide="ignore"):
        # tangent to a CS arc: the turned centres |rho + r| or |rho - r| apart; the point on their line
        D = np.stack([rho + rc, np.abs(rho - rc)])         # (2, 2, n): external, internal; CS arc
        sig = np.stack([np.ones_like(rc), np.where(rho >= rc, 1.0, -1.0)])
        c = (kn * kn + kc * kc - D * D) / (2.0 * kn * kc)
        s = SIGNS * np.sqrt(1.0 - c * c)                   # (2, 2, 2, n): and the side
        vx = (kc * (ux * c - uy * s) - kx).reshape(8, -1)
        vy = (kc * (uy * c + ux * s) - ky).reshape(8, -1)
        f = np.broadcast_to(sig * rho, (2, 2, 2, len(kn))).reshape(8, -1) / np.hypot(vx, vy)
        px_a, py_a = kx + f * vx, ky + f * vy
        # K + lam e(theta_K -+ a): tangent to the CS line (the centre at d +- rho from O2 along its
        # normal), crossing an end of the span (|p| = lo, hi), nearest to and farthest from O2 (a = 0)
        lam = np.stack([-rho, rho, sgn * rho, sgn * rho, rho, -rho])
        c = np.stack([(d_line + rho) / kn, (d_line - rho) / kn,
                      sgn * (lo * lo - kn * kn - rho * rho) / (2.0 * rho * kn),
                      sgn * (hi * hi - kn * kn - rho * rho) / (2.0 * rho * kn), np.ones_like(kn), np.ones_like(kn)])
        s = SIGNS[:, 0] * np.sqrt(1.0 - c * c)             # (2, 6, n)
        px_b = (kx + lam * (ux * c - uy * s)).reshape(12, -1)
        py_b = (ky + lam * (uy * c + ux * s)).reshape(12, -1)
    px, py = np.concatenate([px_a, px_b]), np.concatenate([py_a, py_b])
    return px, py, _on_arc(sgn * (px - kx), sgn * (py - ky), sg, cg, psi_end)


def _u_of(t, seg, px, py):
    """Arc length u of the flank point (px, py) (in S1) of segment seg (arrays of one shape)."""
    psi_a = np.arctan2(py - t.O_a[1], px - t.O_a[0])
    psi_f = np.arctan2(t.O_f[1] - py, t.O_f[0] - px)
    two_pi = 2.0 * math.pi
    u0 = t.rho_a * (t.psi_a - (t.gamma + (psi_a - t.gamma) % two_pi))
    u2 = t.l2 + t.rho_f * ((psi_f - t.gamma + math.pi) % two_pi - math.pi)
    u1 = t.l1 + (px - t.B[0]) * np.sin(t.gamma) - (py - t.B[1]) * np.cos(t.gamma)
    u = np.where(seg == 0, u0, np.where(seg == 1, u1, u2))
    return np.clip(u, 0.0, t.l3)


def fitted_gap(t, kin, K, rt, lo, hi):
    """The exact gap_R (rad of theta; times r_c: mm) of the right flank of tooth t at the poses of kin (n,)
    against the fitted CS: K (n, 3, 5) or (3, 5), its pieces' constants (`spline.FittedTable.constants`),
    rt its tangent radii, [lo, hi] its span (scalars or per pose). NaN where the flanks share no radius.
    Returns dict(gap, u, seg, kind (index of EXACT_KINDS): the active flank point; engaged; overlap (the
    common radial span's length, negative: none); u_rmin, seg_rmin, u_rmax, seg_rmax: the FS flank's
    points nearest to and farthest from O2; at the poses clearly not engaged, NaN, and the overlap of
    `fitted_overlap`)."""
    n = np.asarray(kin.beta).shape[0]
    t = _rows(t, n)
    K = np.broadcast_to(np.asarray(K, dtype=float), (n, 3, 5))
    rt = np.broadcast_to(np.asarray(rt, dtype=float), (n, 2))
    lo, hi = np.broadcast_to(np.asarray(lo, float), (n,)), np.broadcast_to(np.asarray(hi, float), (n,))
    # the poses where the flank clearly shares no radius with the CS (fitted_overlap, the cheap span,
    # below -1e-9 mm: far beyond its difference from the span worked out here) are not engaged
    ov = fitted_overlap(t, kin, lo, hi)
    work = np.nonzero(ov >= -1e-9)[0]
    if len(work) == n:
        return _fitted_gap(t, kin, K, rt, lo, hi)
    out = {"gap": np.full(n, np.nan), "slope": np.full(n, np.nan), "u": np.full(n, np.nan),
           "seg": np.zeros(n, dtype=int), "kind": np.zeros(n, dtype=int), "engaged": np.zeros(n, dtype=bool),
           "overlap": ov.copy(), "u_rmin": np.full(n, np.nan), "seg_rmin": np.zeros(n, dtype=int),
           "u_rmax": np.full(n, np.nan), "seg_rmax": np.zeros(n, dtype=int)}
    if len(work):
        sub = _fitted_gap(SimpleNamespace(**{f: (tuple(c[work] for c in v) if isinstance(v, tuple) else v[work])
                                             for f, v in vars(t).items()}),
                          type(kin)(*(None if f is None else np.asarray(f)[work] for f in kin)),
                          K[work], rt[work], lo[work], hi[work])
        for k, v in sub.items():
            out[k][work] = v
    return out


def _fitted_gap(t, kin, K, rt, lo, hi):
    """`fitted_gap` at poses of which none is clearly not engaged (every argument one row a pose)."""
    n = len(lo)
    beta = np.asarray(kin.beta, dtype=float)
    cb, sb, o2x, o2y = _o2_in_s1(kin)
    # a CS arc centred at distance W/2 from O2: Q = |K|^2 - r^2 (`fitted_piece_constants`); the line at Q
    circles = [(K[:, k, 4] * 0.5, np.sqrt(np.maximum(K[:, k, 4] ** 2 * 0.25 - K[:, k, 3], 0.0))) for k in (0, 2)]
    px, py, valid, seg, kind = _fitted_candidates(t, o2x, o2y, circles, K[:, 1, 3], lo, hi, rt)   # (m, n)
    R2 = px * px + py * py
    cols = np.arange(n)
    # the flank's extreme radii: among its ends and the points nearest to and farthest from O2
    ext_valid, ext_R2 = valid[EXTREME_ROWS], R2[EXTREME_ROWS]
    kmin = EXTREME_ROWS[np.argmin(np.where(ext_valid, ext_R2, np.inf), axis=0)]
    kmax = EXTREME_ROWS[np.argmax(np.where(ext_valid, ext_R2, -np.inf), axis=0)]
    overlap = np.minimum(np.sqrt(R2[kmax, cols]), hi) - np.maximum(np.sqrt(R2[kmin, cols]), lo)
    engaged = overlap >= 0.0
    with np.errstate(invalid="ignore"):
        inside = valid & (R2 >= ((lo - SPAN_TOL) ** 2)[None]) & (R2 <= ((hi + SPAN_TOL) ** 2)[None])
    c_i, r_i = np.nonzero(inside)
    Ri = np.sqrt(R2[c_i, r_i])
    piece = (Ri < rt[r_i, 0]).astype(int) + (Ri < rt[r_i, 1])
    Kf = K.reshape(n, 15)
    A, S, Pc, Q, W = (Kf[r_i, 5 * piece + j] for j in range(5))
    with np.errstate(invalid="ignore"):
        h_i = A + S * np.arccos((Pc * Ri * Ri + Q) / (W * Ri)) - (np.arctan2(px[c_i, r_i], py[c_i, r_i]) + beta[r_i])
    h = np.full(R2.shape, np.inf)
    h[c_i, r_i] = np.where(np.isfinite(h_i), h_i, np.inf)
    k = np.argmin(h, axis=0)
    Ra = np.sqrt(R2[k, cols])
    ka = kind[k]
    ka = np.where((ka == 1) & (np.abs(Ra - lo) <= SPAN_TOL), 1, np.where((ka == 2) & (np.abs(Ra - hi) <= SPAN_TOL), 2, 0))
    pick = np.stack([k, kmin, kmax])
    u = _u_of(t, seg[pick], px[pick, cols] + o2x, py[pick, cols] + o2y)
    slope = _gap_slope(t, kin, cb, sb, px[k, cols], py[k, cols], o2x, o2y, seg[k], ka, Kf, rt)
    return {"gap": np.where(engaged, h[k, cols], np.nan), "slope": np.where(engaged, slope, np.nan),
            "u": u[0], "seg": seg[k], "kind": ka, "engaged": engaged, "overlap": overlap,
            "u_rmin": u[1], "seg_rmin": seg[kmin], "u_rmax": u[2], "seg_rmax": seg[kmax]}


def fitted_overlap(t, kin, lo, hi):
    """The length of the common radial span of the right flank of tooth t at the poses of kin (n,) and the
    span [lo, hi] (negative: none): `fitted_gap`'s overlap, from the flank's points nearest to and
    farthest from O2 only (its ends, the arcs' points on the line through O2 and their centres, the
    line's foot), for the end-of-engagement roots."""
    t = _rows(t, np.asarray(kin.beta).shape[0])
    _, _, o2x, o2y = _o2_in_s1(kin)
    sg, cg = np.sin(t.gamma), np.cos(t.gamma)
    r2 = []
    for cx, cy, rho, sgn, psi_end in ((t.O_a[0], t.O_a[1], t.rho_a, 1.0, t.psi_a),
                                      (t.O_f[0], t.O_f[1], t.rho_f, -1.0, t.psi_d)):
        kx, ky = cx - o2x, cy - o2y
        kn = np.hypot(kx, ky)
        for s in (1.0, -1.0):                          # along the line through O2 and the centre
            on = _on_arc(sgn * s * kx / kn, sgn * s * ky / kn, sg, cg, psi_end)
            r2.append(np.where(on, (kn + sgn * s * rho) ** 2, np.nan))
        for psi in (psi_end, t.gamma):                 # the arc's ends
            px, py = kx + sgn * rho * np.cos(psi), ky + sgn * rho * np.sin(psi)
            r2.append(px * px + py * py)
    wx, wy = t.B[0] - o2x, t.B[1] - o2y
    s_foot = -(wx * sg - wy * cg)
    fx, fy = wx + s_foot * sg, wy - s_foot * cg
    r2.append(np.where((s_foot >= 0.0) & (s_foot <= t.l2 - t.l1), fx * fx + fy * fy, np.nan))
    R2 = np.stack(r2)
    return (np.minimum(np.sqrt(np.nanmax(R2, axis=0)), hi) - np.maximum(np.sqrt(np.nanmin(R2, axis=0)), lo))


def _gap_slope(t, kin, cb, sb, px, py, o2x, o2y, seg, kind, Kf, rt):
    """d gap / d phi1 at the active flank point (px, py) (relative to O2 in S1): at a stationary point or an
    end of the flank the point is held (envelope), at a crossing of the span's end it slides along the
    flank so that its radius stays there. theta clockwise from +y; w_perp = (w_y, -w_x) = d/dtheta of w."""
    x2, y2 = cb * px + sb * py, -sb * px + cb * py            # the point in S2
    sgn_, cgn = np.sin(kin.g), np.cos(kin.g)
    # r2 = Rot_beta r1 + T(phi1): d r2 = beta' (r2 - T)_perp + T'
    tx, ty = kin.rho * sgn_, kin.rho * cgn
    dx2 = kin.dbeta * (y2 - ty) + kin.drho * sgn_ + kin.rho * kin.dg * cgn
    dy2 = -kin.dbeta * (x2 - tx) + kin.drho * cgn - kin.rho * kin.dg * sgn_
    R2 = x2 * x2 + y2 * y2
    R = np.sqrt(R2)
    dR = (x2 * dx2 + y2 * dy2) / R
    dth = (y2 * dx2 - x2 * dy2) / R2
    # the flank's direction of increasing u, in S1, then S2
    ax, ay = px + o2x, py + o2y                                # the point in S1
    cx = np.where(seg == 0, t.O_a[0], t.O_f[0])
    cy = np.where(seg == 0, t.O_a[1], t.O_f[1])
    rho = np.where(seg == 0, t.rho_a, -t.rho_f)
    ux = np.where(seg == 1, np.sin(t.gamma), (ay - cy) / rho)
    uy = np.where(seg == 1, -np.cos(t.gamma), -(ax - cx) / rho)
    tx2, ty2 = cb * ux + sb * uy, -sb * ux + cb * uy
    R_u = (x2 * tx2 + y2 * ty2) / R
    th_u = (y2 * tx2 - x2 * ty2) / R2
    # theta_CS'(R) of the piece at R: theta = A + S arccos(z), z = (P R^2 + Q) / (W R)
    rows = np.arange(len(R))
    piece = (R < rt[:, 0]).astype(int) + (R < rt[:, 1])
    S, P, Q, W = (Kf[rows, 5 * piece + j] for j in (1, 2, 3, 4))
    z = (P * R2 + Q) / (W * R)
    with np.errstate(invalid="ignore", divide="ignore"):
        dcs = -S * (P * R2 - Q) / (W * R2) / np.sqrt(1.0 - z * z)
        held = dcs * dR - dth
        sliding = -(dth - th_u * dR / R_u)
    return np.where(kind > 0, sliding, held)
