"""The gap's derivative at given poses, from two sources behind one interface, as `engine.gaps` computes
the gap: `ExactGapGrad` (against a double-arc CS: the active point of the exact gap) and `SampledGapGrad`
(against the conjugate CS: the active candidate of the sampled gap). Each has gap(d, phi1, ex=None) (gap_R,
d/dp, d/dphi1) and edge_pose(d, phi1) (the motion of the pose where the common span closes)."""
from __future__ import annotations

import numpy as np

from .graphs import Graphs
from .profiles import conjugate_theta, fitted_theta


class ExactGapGrad:
    """The exact gap's derivative against a double-arc CS: graphs (`Graphs`), source (the engine's
    `gaps.ExactGap` of the profile), tables (each design's `FlankTable` of it, or None), dc (nd, 6, n) the
    motion of its circles. FOUND: the fields of the recorded pairs that give the active points."""

    FOUND = ("u", "kind")

    def __init__(self, graphs: Graphs, source, tables, dc):
        self.gr, self.src, self.tables, self.dc = graphs, source, tables, dc

    def theta(self, d, R):
        """theta_CS(R) of designs d at radii R, d/dp at fixed R and d/dR (`profiles.fitted_theta`)."""
        return fitted_theta(self.tables, d, R, self.dc, self.gr.n)

    def gap(self, d, phi1, ex=None):
        """gap_R (mm) of designs d at poses phi1 with its d/dp (N, n) and d/dphi1, from the active point of
        `gap.fitted_gap` (ex: {"u", "kind"} as the engine found it; else worked out again): a stationary
        point of the gap along the flank (envelope: held at fixed u), an end of the flank, or a crossing of
        the span's end (kind 1: the band's lo, 2: hi), which stays on it as it moves. The gap is an angle
        times r_c, which moves too."""
        gr = self.gr
        if ex is None:
            ex = self.src.fields(d, gr.b.kin(phi1, d), ("u", "kind"))
        u = ex["u"]
        span_end = np.where((ex["kind"] == 1)[:, None], gr.dgear[d, 1], gr.dgear[d, 2])
        return active_gap_grads(gr.point_partials(d, u, phi1), ex["kind"] > 0, gr.end_motion(d, u),
                                lambda R: self.theta(d, R), gr.b.r_c[d], span_end, gr.dgear[d, 0])

    def edge_pose(self, d, phi1):
        """d(pose where the common span closes)/dp (N, n): the fitted CS spans the band (which moves with
        the gear set only)."""
        gr, n = self.gr, len(d)
        ex = self.src.fields(d, gr.b.kin(phi1, d), ("u_rmin", "u_rmax"))
        u = np.r_[ex["u_rmin"], ex["u_rmax"]]
        dd, ph = np.r_[d, d], np.r_[phi1, phi1]
        R, _, Rp, _, Ru, _, Rf, _ = gr.point_partials(dd, u, ph)
        dR = Rp + Ru[:, None] * gr.end_motion(dd, u)
        return edge_pose_grads(R[:n], R[n:], dR[:n], dR[n:], Rf[:n], Rf[n:], self.src.lo[d], self.src.hi[d],
                               gr.dgear[d, 1], gr.dgear[d, 2])


