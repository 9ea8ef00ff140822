"""Gaps, tooth pairs, the least gap and the interference margin (MODEL.md §7).

gap_R(phi) = r_c * min over R of (theta_CS(R) - theta_FS(R; phi)), R over the radii both flanks span
(theta clockwise from +y2); gap_L(phi) = gap_R(-phi). Against the fitted CS the minimum is exact
(`fitted_gap`: closed-form candidate points, see there). Against the conjugate CS (a table of points)
the FS flank is sampled along u and mapped to S2; the minimum is taken over those samples that lie in
the common span, over the two ends of the span (interpolated on the FS flank) and, where the least
sample is interior, over the vertex of the parabola through it and its neighbours (`gap_candidates`).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..metrics import EXACT_PROFILES, METRIC
from ..numerics.roots import (
    bounded_steps,
    bracketed_roots,
    brent_steps,
    lockstep,
    mapped,
)
from .gaps import ExactGap, SampledGap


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
    cv: float                # std / mean
    working_mean: float      # the mean and the max of the engaged pairs in the working zone (NaN: none)
    working_max: float
    least_gap: LocalGap      # the least gap of either flank over every engaged pose
    margin: LocalGap         # the interference margin: the least gap beyond the contact basin's walls
    g0: float                # the basin's least gap (mm)
    basin: tuple             # phi (rad) of the first and the last primary contact
    walls: tuple             # phi (rad) of the entry and the exit wall; NaN: that side has none
    engaged_pairs: int
    curve_phi: np.ndarray    # the right flank's gap on the pose grid, for figures
    curve_gap: np.ndarray
    minima: tuple = ()       # the refined local least gaps (gap mm, phi1 rad, "zoom" or "edge", beyond the walls)


def backlash_result(phi_j, g_r, g_l, stats, lg: "LeastGaps", row: int, own, phis, curve_phi, curve) -> BacklashResult:
    """The BacklashResult of one design: its pairs' gaps g_r, g_l at the pair poses phi_j, the stats of
    the engaged pairs' backlash, and row `row` of the least gaps lg over the pose grid: own, the
    indices of its candidates (lg.cand) in their order; phis, phi (rad) of its least gap, margin, basin
    (2) and walls (2) (`least_gap_phis`); curve, its gap at the grid poses curve_phi (phi, rad). stats:
    the row of `pair_stats` (max, mean, std, cv, working mean, working max)."""
    engaged = np.isfinite(g_r) & np.isfinite(g_l)
    pairs = PairBacklash(phi_j, g_l, g_r, np.where(engaged, g_r + g_l, np.nan), engaged)
    cd = lg.cand
    minima = tuple((float(v), float(x), GAP_KINDS[k], bool(c)) for v, x, k, c in
                   zip(cd["value"][own], cd["phi1"][own], cd["kind"][own], cd["counted"][own]) if k != 0)
    phis = [float(v) for v in phis]

    def local(v, x, k, ph):
        return LocalGap(float(v[row]), float(x[row]), ph, GAP_KINDS[k[row]] if k[row] >= 0 else "none")

    return BacklashResult(pairs, *(float(v) for v in stats),
                          local(lg.least, lg.least_phi1, lg.least_kind, phis[0]),
                          local(lg.margin, lg.margin_phi1, lg.margin_kind, phis[1]),
                          float(lg.g0[row]), tuple(phis[2:4]), tuple(phis[4:6]), int(engaged.sum()), curve_phi, curve,
                          minima)


def least_gap_phi1(lg: "LeastGaps") -> np.ndarray:
    """(nd, 6): phi1 of each design's least gap, margin, basin (2) and walls (2), the poses `backlash_result`
    reports in phi (NaN: none)."""
    return np.column_stack((lg.least_phi1, lg.margin_phi1, lg.basin, lg.walls))


def candidates_by_row(lg: "LeastGaps", nd: int) -> list:
    """The indices of each design's candidates in lg.cand, in their order there."""
    rows = lg.cand["rows"]
    order = np.argsort(rows, kind="stable")
    bounds = np.searchsorted(rows[order], np.arange(nd + 1))
    return [order[bounds[r]:bounds[r + 1]] for r in range(nd)]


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
    prev = np.column_stack((np.full(nd, -1), prev[:, :-1]))
    nxt = np.minimum.accumulate(np.where(point, slots, L)[:, ::-1], axis=1)[:, ::-1]
    nxt = np.column_stack((nxt[:, 1:], np.full(nd, L)))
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
    gap(rows, x) or (gaps, slopes d gap/d phi1), as `zoom_minima` takes it (`profile_backlash`)."""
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
    g_all = _nonempty(gap, np.concatenate((er, er, bd, bd)), np.concatenate((roots, inner, basin[bd, 0], basin[bd, 1])))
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
    rows = np.concatenate((gr, er, zr[fz]))
    value = np.concatenate((curve[gr, gi], ge, zg[fz]))
    x = np.concatenate((grid[gi], xe, zx[fz]))
    kind = np.concatenate((np.zeros(gr.size, int), np.ones(er.size, int), np.full(int(fz.sum()), 2)))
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
    first = order[np.concatenate(([True], r[order][1:] != r[order][:-1]))] if order.size else order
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
    t_side = np.concatenate((np.clip(t - probe, 0.0, 1.0), np.clip(t + probe, 0.0, 1.0)))
    g_fin, _ = call(np.concatenate((x_c, np.tile(lo_b, 2) + t_side * np.tile(w_b, 2))), np.concatenate((c, b_i, b_i)))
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


def smooth_margin_elements(lg: "LeastGaps"):
    """(rows, values, phi1, kinds) of the elements of every design's smooth margin: its refined local
    minima and ends of engagement beyond the walls (continuous in the design while they exist, unlike grid
    poses, which enter and leave the engaged range), and the margin itself where it is a grid value or there
    are none."""
    cd = lg.cand
    use = cd["counted"] & (cd["kind"] != 0)
    rows = cd["rows"][use]
    nd = len(lg.margin)
    has = np.bincount(rows, minlength=nd) > 0
    add = np.nonzero(np.isfinite(lg.margin) & ((lg.margin_kind == 0) | ~has))[0]
    return (np.r_[rows, add], np.r_[cd["value"][use], lg.margin[add]], np.r_[cd["phi1"][use], lg.margin_phi1[add]],
            np.r_[cd["kind"][use], lg.margin_kind[add]])


def soft_extremes(rows, values, n: int, tau: float, sense: str) -> np.ndarray:
    """`soft_extreme` of the values of each of n groups (rows: the group of each value), all at once;
    NaN for a group without values."""
    s = -1.0 if sense == "min" else 1.0
    z = s * np.asarray(values, dtype=float) / tau
    top = np.full(n, -np.inf)
    np.maximum.at(top, rows, z)
    total = np.bincount(rows, np.exp(z - top[rows]), minlength=n)
    with np.errstate(divide="ignore", invalid="ignore"):
        out = s * tau * (top + np.log(total))
    return np.where(np.isfinite(top), out, np.nan)


# -- the backlash of every design against one CS profile (the stage) ------------------------------------------
@dataclass(frozen=True)
class ProfileBacklash:
    """The backlash of a batch's designs against one CS profile (`profile_backlash`), what `parts` and the
    derivatives read of it: the designs dd that have the CS; the gap source (`gaps.ExactGap`,
    `gaps.SampledGap`); the tooth pairs' rows, pose indices and gaps (gap (rows,), mm; g_r, g_l (len(dd),
    pairs)), with the active points' fields (`active`: u, kind of the exact gap; empty for the sampled
    one); stats, the rows of `pair_stats`; curve (len(dd), n_gap_pose), the right flank's gap over the gap
    grid; lg, the least gaps (`LeastGaps`); margin and least_gap, (phi1, kind) of each; elements, (rows of
    dd, phi1, kind) of the smooth margin's elements (None without smoothing)."""

    dd: np.ndarray
    source: object
    rows: np.ndarray
    pose: np.ndarray
    gap: np.ndarray
    active: dict
    g_r: np.ndarray
    g_l: np.ndarray
    stats: np.ndarray
    curve: np.ndarray
    lg: LeastGaps
    margin: tuple
    least_gap: tuple
    elements: tuple | None


