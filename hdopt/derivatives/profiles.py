"""The derivatives of the CS profiles: the conjugate CS's points (the primary contacts, through their
contact poses), the fitted circles (the implicit function theorem on each fit's optimum), the CS flank
offset's motion, and theta_CS(R) with its derivatives against either CS (`fitted_theta`, `conjugate_theta`)."""
from __future__ import annotations

import numpy as np

from ..engine.conjugate import PieceTable
from ..engine.contacts import ContactTable
from ..model.spline import FlankTable
from .graphs import Graphs
from .symbolic import blocks, circle_fit_functions, dense, fitted_flank_functions, mapped


class ProfileGrads:
    """The CS profiles of a recorded batch and their derivatives: graphs (`Graphs`), prim (the primary
    contacts: `engine.contacts.ContactTable`), extra_piece (the pieces whose ends are flank points), pieces
    (`engine.conjugate.PieceTable`), circles (nd, 6) (the fits' optima, or None), fixed_cs (the generated
    CS held where it is)."""

    def __init__(self, graphs: Graphs, prim: ContactTable, extra_piece, pieces: PieceTable, circles,
                 fixed_cs: bool = False):
        self.gr, self.prim, self.extra_piece, self.P, self.KU = graphs, prim, extra_piece, pieces, pieces.knot_u
        self.circles, self.fixed_cs = circles, fixed_cs

    def point_motion(self, du_ends):
        """du/dp (N, n) of the flank points of the primary contacts: a grid point moves with l3, the segments'
        ends with l1, l2, a piece's end (`ZoneGrads.piece_ends`'s du_ends) with it."""
        gr, c = self.gr, self.prim
        g, src = c.gid, c.src
        n = gr.b.sh.numerics.n_flank
        du = np.zeros((len(g), gr.n))
        grid = src < n
        du[grid] = (src[grid] / (n - 1))[:, None] * gr.dl[g[grid], 2]
        du[src == n] = gr.dl[g[src == n], 0]
        du[src == n + 1] = gr.dl[g[src == n + 1], 1]
        pe = np.nonzero(src >= n + 2)[0]
        if pe.size:
            col = src[pe] - n
            piece = self.extra_piece[g[pe], col]
            lo_is_start = self.KU[self.P.start[piece]] <= self.KU[self.P.end[piece]]
            is_lo = col % 2 == 0
            du[pe] = du_ends[piece, np.where(is_lo == lo_is_start, 0, 1)]
        return du

    def cs_points(self, du_ends) -> dict:
        """The primary contacts that make the conjugate CS of every design, from the graphs: gid, seg, x, y,
        R, th (N,) and their d/dp dP (N, 2, n) (x, y), dR, dth (N, n), through their contact poses."""
        gr, c = self.gr, self.prim
        g, u, seg, phi1 = c.gid, c.u, c.seg, c.phi1
        du = self.point_motion(du_ends)
        x, y = np.zeros(len(g)), np.zeros(len(g))
        dP = np.zeros((len(g), 2, gr.n))
        for s in range(3):
            m = np.nonzero(seg == s)[0]
            if m.size == 0:
                continue
            r = gr.contact(s, g[m], phi1[m], radius=False)
            with np.errstate(divide="ignore", invalid="ignore"):
                dphi1 = (du[m] - r["du_dp"]) / r["du_dphi1"][:, None]
            dphi1 = np.where(np.isfinite(dphi1), dphi1, 0.0)        # a turning point: the pose is stationary
            pt = gr.point(s, g[m], u[m], phi1[m])
            x[m], y[m] = np.ravel(pt["x"]), np.ravel(pt["y"])
            for i, name in enumerate(("x", "y")):
                dP[m, i] = (blocks(pt[f"d{name}_dp"], gr.n)[:, 0] + np.ravel(pt[f"d{name}_du"])[:, None] * du[m]
                            + np.ravel(pt[f"d{name}_dphi1"])[:, None] * dphi1)
        R = np.hypot(x, y)
        dR = (x[:, None] * dP[:, 0] + y[:, None] * dP[:, 1]) / R[:, None]
        dth = (y[:, None] * dP[:, 0] - x[:, None] * dP[:, 1]) / (R * R)[:, None]
        return {"gid": g, "seg": seg, "x": c.x2, "y": c.y2, "R": R, "th": np.arctan2(x, y), "dP": dP,
                "dR": dR, "dth": dth}

    def offset_motion(self, dc):
        """dc (nd, 6, n) of double-arc CS circles with the motion of the CS flank offset added, where it is a
        parameter (`spline.offset_circles`: R1 + offset, R2 - offset)."""
        fields = self.gr.m.fields
        if "cs_offset" in fields:
            k = fields.index("cs_offset")
            dc = dc.copy()
            dc[:, 2, k] += 1.0
            dc[:, 5, k] -= 1.0
        return dc

    def circle_grads(self, pts):
        """dc/dp (nd, 6, n), c = (K1x, K1y, R1, K2x, K2y, R2): the implicit function theorem on each circle
        fit's optimum, from the CS points pts (`cs_points`)."""
        nd, n = self.gr.nd, self.gr.n
        m = np.nonzero(pts["seg"] != 1)[0]
        if m.size == 0:                                   # no design of the batch has a fitted CS
            return np.full((nd, 6, n), np.nan)
        C = self.circles                                                                      # (nd, 6)
        g = pts["gid"][m]
        hi_grp = (pts["seg"][m] == 2).astype(int)
        cc = np.where(hi_grp[:, None] == 1, C[g][:, 3:], C[g][:, :3])                          # (N, 3)
        out = mapped(circle_fit_functions(), len(m))(cc.T, np.vstack([pts["x"][m], pts["y"][m]]))
        Hcc = blocks(dense(out[0]), 3)                                                           # (N, 3, 3)
        HcP = blocks(dense(out[1]), 2)                                                           # (N, 3, 2)
        rhs_p = np.einsum("nij,njk->nik", HcP, pts["dP"][m])                                     # (N, 3, n)
        grp = 2 * g + hi_grp
        H = np.zeros((2 * nd, 3, 3))
        R = np.zeros((2 * nd, 3, n))
        np.add.at(H, grp, Hcc)
        np.add.at(R, grp, rhs_p)
        ok = np.isfinite(H).all(axis=(1, 2)) & (np.abs(np.linalg.det(np.where(np.isfinite(H), H, 0.0))) > 0.0)
        dc = np.full((2 * nd, 3, n), np.nan)
        if ok.any():
            dc[ok] = -np.linalg.solve(H[ok], R[ok])
        return dc.reshape(nd, 6, n)

    def conjugate_tables(self, pts) -> list:
        """Each design's conjugate CS as `FlankTable.from_points` makes it, from the graphs' values of its
        points pts (`cs_points`): (R, theta, dR, dtheta) ascending in R."""
        out = []
        n = self.gr.n
        order = np.argsort(pts["gid"], kind="stable")
        bounds = np.searchsorted(pts["gid"][order], np.arange(self.gr.nd + 1))
        for d in range(self.gr.nd):
            own = order[bounds[d]:bounds[d + 1]]
            idx = own[FlankTable.order(pts["R"][own])] if own.size else own
            dR, dth = (pts["dR"][idx], pts["dth"][idx]) if not self.fixed_cs else (np.zeros((len(idx), n)),) * 2
            out.append((pts["R"][idx], pts["th"][idx], dR, dth))
        return out