class SampledGapGrad:
    """The sampled gap's derivative against the conjugate CS: graphs (`Graphs`), source (the engine's
    `gaps.SampledGap`), tabs (`ProfileGrads.conjugate_tables`: each design's CS points with their motion).
    FOUND: no field of the recorded pairs is needed."""

    FOUND = ()

    def __init__(self, graphs: Graphs, source, tabs):
        self.gr, self.src, self.tabs = graphs, source, tabs

    def theta(self, d, R):
        """theta_CS(R) of designs d at radii R, d/dp at fixed R and d/dR (`profiles.conjugate_theta`)."""
        return conjugate_theta(self.tabs, d, R, self.gr.n)

    def samples_at(self, d, phi1, idx):
        """R, theta of the FS flank samples idx of designs d at poses phi1 (they move with l3), with d/dp and
        d/dphi1: (R, th, dR (N, n), dth (N, n), dRf, dthf)."""
        su = self.src.su
        n_u = su.shape[1]
        R, th, Rp, thp, Ru, thu, dRf, dthf = self.gr.point_partials(d, su[d, idx], phi1)
        du = (idx / (n_u - 1))[:, None] * self.gr.dl[d, 2]
        return R, th, Rp + Ru[:, None] * du, thp + thu[:, None] * du, dRf, dthf

    def span_motion(self, d):
        """d(lowest, highest radius)/dp (N, n) of the conjugate CS of designs d: its end points'."""
        n = self.gr.n
        return (np.array([self.tabs[k][2][0] for k in d]).reshape(-1, n),
                np.array([self.tabs[k][2][-1] for k in d]).reshape(-1, n))

    def gap(self, d, phi1, ex=None):
        """gap_R (mm) of designs d at poses phi1, from the FS flank samples, with its d/dp (N, n) and
        d/dphi1: the derivative of the candidate that is active in the numeric solution
        (`gaps.SampledGap.active`) - a sample, the vertex of the parabola through the least sample and its
        neighbours, or an end of the common span (the FS flank interpolated between two samples there);
        ex is not needed."""
        src, N, n = self.src, len(d), self.gr.n
        kind, k, R_num = src.active(d, phi1)
        rows = np.arange(N)
        i_min, i_max = np.argmin(R_num, axis=1), np.argmax(R_num, axis=1)
        lo_cs, hi_cs = src.lo[d], src.hi[d]
        is_v, is_lo, is_hi = kind == 1, kind == 2, kind == 3
        own_lo, own_hi = R_num[rows, i_min] >= lo_cs, R_num[rows, i_max] <= hi_cs
        ext = np.where(is_lo, i_min, i_max)
        edge = is_lo | is_hi
        cols = np.stack([np.where(is_v | edge, k - 1, k), k, np.where(is_v, k + 1, np.where(edge, ext, k))], axis=1)
        R, th, dR, dth, dRf, dthf = (x.reshape(N, 3, *x.shape[1:]) for x in
                                     self.samples_at(np.repeat(d, 3), np.repeat(phi1, 3), cols.ravel()))
        t, tp, tR = self.theta(np.repeat(d, 3), R.ravel())
        t, tp, tR = t.reshape(N, 3), tp.reshape(N, 3, n), tR.reshape(N, 3)
        y = t - th
        gy = tp + tR[..., None] * dR - dth
        fy = tR * dRf - dthf
        v, g, gf = y[:, 1].copy(), gy[:, 1].copy(), fy[:, 1].copy()
        if is_v.any():
            y0, y1, y2 = y[is_v, 0], y[is_v, 1], y[is_v, 2]
            D, C = y2 - y0, y0 - 2 * y1 + y2
            w = np.stack([D / (4 * C) + D * D / (8 * C * C), 1 - D * D / (4 * C * C),
                          -D / (4 * C) + D * D / (8 * C * C)], axis=1)
            v[is_v] = y1 - D * D / (8 * C)
            g[is_v] = np.einsum("nj,njk->nk", w, gy[is_v])
            gf[is_v] = np.einsum("nj,nj->n", w, fy[is_v])
        if edge.any():
            d_lo, d_hi = self.span_motion(d[edge])
            e_lo = is_lo[edge]
            own = np.where(is_lo, own_lo, own_hi)[edge]
            Re = np.where(own, R[edge, 2], np.where(e_lo, lo_cs[edge], hi_cs[edge]))
            dRe = np.where(own[:, None], dR[edge, 2], np.where(e_lo[:, None], d_lo, d_hi))
            dRef = np.where(own, dRf[edge, 2], 0.0)
            Ra, Rb, dRa, dRb, fa, fb = R[edge, 0], R[edge, 1], dR[edge, 0], dR[edge, 1], dRf[edge, 0], dRf[edge, 1]
            tha, thb, dtha, dthb = th[edge, 0], th[edge, 1], dth[edge, 0], dth[edge, 1]
            den = Ra - Rb
            w = (Ra - Re) / den
            dw = ((dRa - dRe) * den[:, None] - (Ra - Re)[:, None] * (dRa - dRb)) / (den ** 2)[:, None]
            dwf = ((fa - dRef) * den - (Ra - Re) * (fa - fb)) / den ** 2
            te, tpe, tRe = self.theta(d[edge], Re)
            v[edge] = te - (tha + w * (thb - tha))
            g[edge] = (tpe + tRe[:, None] * dRe - (dtha + w[:, None] * (dthb - dtha) + (thb - tha)[:, None] * dw))
            gf[edge] = tRe * dRef - (dthf[edge, 0] + w * (dthf[edge, 1] - dthf[edge, 0]) + (thb - tha) * dwf)
        r_c = self.gr.b.r_c[d]
        return r_c * v, r_c[:, None] * g + v[:, None] * self.gr.dgear[d, 0], r_c * gf

    def edge_pose(self, d, phi1):
        """d(pose where the common span closes)/dp (N, n): the conjugate CS spans its end points."""
        n = len(d)
        _, _, R_num = self.src.active(d, phi1)
        idx = np.r_[np.argmin(R_num, axis=1), np.argmax(R_num, axis=1)]
        R, _, dR, _, Rf, _ = self.samples_at(np.r_[d, d], np.r_[phi1, phi1], idx)
        d_lo, d_hi = self.span_motion(d)
        return edge_pose_grads(R[:n], R[n:], dR[:n], dR[n:], Rf[:n], Rf[n:], self.src.lo[d], self.src.hi[d],
                               d_lo, d_hi)


