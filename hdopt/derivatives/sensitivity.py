"""Exact first derivatives of an analysis with respect to p = (rho_a [mm], rho_f [mm], gamma [rad]).

Every reported number is, at a given design, an explicit function of a few solved quantities: roots
(contact poses, ends of contact runs, ends of engagement), extrema (turning points of the contact
curves) and optima (the fitted circles). Their derivatives follow from the implicit function theorem
at the numeric solution, with the model's partial derivatives from the CasADi graphs of
hdopt.symbolic; a minimum or maximum takes the derivative of its active element.
"""
from __future__ import annotations

import numpy as np

from ..engine.analysis import Analysis
from ..engine.conjugate import Piece
from ..model.spline import FlankTable
from .symbolic import SymbolicModel, blocks, dense, mapped


class Sensitivity:
    """Derivatives of one Analysis; each method returns d(metric)/dp as a length-3 array."""

    def __init__(self, a: Analysis, model: SymbolicModel):
        self.a, self.m = a, model
        t = a.tooth
        self.p = np.array([t.rho_a, t.rho_f, t.gamma])
        self.turns = np.array(t.turns, dtype=float)
        mids = (0.5 * (t.gamma + t.psi_a), 0.0, 0.5 * (t.gamma + t.psi_d))
        self.mids = mids
        L = model.call(model.lengths, self.p, self.turns)
        self.dl = L["dl_dp"].reshape(3, 3)           # rows: l1, l2, l3
        self.l_casadi = np.ravel(L["l"])
        self._end_u_casadi: list[np.ndarray] = []
        self._ends = [self._piece_ends(pc) for pc in a.pieces]

    # -- ends of the contact pieces ----------------------------------------------------------------
    def _bound_grad(self, seg: int, side: str) -> np.ndarray:
        """d(segment bound)/dp: the bounds are 0, l1, l2, l3."""
        idx = {("seg_lo", 0): None, ("seg_lo", 1): 0, ("seg_lo", 2): 1,
               ("seg_hi", 0): 0, ("seg_hi", 1): 1, ("seg_hi", 2): 2}[(side, seg)]
        return np.zeros(3) if idx is None else self.dl[idx]

    def _piece_ends(self, pc: Piece):
        """[(du/dp, dphi1/dp)] for the start and the end knot of a piece."""
        phi1 = np.array([pc.phi1[0], pc.phi1[-1]])
        r = self.m.contact_at(pc.segment, self.p, self.turns, phi1, self.mids[pc.segment])
        out = []
        self._end_u_casadi.append(r["u"])
        for i, kind in enumerate(pc.kinds):
            du_dp, dR_dp = r["du_dp"][i], r["dR_dp"][i]
            du_dphi1, dR_dphi1 = float(r["du_dphi1"][i]), float(r["dR_dphi1"][i])
            if kind in ("range", "turn"):
                out.append((du_dp, np.zeros(3)))
            elif kind.startswith("seg"):
                db = self._bound_grad(pc.segment, kind)
                out.append((db, (db - du_dp) / du_dphi1))
            else:
                dphi1 = -dR_dp / dR_dphi1
                out.append((du_dp + du_dphi1 * dphi1, dphi1))
        return out

    # -- zone metrics --------------------------------------------------------------------------------
    def conjugate_length_by_segment(self) -> np.ndarray:
        """(3, 3): d(convex, tangent, concave conjugate length)/dp."""
        rows = []
        for seg in range(3):
            idx = [i for i, pc in enumerate(self.a.pieces) if pc.segment == seg]
            rows.append(self._measure_grad(idx, 1))
        return np.array(rows)

    def zone_values_casadi(self) -> dict[str, float]:
        """The zone lengths recomputed from the CasADi graphs' piece ends (the second backend)."""
        from ..numerics.intervals import measure_covered

        bounds = {("seg_lo", 0): 0.0, ("seg_lo", 1): self.l_casadi[0], ("seg_lo", 2): self.l_casadi[1],
                  ("seg_hi", 0): self.l_casadi[0], ("seg_hi", 1): self.l_casadi[1], ("seg_hi", 2): self.l_casadi[2]}
        ivs = []
        for pc, u in zip(self.a.pieces, self._end_u_casadi):
            ends = [bounds[(k, pc.segment)] if k.startswith("seg") else float(v) for k, v in zip(pc.kinds, u)]
            ivs.append((pc.segment, min(ends), max(ends)))
        by_seg = [measure_covered([(a, b) for s_, a, b in ivs if s_ == seg], 1) for seg in range(3)]
        return {"conjugate_length_mm": sum(by_seg), "conjugate_length_convex_mm": by_seg[0],
                "conjugate_length_tangent_mm": by_seg[1], "conjugate_length_concave_mm": by_seg[2],
                "secondary_length_mm": measure_covered([(a, b) for _, a, b in ivs], 2)}

    def secondary_length(self) -> np.ndarray:
        return self._measure_grad(list(range(len(self.a.pieces))), 2)

    def _measure_grad(self, idx, k: int) -> np.ndarray:
        """d/dp of the measure of u covered k times by the pieces idx (u-intervals)."""
        ivs, grads = [], []
        for i in idx:
            pc, ends = self.a.pieces[i], self._ends[i]
            (u0, g0), (u1, g1) = (pc.u[0], ends[0][0]), (pc.u[-1], ends[1][0])
            if u0 > u1:
                (u0, g0), (u1, g1) = (u1, g1), (u0, g0)
            ivs.append((u0, u1))
            grads.append((g0, g1))
        return measure_grad(ivs, grads, k, tol=1e-12 * self.a.tooth.l3)

    def _pose_grads(self):
        """Pose intervals (phi) of the pieces with the derivatives of their ends."""
        w = self.a.wave
        ivs, grads = [], []
        for pc, ends in zip(self.a.pieces, self._ends):
            phi1 = np.array([pc.phi1[0], pc.phi1[-1]])
            phi = w.phi_of_phi1(phi1)
            dphi = w.dphi_dphi1(phi1)
            ivs.append((float(phi[0]), float(phi[1])))
            grads.append((dphi[0] * ends[0][1], dphi[1] * ends[1][1]))
        return ivs, grads

    def contact_poses(self) -> np.ndarray:
        ivs, grads = self._pose_grads()
        return measure_grad(ivs, grads, 1, tol=1e-13)

    def blank_zone(self) -> np.ndarray:
        """d(widest gap between pose intervals)/dp: its two ends move."""
        z = self.a.zones
        if z.blank_between is None:
            return np.zeros(3)
        ivs, grads = self._pose_grads()
        lo, hi = z.blank_between
        g_lo = next(g[1] for iv, g in zip(ivs, grads) if abs(iv[1] - lo) < 1e-13)
        g_hi = next(g[0] for iv, g in zip(ivs, grads) if abs(iv[0] - hi) < 1e-13)
        return g_hi - g_lo