def fitted_theta(tabs, d, R, dc, n: int):
    """theta_CS(R) of designs d at radii R against their double-arc CS (tabs: each design's table, whose
    circles move by dc (nd, 6, n)), d theta/dp at fixed R (N, n) and d theta/dR."""
    rt = np.array([tabs[i].r_tangent for i in d]).reshape(-1, 2)
    piece = np.where(R >= rt[:, 0], 0, np.where(R >= rt[:, 1], 1, 2))
    th, dth, dR = np.zeros(len(R)), np.zeros((len(R), n)), np.zeros(len(R))
    ff = fitted_flank_functions()
    C = np.array([tabs[i].c for i in d]).reshape(-1, 6)
    signs = np.array([tabs[i].signs for i in d]).reshape(-1, 3)
    side = np.array([tabs[i].side for i in d])
    for k, name in enumerate(("concave", "line", "convex")):
        m = np.nonzero(piece == k)[0]
        if m.size == 0:
            continue
        out = [dense(o) for o in mapped(ff[name], m.size)(C[m].T, signs[m, k][None, :], side[m][None, :],
                                                           R[m][None, :])]
        th[m] = np.ravel(out[0])
        dth[m] = np.einsum("nj,njk->nk", blocks(out[1], 6)[:, 0], dc[d[m]])
        dR[m] = np.ravel(out[2])
    return th, dth, dR


def conjugate_theta(tabs, d, R, n: int):
    """theta_CS(R) of designs d at radii R against the conjugate CS (tabs: `ProfileGrads.conjugate_tables`;
    linear between its points), d theta/dp at fixed R (N, n) and d theta/dR."""
    th, dth, dR = np.zeros(len(R)), np.zeros((len(R), n)), np.zeros(len(R))
    for k in np.unique(d):
        m = np.nonzero(d == k)[0]
        Rt, tht, dRt, dtht = tabs[k]
        j = np.clip(np.searchsorted(Rt, R[m]) - 1, 0, len(Rt) - 2)
        Ra, Rb, ta, tb = Rt[j], Rt[j + 1], tht[j], tht[j + 1]
        w = (R[m] - Ra) / (Rb - Ra)
        th[m] = ta + w * (tb - ta)
        dw = (-dRt[j] * (Rb - Ra)[:, None] - (R[m] - Ra)[:, None] * (dRt[j + 1] - dRt[j])) / ((Rb - Ra) ** 2)[:, None]
        dth[m] = dtht[j] + w[:, None] * (dtht[j + 1] - dtht[j]) + (tb - ta)[:, None] * dw
        dR[m] = (tb - ta) / (Rb - Ra)
    return th, dth, dR