def profile_backlash(ds, prof: str, tables, basin, tau: float):
    """The backlash metrics of every design of ds (`grid.Designs`) against CS profile prof, whose flanks
    (a `FlankTable` or None per design) are tables ("fitted", "given": double circular arcs, the exact gap;
    "conjugate": the sampled one; either a source of `gaps`), basin (nd, 2) each design's primary contacts'
    phi1 range; tau (mm) > 0: the smooth maximum and margin. Returns (metrics {(name, prof): (nd,)} in
    reported units, the `ProfileBacklash`; None where no design has the CS)."""
    nd, sh = ds.nd, ds.sh
    names = (*PAIR_STATS, "interference_margin_um", "least_gap_um", "interference_at_phi_deg", "least_gap_at_phi_deg",
             "engaged_pairs")
    out = {(name, prof): np.full(nd, np.nan) for name in names}
    dd = np.nonzero([f is not None for f in tables])[0]
    if dd.size == 0:
        return out, None
    src = ExactGap(ds, prof, tables) if prof in EXACT_PROFILES else SampledGap(ds, tables)
    nj = len(sh.phi_j)
    rd, pose = src.pair_rows(dd)
    gp, active = src.pairs(rd, pose)
    g2 = gp.reshape(len(dd), 2 * nj)
    g_r, g_l = g2[:, :nj], g2[:, nj:]
    engaged = np.isfinite(g_r) & np.isfinite(g_l)
    blash = np.where(engaged, g_r + g_l, np.nan)
    stats = pair_stats(blash, engaged, sh.working)
    for k, name in enumerate(PAIR_STATS):
        out[(name, prof)][dd] = stats[:, k] * METRIC[name].scale
    out[("engaged_pairs", prof)][dd] = engaged.sum(axis=1)
    # over the path: the grid, the ends of engagement and the zoomed local minima
    curve = src.curve(dd)
    lg = least_gaps(sh.gap_grid, curve, basin[dd], sh.numerics.contact_tolerance,
                    lambda r, x: src.at(dd[r], x), lambda r, x: src.overlap(dd[r], x), lambda r, x: src.zoom(dd[r], x))
    for name, v in (("interference_margin_um", lg.margin), ("least_gap_um", lg.least),
                    ("interference_at_phi_deg", ds.phi(lg.margin_phi1, dd)),
                    ("least_gap_at_phi_deg", ds.phi(lg.least_phi1, dd))):
        out[(name, prof)][dd] = v * METRIC[name].scale
    elements = None
    if tau > 0.0:
        els = smooth_margin_elements(lg)
        soft = {"backlash_max_um": soft_extremes(np.nonzero(engaged)[0], blash[engaged], len(dd), tau, "max"),
                "interference_margin_um": soft_extremes(els[0], els[1], len(dd), tau, "min")}
        for name, v in soft.items():
            out[(name, prof)][dd] = v * METRIC[name].scale
        elements = (els[0], els[2], els[3])      # rows of dd, phi1, kind
    return out, ProfileBacklash(dd, src, rd, pose, gp, active, g_r, g_l, stats, curve, lg,
                                (lg.margin_phi1, lg.margin_kind), (lg.least_phi1, lg.least_kind), elements)


