"""Gaps, tooth pairs and the interference margin (MODEL.md §7).

gap_R(phi) = r_c * min over R of (theta_CS(R) - theta_FS(R; phi)), R over the radii both flanks span
(theta clockwise from +y2). The FS flank is sampled along u and mapped to S2; the minimum is taken over
those samples that lie in the common span, over the two ends of the span (interpolated on the FS
flank) and, where the least sample is interior, over the vertex of the parabola through it and its
neighbours. gap_L(phi) = gap_R(-phi).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .profile import FlexsplineTooth
from .roots import bracketed_roots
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
class BacklashResult:
    pairs: PairBacklash
    max: float
    mean: float
    std: float
    margin: float            # least gap of either flank over all poses (mm; NaN: never engaged)
    margin_phi: float        # pose of the right flank's least gap (rad)
    margin_kind: str         # "grid", "zoom" (an interior minimum) or "edge" (an end of engagement)
    margin_phi1: float       # its phi1
    engaged_pairs: int
    curve_phi: np.ndarray    # the right flank's gap on the pose grid, for figures
    curve_gap: np.ndarray
    minima: tuple = ()       # the refined local least gaps (gap mm, phi1 rad, "zoom" or "edge")


class GapModel:
    """The right flank's gap against one CS flank, at any poses."""

    def __init__(self, tooth: FlexsplineTooth, wave: NeutralCurve, cs: FlankTable, r_c: float, n_u: int):
        self.tooth, self.wave, self.cs, self.r_c = tooth, wave, cs, r_c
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

    def overlap(self, phi1):
        """Length of the common radial span (negative: no overlap)."""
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
        cands, engaged = self.candidates(phi1)
        best = np.min(np.concatenate([v for _, v, _ in cands], axis=1), axis=1)
        return np.where(engaged, self.r_c * best, np.nan)

    def active(self, phi1):
        """For each pose: (kind, index) of the candidate that is the gap (see `candidates`)."""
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


def analyse_backlash(model: GapModel, z_f: int, n_pose: int) -> BacklashResult:
    wave = model.wave
    # tooth pairs j = 0 .. Zf/4
    j = np.arange(z_f // 4 + 1)
    phi_j = j * 2.0 * math.pi / z_f
    phi1_j = wave.phi1_of_phi(phi_j)
    g_r = model.gap(phi1_j)
    g_l = model.gap(-phi1_j)
    engaged = np.isfinite(g_r) & np.isfinite(g_l)
    blash = np.where(engaged, g_r + g_l, np.nan)
    pairs = PairBacklash(phi_j, g_l, g_r, blash, engaged)
    e = blash[engaged]
    # the least gap over every pose: a grid, then each low local minimum and each end of engagement refined
    grid = np.linspace(-0.5 * math.pi, 0.5 * math.pi, n_pose)
    curve = model.gap(grid)
    margin, at, kind, minima = math.nan, math.nan, "none", ()
    if np.any(np.isfinite(curve)):
        cands = _refine_minima(model, grid, curve)
        margin, at, kind = min(cands, key=lambda c: c[0])
        minima = tuple(c for c in cands if c[2] != "grid")
    return BacklashResult(pairs, float(e.max()) if e.size else math.nan,
                          float(e.mean()) if e.size else math.nan, float(e.std()) if e.size else math.nan,
                          margin, float(wave.phi_of_phi1(at)) if math.isfinite(at) else math.nan, kind, at,
                          int(engaged.sum()), wave.phi_of_phi1(grid), curve, minima)


def _refine_minima(model: GapModel, grid, curve, n_local: int = 3):
    finite = np.isfinite(curve)
    c = np.where(finite, curve, np.inf)
    cands = [(float(c[i]), float(grid[i]), "grid") for i in np.nonzero(finite)[0]]
    # ends of engagement: the pose where the common span closes, found exactly
    edges = np.nonzero(np.diff(finite.astype(int)) != 0)[0]
    if edges.size:
        a, b = grid[edges], grid[edges + 1]
        roots = bracketed_roots(model.overlap, a, b)
        # evaluate just inside the engaged side
        for r, lo_in in zip(roots, finite[edges]):
            for x in (r, r - 1e-12 if lo_in else r + 1e-12):
                g = model.gap(np.array([x]))[0]
                if np.isfinite(g):
                    cands.append((float(g), float(x), "edge"))
                    break
    # interior local minima: zoom in on all of them at once
    loc = [i for i in range(1, len(c) - 1) if finite[i] and c[i] <= c[i - 1] and c[i] <= c[i + 1]]
    loc = sorted(loc, key=lambda i: c[i])[:n_local]
    if loc:
        cands.extend(_zoom_minima(model, grid[np.array(loc) - 1], grid[np.array(loc) + 1]))
    return cands


def _zoom_minima(model: GapModel, lo, hi):
    """The refined least gap in each bracket [lo_i, hi_i], as candidates (`zoom_minima`)."""
    best_g, best_x = zoom_minima(lambda x: model.gap(x.ravel()).reshape(x.shape), lo, hi)
    return [(float(g), float(x), "zoom") for g, x in zip(best_g, best_x) if np.isfinite(g)]


def zoom_minima(gap, lo, hi, n: int = 17, rounds: int = 6):
    """Minimise the gap in each bracket [lo_i, hi_i]: sample n poses, shrink around the least sample,
    repeat. gap maps poses x (brackets, n) to gaps of the same shape (NaN: not engaged). Returns the
    least gap of each bracket (inf where none is engaged) and its pose."""
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    t = np.linspace(0.0, 1.0, n)
    best_x, best_g = 0.5 * (lo + hi), np.full(lo.shape, np.inf)
    for _ in range(rounds):
        x = lo[:, None] + (hi - lo)[:, None] * t[None, :]
        g = np.nan_to_num(gap(x), nan=np.inf)
        k = np.argmin(g, axis=1)
        rows = np.arange(len(lo))
        better = g[rows, k] < best_g
        best_g = np.where(better, g[rows, k], best_g)
        best_x = np.where(better, x[rows, k], best_x)
        step = (hi - lo) / (n - 1)
        lo, hi = np.maximum(lo, x[rows, k] - step), np.minimum(hi, x[rows, k] + step)
    return best_g, best_x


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
    engagement (continuous in the design while it exists, unlike grid poses, which enter and leave
    the engaged range), and the margin itself where it is a grid value."""
    els = list(result.minima)
    if result.margin_kind == "grid" or not els:
        els.append((result.margin, result.margin_phi1, result.margin_kind))
    return els


def smooth_metrics(result: BacklashResult, tau: float) -> dict[str, float]:
    """The smooth variants (mm; tau in mm) of the backlash maximum (log-sum-exp over the engaged pairs)
    and of the interference margin (log-sum-exp minimum over `smooth_elements`).
    `BacklashSensitivity.smooth_summary` differentiates the same."""
    p = result.pairs
    return {"max": soft_extreme(p.backlash[p.engaged], tau, "max")[0],
            "margin": soft_extreme([v for v, _, _ in smooth_elements(result)], tau, "min")[0]}