def active_gap_grads(partials, span, du_held, cs_theta, r_c, d_span, d_rc):
    """gap_R (mm) at the active points of `gap.fitted_gap`, with its d/dp (n, np) and d/dphi1.

    partials: `Graphs.point_partials` of the points; span: where the point is a crossing of an end of the CS
    span (u moves so that R stays there - at the end, which moves by d_span (n, np) - with the design and
    the pose); elsewhere the point moves by du_held (n, np): it is held (a stationary point: envelope) or
    moves with its flank end. cs_theta(R): theta_CS, d theta/dp at fixed R, d theta/dR. r_c (n,) moves by
    d_rc (n, np)."""
    R, th, Rp, thp, Ru, thu, Rf, thf = partials
    du, duf = du_held.copy(), np.zeros(len(R))
    with np.errstate(divide="ignore", invalid="ignore"):     # a flank tangent to the span's end: inf
        du[span] = (d_span[span] - Rp[span]) / Ru[span, None]
        duf[span] = -Rf[span] / Ru[span]
    dR, dth = Rp + Ru[:, None] * du, thp + thu[:, None] * du
    dRf, dthf = Rf + Ru * duf, thf + thu * duf
    t, tp, tR = cs_theta(R)
    return r_c * (t - th), r_c[:, None] * (tp + tR[:, None] * dR - dth) + (t - th)[:, None] * d_rc, r_c * (tR * dRf - dthf)


def edge_pose_grads(R_min, R_max, dR_min, dR_max, f_min, f_max, lo, hi, d_lo, d_hi):
    """d(pose where the common span closes)/dp (n, np): overlap = min(R_max, hi) - max(R_min, lo) = 0, with
    the FS flank's extreme radii R (n,), their d/dp (n, np) and d/dphi1 f (n,), and the CS span [lo, hi]
    with its d/dp d_lo, d_hi (n, np)."""
    top_in, bot_in = R_max <= hi, R_min >= lo
    d_ov_dp = np.where(top_in[:, None], dR_max, d_hi) - np.where(bot_in[:, None], dR_min, d_lo)
    d_ov_f = np.where(top_in, f_max, 0.0) - np.where(bot_in, f_min, 0.0)
    with np.errstate(divide="ignore", invalid="ignore"):     # a span that does not move with the pose
        return -d_ov_dp / d_ov_f[:, None]