def point_partials(model, seg, u, phi1, design):
    """R, theta of flank points u[i] (on segments seg[i]) at poses phi1[i] and their partial derivatives
    from the CasADi point graphs: (R, th, dR/dp (n, np), dth/dp (n, np) at fixed u, dR/du, dth/du,
    dR/dphi1, dth/dphi1). design(m) gives (p, turns, kin, dpose) of the points m (`SymbolicModel.point_at`:
    one design's, or one column each; kin and dpose may be None)."""
    phi1, u = np.asarray(phi1, float), np.asarray(u, float)
    n, w = len(u), model.n
    out = [np.zeros(n), np.zeros(n), np.zeros((n, w)), np.zeros((n, w))] + [np.zeros(n) for _ in range(4)]
    for k in range(3):
        m = np.nonzero(seg == k)[0]
        if m.size == 0:
            continue
        p, turns, kin, dpose = design(m)
        pt = model.point_at(k, p, turns, u[m][None, :], phi1[m], kin, dpose)
        out[0][m], out[1][m] = np.ravel(pt["R"]), np.ravel(pt["theta"])
        out[2][m], out[3][m] = blocks(pt["dR_dp"], w)[:, 0], blocks(pt["dtheta_dp"], w)[:, 0]
        for i, key in enumerate(("dR_du", "dtheta_du", "dR_dphi1", "dtheta_dphi1")):
            out[4 + i][m] = np.ravel(pt[key])
    return tuple(out)