def design_curves(ds, r: ProfileBacklash | None) -> list:
    """Per design (None without the CS profile): the backlash of each tooth pair (mm; NaN: not engaged) at
    the pairs' phi, and the right flank's gap over the path (mm) at the gap grid's phi (rad)."""
    out = [None] * ds.nd
    if r is None:
        return out
    phi = ds.phi(np.broadcast_to(ds.sh.gap_grid, (len(r.dd), len(ds.sh.gap_grid))), r.dd[:, None])
    for i, d in enumerate(r.dd):
        out[d] = {"backlash": r.g_r[i] + r.g_l[i], "gap_phi": phi[i], "gap": r.curve[i]}
    return out


PAIR_STATS = ("backlash_max_um", "backlash_mean_um", "backlash_std_um", "backlash_cv", "backlash_working_mean_um",
              "backlash_working_max_um")     # `pair_stats`' columns


def pair_stats(backlash, engaged, working, d_backlash=None):
    """(rows, 6): `PAIR_STATS` of each row's engaged tooth pairs' backlash (rows, pairs) - max, mean, the
    population std about the mean (as numpy's), cv = std / mean - and the mean and max of the engaged pairs
    in the working zone (working (pairs,): MODEL.md §7); NaN where a row has no such pair.

    d_backlash (rows, pairs, n): the pairs' d/dp; then (stats, d_stats (rows, 6, n)): a max takes its active
    pair's derivative (the first of a tie), std's is 0 where std is 0, NaN where a row has no such pair."""
    def top_mean(use):
        n = use.sum(axis=1)
        with np.errstate(invalid="ignore", divide="ignore"):
            top = np.max(np.where(use, backlash, -np.inf), axis=1)
            mean = np.sum(np.where(use, backlash, 0.0), axis=1) / n
        return np.where(n > 0, top, np.nan), np.where(n > 0, mean, np.nan), n

    top, mean, n = top_mean(engaged)
    w_use = engaged & working[None, :]
    w_top, w_mean, w_n = top_mean(w_use)
    with np.errstate(invalid="ignore", divide="ignore"):
        dev = np.where(engaged, backlash - mean[:, None], 0.0)
        std = np.where(n > 0, np.sqrt(np.sum(dev * dev, axis=1) / n), np.nan)
        cv = std / mean
    stats = np.column_stack((top, mean, std, cv, w_mean, w_top))
    if d_backlash is None:
        return stats

    def d_top_mean(use, count):
        rows = np.arange(len(use))
        active = np.argmax(np.where(use, backlash, -np.inf), axis=1)
        with np.errstate(invalid="ignore", divide="ignore"):
            d_mean = np.sum(np.where(use[..., None], d_backlash, 0.0), axis=1) / count[:, None]
        none = (count == 0)[:, None]
        return np.where(none, np.nan, d_backlash[rows, active]), np.where(none, np.nan, d_mean)

    d_top, d_mean = d_top_mean(engaged, n)
    d_w_top, d_w_mean = d_top_mean(w_use, w_n)
    with np.errstate(invalid="ignore", divide="ignore"):
        d_dev = np.where(engaged[..., None], d_backlash - d_mean[:, None, :], 0.0)
        d_std = np.sum(dev[..., None] * d_dev, axis=1) / n[:, None] / std[:, None]
        d_std = np.where((std == 0)[:, None], 0.0, d_std)
        d_cv = (d_std * mean[:, None] - std[:, None] * d_mean) / (mean * mean)[:, None]
    d_stats = np.stack((d_top, d_mean, d_std, d_cv, d_w_mean, d_w_top), axis=1)
    return stats, np.where((n > 0)[:, None, None], d_stats, np.nan)
