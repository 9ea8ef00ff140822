"""The derivatives of the backlash metrics against one CS profile: the tooth pairs' backlash and its
statistics (`engine.backlash.pair_stats` with its derivative), the margin and the least gap (their active
local least gaps, `local_gaps`), and the engine's smoothing (the smooth max and margin)."""
from __future__ import annotations

import numpy as np

from ..engine.backlash import PAIR_STATS, ProfileBacklash, pair_stats, soft_extreme
from ..metrics import METRIC
from .graphs import Graphs

STATS = tuple(METRIC[name].summary for name in PAIR_STATS)    # `pair_stats`' columns, short names


class BacklashGrads:
    """The backlash metrics' derivatives of a recorded batch against one CS profile: graphs (`Graphs`), gap
    (its gap's derivative: `gaps.ExactGapGrad` or `gaps.SampledGapGrad`), record (the engine's
    `engine.backlash.ProfileBacklash` of the profile: dd, rows, pose, gap, the active points' fields,
    margin, least_gap, elements; None: no design has the profile); tau (mm), the engine's smoothing."""

    def __init__(self, graphs: Graphs, gap, record: ProfileBacklash | None, tau: float):
        self.gr, self.gap, self.rec, self.tau = graphs, gap, record, tau

    def local_gaps(self, d, x, kind):
        """(value, d/dp (N, n)) of the local least gaps of designs d at poses x, of kinds kind (index of
        backlash.GAP_KINDS): an end of engagement (1) moves with the design, the others are stationary."""
        v, gm, gf = self.gap.gap(d, x)
        edge = np.nonzero(kind == 1)[0]
        if edge.size:
            gm[edge] += gf[edge, None] * self.gap.edge_pose(d[edge], x[edge])
        return v, gm

    def pairs(self):
        """(backlash (len(dd), pairs), its d/dp (len(dd), pairs, n)) of the tooth pairs from the graphs: the
        right and left flank's gaps at the pairs' poses, NaN where a pair is not engaged."""
        gr, r, n = self.gr, self.rec, self.gr.n
        b = gr.b
        dd, rows = r.dd, r.rows
        nj = len(b.sh.phi_j)
        phi1 = b.pair_phi1(rows, r.pose)
        v, g = np.full(len(rows), np.nan), np.full((len(rows), n), np.nan)
        f = np.nonzero(np.isfinite(r.gap))[0]
        if f.size:
            ex = {k: r.active[k][f] for k in self.gap.FOUND} or None
            v[f], g[f], gf = self.gap.gap(rows[f], phi1[f], ex)
            if gr.moves:                        # a pair sits at a fixed phi: its phi1 moves with the wave
                _, dphi = gr.pose_motion(rows[f], phi1[f])
                g[f] -= gf[:, None] * dphi / b.dphi(phi1[f], rows[f])[:, None]
        v, g = v.reshape(len(dd), 2 * nj), g.reshape(len(dd), 2 * nj, n)
        return v[:, :nj] + v[:, nj:], g[:, :nj] + g[:, nj:]

    def metrics(self) -> dict:
        """{short name: (values (nd,), d/dp (nd, n))} (mm) of backlash max, mean, std, cv, the working zone's
        mean and max, the margin and the least gap (with the engine's smoothing: the smooth max and margin)."""
        gr, n, nd = self.gr, self.gr.n, self.gr.nd
        tau = self.tau
        out = {k: (np.full(nd, np.nan), np.full((nd, n), np.nan)) for k in (*STATS, "margin", "least_gap")}
        r = self.rec
        if r is None:
            return out
        dd = r.dd
        B, dB = self.pairs()
        engaged = np.isfinite(B)
        stats, d_stats = pair_stats(B, engaged, gr.b.sh.working, dB)
        for k, key in enumerate(STATS):
            out[key][0][dd], out[key][1][dd] = stats[:, k], d_stats[:, k]
        if tau > 0.0:                            # the smooth max: log-sum-exp of the engaged pairs
            for row in np.nonzero(engaged.any(axis=1))[0]:
                e = engaged[row]
                out["max"][0][dd[row]], w = soft_extreme(B[row][e], tau, "max")
                out["max"][1][dd[row]] = w @ dB[row][e]
        for key in ("margin", "least_gap"):
            x, kind = getattr(r, key)
            ok = np.nonzero(np.isfinite(x))[0]
            if ok.size:
                out[key][0][dd[ok]], out[key][1][dd[ok]] = self.local_gaps(dd[ok], x[ok], kind[ok])
        if tau > 0.0:                            # the smooth margin: log-sum-exp of its elements
            el_rows, x, kind = r.elements
            val, grad = self.local_gaps(dd[el_rows], x, kind)
            for row in np.unique(el_rows):
                m = el_rows == row
                out["margin"][0][dd[row]], w = soft_extreme(val[m], tau, "min")
                out["margin"][1][dd[row]] = w @ grad[m]
        return out