def active_gap_grads(partials, span, du_held, cs_theta, r_c, d_span=None, d_rc=None):
    """gap_R (mm) at the active points of `backlash.fitted_gap`, with its d/dp (n, np) and d/dphi1.

    partials: `point_partials` of the points; span: where the point is a crossing of an end of the CS
    span (u moves so that R stays there - at the end, which moves by d_span (n, np) if given - with the
    design and the pose); elsewhere the point moves by du_held (n, np) - it is held (a stationary point:
    envelope) or moves with its flank end. cs_theta(R): theta_CS, d theta/dp at fixed R, d theta/dR.
    r_c: one, or one a point; d_rc (n, np): its motion, if it moves."""
    R, th, Rp, thp, Ru, thu, Rf, thf = partials
    du, duf = du_held.copy(), np.zeros(len(R))
    with np.errstate(divide="ignore", invalid="ignore"):     # a flank tangent to the span's end: inf
        du[span] = ((0.0 if d_span is None else d_span[span]) - Rp[span]) / Ru[span, None]
        duf[span] = -Rf[span] / Ru[span]
    dR, dth = Rp + Ru[:, None] * du, thp + thu[:, None] * du
    dRf, dthf = Rf + Ru * duf, thf + thu * duf
    t, tp, tR = cs_theta(R)
    r_c = np.asarray(r_c, dtype=float)
    grad = (r_c[..., None] if r_c.ndim else r_c) * (tp + tR[:, None] * dR - dth)
    if d_rc is not None:
        grad = grad + (t - th)[:, None] * d_rc
    return r_c * (t - th), grad, r_c * (tR * dRf - dthf)


def edge_pose_grads(R_min, R_max, dR_min, dR_max, f_min, f_max, lo, hi, d_lo, d_hi):
    """d(pose where the common span closes)/dp (n, 3): overlap = min(R_max, hi) - max(R_min, lo) = 0, with
    the FS flank's extreme radii R (n,), their d/dp (n, 3) and d/dphi1 f (n,), and the CS span [lo, hi]
    with its d/dp d_lo, d_hi (np,), or one a point (n, np)."""
    top_in, bot_in = R_max <= hi, R_min >= lo
    d_ov_dp = (np.where(top_in[:, None], dR_max, np.broadcast_to(d_hi, dR_max.shape))
               - np.where(bot_in[:, None], dR_min, np.broadcast_to(d_lo, dR_min.shape)))
    d_ov_f = np.where(top_in, f_max, 0.0) - np.where(bot_in, f_min, 0.0)
    with np.errstate(divide="ignore", invalid="ignore"):     # a span that does not move with the pose
        return -d_ov_dp / d_ov_f[:, None]


def measure_grad(intervals, grads, k: int, tol: float, width: int = 3) -> np.ndarray:
    """d/dp (width,) of the measure covered at least k times by closed intervals whose ends move by grads.

    Ends that coincide and are of one kind (starts, or ends) move together: a group of m of them at x,
    with c other intervals strictly covering x, changes the measure by its motion when c < k <= c + m.
    """
    pts = []
    for (a, b), (ga, gb) in zip(intervals, grads):
        pts.append((a, -1, np.asarray(ga, float)))
        pts.append((b, +1, np.asarray(gb, float)))
    total = np.zeros(width)
    used = [False] * len(pts)
    for i, (x, kind, g) in enumerate(pts):
        if used[i]:
            continue
        group = [j for j, (y, kd, _) in enumerate(pts) if kd == kind and abs(y - x) <= tol]
        for j in group:
            used[j] = True
        owners = {j // 2 for j in group}
        c = sum(1 for n, (a, b) in enumerate(intervals) if n not in owners and a + tol < x < b - tol)
        if c < k <= c + len(group):
            total += kind * g
    return total


class BacklashSensitivity:
    """Derivatives of the backlash metrics against one CS profile ("conjugate" or "fitted")."""

    def __init__(self, s: Sensitivity, profile: str):
        from ..engine.backlash import GapModel
        from .symbolic import fitted_flank_functions

        self.s, self.profile = s, profile
        a = s.a
        table = a.conjugate_cs.table if profile == "conjugate" else a.fitted_cs.table
        self.model = GapModel(a.tooth, a.wave, table, a.design.r_c, a.numerics.n_gap_flank)
        self.result = a.backlash[profile]
        self._cs_points()
        if profile == "fitted":
            self._fit()
            self._ff = fitted_flank_functions()

    # -- the conjugate CS points and their motion ----------------------------------------------------
    def _grid_grads(self, u: np.ndarray) -> np.ndarray:
        """d(u_j)/dp of the flank points of the analysis: grid points move with l3, breakpoints with their cause."""
        s, a = self.s, self.s.a
        n = a.numerics.n_flank
        grid = np.linspace(0.0, a.tooth.l3, n)
        g = np.zeros((len(u), 3))
        pos = np.searchsorted(grid, u)
        for j, uj in enumerate(u):
            k = min(pos[j], n - 1)
            if grid[k] == uj or (k > 0 and grid[k - 1] == uj):
                kk = k if grid[k] == uj else k - 1
                g[j] = kk / (n - 1) * s.dl[2]
                continue
            if uj == a.tooth.l1:
                g[j] = s.dl[0]
                continue
            if uj == a.tooth.l2:
                g[j] = s.dl[1]
                continue
            for pc, ends in zip(a.pieces, s._ends):
                if pc.u[0] == uj:
                    g[j] = ends[0][0]
                    break
                if pc.u[-1] == uj:
                    g[j] = ends[1][0]
                    break
        return g

    def _cs_points(self):
        """dP/dp of the conjugate CS points (x2, y2, R, theta), through their contact poses."""
        s, a = self.s, self.s.a
        cs = a.conjugate_cs
        du = self._grid_grads(cs.u)
        phi1 = a.wave.phi1_of_phi(cs.phi)
        n = len(cs.u)
        self.cs_dx, self.cs_dy = np.zeros((n, 3)), np.zeros((n, 3))
        self.cs_R, self.cs_th = np.hypot(cs.x2, cs.y2), np.arctan2(cs.x2, cs.y2)
        for seg in range(3):
            m = np.nonzero(cs.segment == seg)[0]
            if m.size == 0:
                continue
            c = s.m.contact_at(seg, s.p, s.turns, phi1[m], s.mids[seg])
            pt = s.m.point_at(seg, s.p, s.turns, cs.u[m][None, :], phi1[m])
            du_dp, du_dphi1 = c["du_dp"], c["du_dphi1"]
            with np.errstate(divide="ignore", invalid="ignore"):
                dphi1 = (du[m] - du_dp) / du_dphi1[:, None]
            dphi1 = np.where(np.isfinite(dphi1), dphi1, 0.0)       # a turning point: the pose is stationary
            self.cs_R[m], self.cs_th[m] = np.ravel(pt["R"]), np.ravel(pt["theta"])
            for name, out in (("x", self.cs_dx), ("y", self.cs_dy)):
                out[m] = (blocks(pt[f"d{name}_dp"], 3)[:, 0] + np.ravel(pt[f"d{name}_du"])[:, None] * du[m]
                          + np.ravel(pt[f"d{name}_dphi1"])[:, None] * dphi1)
        x, y = cs.x2, cs.y2
        R = self.cs_R
        self.cs_dR = (x[:, None] * self.cs_dx + y[:, None] * self.cs_dy) / R[:, None]
        self.cs_dth = (y[:, None] * self.cs_dx - x[:, None] * self.cs_dy) / (R * R)[:, None]

    def _fit(self):
        """dc/dp of the fitted circles c = (K1, R1, K2, R2): the implicit function theorem on the LSQ optimum."""
        from .symbolic import circle_fit_functions

        a, f = self.s.a, self.s.a.fitted_cs
        cs = a.conjugate_cs
        fp = circle_fit_functions()
        dc = []
        for seg, (K, Rr) in ((0, (f.concave_centre, f.concave_radius)), (2, (f.convex_centre, f.convex_radius))):
            m = cs.segment == seg
            c = np.array([K[0], K[1], Rr])
            out = mapped(fp, int(m.sum()))(c, np.vstack([cs.x2[m], cs.y2[m]]))
            Hcc = blocks(dense(out[0]), 3).sum(axis=0)
            HcP = blocks(dense(out[1]), 2)                            # (n, 3, 2)
            dP = np.stack([self.cs_dx[m], self.cs_dy[m]], axis=1)     # (n, 2, 3)
            rhs = np.einsum("nij,njk->ik", HcP, dP)
            dc.append(-np.linalg.solve(Hcc, rhs))
        self.c = np.array([*f.concave_centre, f.concave_radius, *f.convex_centre, f.convex_radius])
        self.dc = np.vstack(dc)                                       # (6, 3)

    # -- theta_CS(R) with its derivatives -------------------------------------------------------------
    def cs_theta(self, R: np.ndarray):
        """theta_CS(R), d theta/dp at fixed R (n, 3) and d theta/dR (n,)."""
        R = np.atleast_1d(np.asarray(R, float))
        if self.profile == "fitted":
            th, dth, dR = np.zeros(len(R)), np.zeros((len(R), 3)), np.zeros(len(R))
            table = self.s.a.fitted_cs.table
            piece = table.piece_of(R)
            for k, name in enumerate(("concave", "line", "convex")):
                m = np.nonzero(piece == k)[0]
                if m.size == 0:
                    continue
                f = mapped(self._ff[name], m.size)
                out = [dense(o) for o in f(self.c, table.signs[k], table.side, R[m][None, :])]
                th[m] = np.ravel(out[0])
                dth[m] = blocks(out[1], 6)[:, 0] @ self.dc
                dR[m] = np.ravel(out[2])
            return th, dth, dR
        # the table of FlankTable.from_points, from the CasADi values of the kept conjugate points
        idx = FlankTable.order(self.cs_R)
        Rt, tht = self.cs_R[idx], self.cs_th[idx]
        k = np.clip(np.searchsorted(Rt, R) - 1, 0, len(Rt) - 2)
        ia, ib = idx[k], idx[k + 1]
        Ra, Rb, ta, tb = Rt[k], Rt[k + 1], tht[k], tht[k + 1]
        w = (R - Ra) / (Rb - Ra)
        th = ta + w * (tb - ta)
        dw = (-self.cs_dR[ia] * (Rb - Ra)[:, None] - (R - Ra)[:, None] * (self.cs_dR[ib] - self.cs_dR[ia])) \
            / ((Rb - Ra) ** 2)[:, None]
        dth = self.cs_dth[ia] + w[:, None] * (self.cs_dth[ib] - self.cs_dth[ia]) + (tb - ta)[:, None] * dw
        return th, dth, (tb - ta) / (Rb - Ra)

    def cs_span_grads(self):
        """d(lowest, highest CS radius)/dp: the band for the fitted profile, the end points otherwise."""
        if self.profile == "fitted":
            return np.zeros(3), np.zeros(3)
        return self.cs_dR[np.argmin(self.cs_R)], self.cs_dR[np.argmax(self.cs_R)]

    # -- FS samples at poses ----------------------------------------------------------------------------
    def fs_at(self, phi1, idx):
        """`fs_at_u` of the FS samples idx[i] of the sampled gap (they move with l3)."""
        u_all = self.model.u
        idx = np.asarray(idx, int)
        return self.fs_at_u(phi1, u_all[idx], (idx / (len(u_all) - 1))[:, None] * self.s.dl[2][None, :])

    def fs_at_u(self, phi1, u, du):
        """R, theta of the FS flank point u[i] at pose phi1[i], u moving by du (n, 3) with the design, with
        d/dp and d/dphi1 from the CasADi graphs: (R, th, dR (n, 3), dth (n, 3), dRf, dthf)."""
        R, th, Rp, thp, Ru, thu, dRf, dthf = self.point_partials(phi1, u)
        return R, th, Rp + Ru[:, None] * du, thp + thu[:, None] * du, dRf, dthf

    def point_partials(self, phi1, u):
        """R, theta of the FS flank points u[i] at poses phi1[i] and their partial derivatives from the
        CasADi graphs: (R, th, dR/dp (n, 3), dth/dp (n, 3) at fixed u, dR/du, dth/du, dR/dphi1, dth/dphi1)."""
        u = np.asarray(u, float)
        return point_partials(self.s.m, self.s.a.tooth.segment_index(u), u, phi1,
                              lambda m: (self.s.p, self.s.turns, None, None))

    def _end_motion(self, u):
        """du/dp of flank points held at their place: the root end D moves with l3, every other point is
        held at fixed u (the tip end A is u = 0; elsewhere the point is stationary in what it serves)."""
        return np.where((np.asarray(u) == self.s.a.tooth.l3)[:, None], self.s.dl[2][None, :], 0.0)

    def _exact_gap_grads(self, phi1):
        """`gap_grads` against the fitted CS: the active point of `backlash.fitted_gap` - a stationary
        point of the gap along the flank (envelope: held at fixed u), an end of the flank, or where the
        flank crosses an end of the CS span (u moves so that R stays there, with the design and the pose)."""
        ex = self.model.fitted(phi1)
        u = ex["u"]
        return active_gap_grads(self.point_partials(phi1, u), ex["kind"] > 0, self._end_motion(u), self.cs_theta,
                                self.model.r_c)

    def _extreme_samples(self, phi1):
        """Numeric FS radii at poses phi1: (R (n, n_u), index of the least, index of the largest)."""
        R, _ = self.model._flank_s2(phi1)
        return R, np.argmin(R, axis=1), np.argmax(R, axis=1)

    def gap_grads(self, phi1):
        """gap_R at poses phi1 from the CasADi graphs, its d/dp at fixed pose (n, 3) and d/dphi1 (mm), each
        from the candidate that is active in the numeric solution; all poses in one pass."""
        phi1 = np.atleast_1d(np.asarray(phi1, float))
        if self.model.exact:
            return self._exact_gap_grads(phi1)
        n = len(phi1)
        active = self.model.active(phi1)
        kind = np.array([k for k, _ in active])
        k = np.array([i for _, i in active])
        R_num, i_min, i_max = self._extreme_samples(phi1)
        lo_cs, hi_cs = self.model.cs.span
        # every sample each pose needs: the active one and its neighbours, or the edge's two and extreme
        is_v, is_lo, is_hi = kind == "vertex", kind == "edge_lo", kind == "edge_hi"
        own_lo = R_num[np.arange(n), i_min] >= lo_cs
        own_hi = R_num[np.arange(n), i_max] <= hi_cs
        ext = np.where(is_lo, i_min, i_max)
        cols = np.stack([np.where(is_v, k - 1, np.where(is_lo | is_hi, k - 1, k)), k,
                         np.where(is_v, k + 1, np.where(is_lo | is_hi, ext, k))], axis=1)
        R, th, dR, dth, dRf, dthf = (x.reshape(n, 3, *x.shape[1:]) for x in
                                     self.fs_at(np.repeat(phi1, 3), cols.ravel()))
        # gap terms of the three samples: value, d/dp, d/dphi1
        t, tp, tR = self.cs_theta(R.ravel())
        t, tp, tR = t.reshape(n, 3), tp.reshape(n, 3, 3), tR.reshape(n, 3)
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
        edge = is_lo | is_hi
        if edge.any():
            d_lo, d_hi = self.cs_span_grads()
            own = np.where(is_lo, own_lo, own_hi)[edge]
            Re = np.where(own, R[edge, 2], np.where(is_lo[edge], lo_cs, hi_cs))
            dRe = np.where(own[:, None], dR[edge, 2], np.where(is_lo[edge][:, None], d_lo, d_hi))
            dRef = np.where(own, dRf[edge, 2], 0.0)
            Ra, Rb, dRa, dRb, fa, fb = R[edge, 0], R[edge, 1], dR[edge, 0], dR[edge, 1], dRf[edge, 0], dRf[edge, 1]
            tha, thb, dtha, dthb = th[edge, 0], th[edge, 1], dth[edge, 0], dth[edge, 1]
            den = Ra - Rb
            w = (Ra - Re) / den
            dw = ((dRa - dRe) * den[:, None] - (Ra - Re)[:, None] * (dRa - dRb)) / (den ** 2)[:, None]
            dwf = ((fa - dRef) * den - (Ra - Re) * (fa - fb)) / den ** 2
            te, tpe, tRe = self.cs_theta(Re)
            v[edge] = te - (tha + w * (thb - tha))
            g[edge] = (tpe + tRe[:, None] * dRe
                       - (dtha + w[:, None] * (dthb - dtha) + (thb - tha)[:, None] * dw))
            gf[edge] = tRe * dRef - (dthf[edge, 0] + w * (dthf[edge, 1] - dthf[edge, 0]) + (thb - tha) * dwf)
        r_c = self.model.r_c
        return r_c * v, r_c * g, r_c * gf

    # -- the backlash metrics -------------------------------------------------------------------------------
    def pairs(self):
        """Backlash of each engaged pair from the CasADi graphs and its d/dp: (values (n,), grads (n, 3))."""
        p = self.result.pairs
        phi1 = self.s.a.wave.phi1_of_phi(p.phi)
        val, out = np.full(len(p.phi), np.nan), np.full((len(p.phi), 3), np.nan)
        j = np.nonzero(p.engaged)[0]
        if j.size:
            v, g, _ = self.gap_grads(np.r_[phi1[j], -phi1[j]])
            val[j], out[j] = v[:j.size] + v[j.size:], g[:j.size] + g[j.size:]
        return val, out

    def summary(self) -> dict[str, tuple[float, np.ndarray]]:
        """(value, d/dp) of backlash max, mean, std, the interference margin and the least gap (mm), CasADi
        backend."""
        e = self.result.pairs.engaged
        B, dB = (x[e] for x in self.pairs())
        mean, std = B.mean(), B.std()
        d_mean = dB.mean(axis=0)
        d_std = ((B - mean)[:, None] * (dB - d_mean)).mean(axis=0) / std if std > 0 else np.zeros(3)
        i = int(np.argmax(B))
        r = self.result
        return {"max": (B[i], dB[i]), "mean": (mean, d_mean), "std": (std, d_std),
                "margin": self.local_gap(r.margin.phi1, r.margin.kind),
                "least_gap": self.local_gap(r.least_gap.phi1, r.least_gap.kind)}

    def smooth_summary(self, tau: float) -> dict[str, tuple[float, np.ndarray]]:
        """(value, d/dp) of the smooth variants (mm; tau in mm): the log-sum-exp maximum of the engaged
        pairs' backlash and the log-sum-exp minimum of the local least gaps (`backlash.smooth_elements`;
        `backlash.smooth_metrics` gives the same values from numpy)."""
        from ..engine.backlash import smooth_elements, soft_extreme

        e = self.result.pairs.engaged
        B, dB = (x[e] for x in self.pairs())
        bmax, w = soft_extreme(B, tau, "max")
        els = [self.local_gap(phi1, kind) for _, phi1, kind in smooth_elements(self.result)]
        m, wm = soft_extreme([v for v, _ in els], tau, "min")
        return {"max": (bmax, w @ dB), "margin": (m, wm @ np.array([g for _, g in els]))}

    def local_gap(self, phi1: float, kind: str) -> tuple[float, np.ndarray]:
        """(value, d/dp) of a local least gap at pose phi1: an interior minimum ("grid", "zoom"), whose
        pose is stationary, or an end of engagement ("edge"), whose pose moves with the design."""
        v, g, gf = (x[0] for x in self.gap_grads(np.array([phi1])))
        if kind in ("grid", "zoom"):
            return v, g
        return v, g + gf * self._edge_pose_grad(phi1)

    def _edge_pose_grad(self, phi1: float) -> np.ndarray:
        """d(pose where the common span closes)/dp: overlap = min(R_fs_max, hi) - max(R_fs_min, lo) = 0."""
        if self.model.exact:
            ex = self.model.fitted(np.array([phi1]))
            u = np.r_[ex["u_rmin"], ex["u_rmax"]]
            R, _, dR, _, dRf, _ = self.fs_at_u(np.array([phi1, phi1]), u, self._end_motion(u))
        else:
            _, i_min, i_max = self._extreme_samples(np.array([phi1]))
            R, _, dR, _, dRf, _ = self.fs_at(np.array([phi1, phi1]), np.r_[i_min, i_max])
        return edge_pose_grads(R[:1], R[1:], dR[:1], dR[1:], dRf[:1], dRf[1:], *self.model.cs.span,
                               *self.cs_span_grads())[0]
