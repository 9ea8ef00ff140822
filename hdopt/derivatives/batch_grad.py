"""Exact first derivatives of every differentiable metric, for many designs at once (`Objectives.jacobian`).

    grads = BatchGradients(batch, model).metrics()   # {(metric, profile): (values (nd,), d/dp (nd, np))}

Every reported number is, at a given design, an explicit function of a few solved quantities: roots
(contact poses, ends of contact runs, ends of engagement), extrema (turning points of the contact
curves) and optima (the fitted circles). A batch run with record=True (`engine.batch.Batch`) leaves
every one of them for every design: the ends of the contact pieces (and what ends each), the primary
contacts that make the conjugate CS (and where each flank point comes from), the fitted circles, the
tooth pairs and the local least gaps of each CS profile. Their derivatives follow from the implicit
function theorem at the numeric solution - a minimum or maximum takes the derivative of its active
element, a fit the optimality condition - with the model's partial derivatives from the CasADi graphs of
`symbolic`, evaluated on all elements of all designs at once (`SymbolicModel.call`, one mapped call per
graph and segment). The values come out of the same graphs (the tests' CasADi oracle compares them with
the engine's).

p is the model's parameters (`SymbolicModel.fields`): the tooth's rho_a, rho_f, gamma, and any other field
of the gear set; as those move, so do the wave generator (the poses at a fixed phi1, the tooth pairs'
phi1 at their fixed phi), r_c and the CS band.
"""
from __future__ import annotations

import numpy as np

from ..engine.backlash import soft_extreme
from ..engine.batch import Record
from ..engine.conjugate import KNOT_TURN, ZONE_KEYS
from ..engine.conjugate import teeth_in_contact
from ..metrics import EXACT_PROFILES, METRIC, SUMMARY_METRICS
from ..numerics.intervals import measure_covered
from ..model.spline import FlankTable
from .symbolic import blocks, circle_fit_functions, dense, fitted_flank_functions, mapped

POSE_TOL = 1e-13         # rad: the ends of pose intervals that are one end (`measure_grad`)


class BatchGradients:
    """The derivatives of one recorded batch (the `engine.batch.Record` of `Batch(..., record=True).run()`);
    fixed_cs: with the generated CS profiles held where they are (as a given CS: only the flank offset
    moves the fitted one), the sensitivities of MODEL.md §11."""

    def __init__(self, rec: Record, model, fixed_cs: bool = False):
        b = rec.designs
        self.rec, self.b, self.m, self.fixed_cs = rec, b, model, fixed_cs
        n = self.n = model.n
        self.p = model.params(b.designs)                                          # (nd, n)
        self.turns = np.array([t.turns for t in b.teeth], dtype=float)          # (nd, 2)
        L = self.m.call(self.m.lengths, self.p.T, self.turns.T)
        self.l = L["l"].T                                                        # (nd, 3): l1, l2, l3 (CasADi)
        self.dl = blocks(L["dl_dp"], n)                                          # (nd, 3 (l1, l2, l3), n)
        # the wave generators' free constants with their motion, and d(r_c, band lo, band hi)/dp
        waves = [b.sh.waves[i] for i in b.widx]
        self.w = np.array([getattr(v, v.free) if v.free else 0.0 for v in waves], dtype=float)
        self.dw = model.free_grads(self.p, self.w)                              # (nd, n)
        self.moves = bool(model.extra)            # whether p holds more than the tooth (else: no gear-set motion)
        self.dgear = (blocks(self.m.call(self.m.gear, self.p.T)["dgear_dp"], n) if self.moves
                      else np.zeros((b.nd, 3, n)))                                # (nd, 3, n)

    # -- the graphs at elements of designs g ---------------------------------------------------------------
    def mid(self, seg, g):
        return self.b.mid[seg][g] if seg != 1 else np.zeros(len(g))

    def contact(self, seg, g, phi1, radius: bool = True):
        """`SymbolicModel.contact_at` of segment seg at poses phi1 of designs g."""
        return self.m.contact_at(seg, self.p[g].T, self.turns[g].T, phi1, self.mid(seg, g)[None, :],
                                 self.w[g][None, :], self.dw[g], radius)

    def pose_motion(self, g, phi1):
        """d(rho, g, beta)/dp (N, 3, n) and dphi/dp (N, n) of designs g at fixed poses phi1 (None: no motion)."""
        if not self.moves:
            return None, None
        return self.m.pose_grads(self.p[g].T, phi1, self.w[g][None, :], self.dw[g])

    def point(self, seg, g, u, phi1, which=("x", "y")):
        """`SymbolicModel.point_at` of flank points u of designs g (on segment seg) at poses phi1."""
        return self.m.point_at(seg, self.p[g].T, self.turns[g].T, u[None, :], phi1, self.b.kin(phi1, g),
                               self.pose_motion(g, phi1)[0], which)

    def phi_grads(self, g, phi1, dphi1):
        """d phi/dp (N, n) of poses phi1 of designs g that move by dphi1 (N, n): phi(phi1) moves with the
        pose and, at a fixed phi1, with the wave generator."""
        out = self.b.dphi(phi1, g)[:, None] * dphi1
        return out if not self.moves else out + self.pose_motion(g, phi1)[1]

    def point_partials(self, d, u, phi1):
        """R, theta of flank points u of designs d at poses phi1 and their partial derivatives from the
        point graphs: (R, th, dR/dp (N, n), dth/dp (N, n) at fixed u, dR/du, dth/du, dR/dphi1, dth/dphi1)."""
        phi1, u = np.asarray(phi1, float), np.asarray(u, float)
        seg = np.where(u <= self.b.T["l1"][d], 0, np.where(u <= self.b.T["l2"][d], 1, 2))
        N, n = len(u), self.n
        out = [np.zeros(N), np.zeros(N), np.zeros((N, n)), np.zeros((N, n))] + [np.zeros(N) for _ in range(4)]
        for k in range(3):
            m = np.nonzero(seg == k)[0]
            if m.size == 0:
                continue
            pt = self.point(k, d[m], u[m], phi1[m], ("R", "theta"))
            out[0][m], out[1][m] = np.ravel(pt["R"]), np.ravel(pt["theta"])
            out[2][m], out[3][m] = blocks(pt["dR_dp"], n)[:, 0], blocks(pt["dtheta_dp"], n)[:, 0]
            for i, key in enumerate(("dR_du", "dtheta_du", "dR_dphi1", "dtheta_dphi1")):
                out[4 + i][m] = np.ravel(pt[key])
        return tuple(out)

    # -- the contact pieces' ends, the zones ---------------------------------------------------------------------
    def piece_ends(self):
        """u (npieces, 2) from the graphs, du/dp and dphi1/dp (npieces, 2, n) of every piece's start and end
        knot: a grid pose or a turning point holds its pose, an end on a segment's bound holds u there, an
        end on the band holds the contact's radius on the band's edge."""
        rec, n = self.rec, self.n
        P = rec.pieces
        npc = len(P.gid)
        u, du, dphi1 = np.zeros((npc, 2)), np.zeros((npc, 2, n)), np.zeros((npc, 2, n))
        for e, key in enumerate(("start", "end")):
            kn = getattr(P, key)
            for seg in range(3):
                m = np.nonzero(P.seg == seg)[0]
                if m.size == 0:
                    continue
                g = P.gid[m]
                r = self.contact(seg, g, rec.pieces.knot_phi1[kn[m]])
                du_dp, dR_dp, du_f, dR_f = r["du_dp"], r["dR_dp"], r["du_dphi1"], r["dR_dphi1"]
                kind = rec.pieces.knot_kind[kn[m]][:, None]
                lo = self.dl[g, seg - 1] if seg > 0 else np.zeros((len(m), n))
                hi = self.dl[g, seg]
                bound = np.where(kind == 1, lo, hi)
                edge = np.where(kind == 3, self.dgear[g, 1], self.dgear[g, 2])     # kind 3: the band's lo, 4: hi
                held = (kind == 0) | (kind == KNOT_TURN)
                on_bound = (kind == 1) | (kind == 2)
                with np.errstate(divide="ignore", invalid="ignore"):
                    f = np.where(held, 0.0, np.where(on_bound, (bound - du_dp) / du_f[:, None],
                                                      (edge - dR_dp) / dR_f[:, None]))
                dphi1[m, e] = f
                du[m, e] = np.where(on_bound, bound, du_dp + du_f[:, None] * f)
                l_lo = self.l[g, seg - 1] if seg > 0 else np.zeros(len(m))
                u[m, e] = np.where(kind[:, 0] == 1, l_lo, np.where(kind[:, 0] == 2, self.l[g, seg], r["u"]))
        return u, du, dphi1

    def by_design(self):
        """The pieces of each design: a list of index arrays."""
        gid = self.rec.pieces.gid
        order = np.argsort(gid, kind="stable")
        bounds = np.searchsorted(gid[order], np.arange(self.b.nd + 1))
        return [order[bounds[d]:bounds[d + 1]] for d in range(self.b.nd)]

    def zone_grads(self, u, du, dphi1) -> dict:
        """{zone metric: (values from the graphs (nd,), d/dp (nd, n))} in mm and rad: the lengths covered once
        by each segment's pieces and twice by all (their u-intervals), the poses with contact and the blank
        zone (their pose intervals)."""
        b, rec, nd, n = self.b, self.rec, self.b.nd, self.n
        P, KPH = rec.pieces, rec.pieces.knot_phi1
        names = ("conjugate_length_convex_mm", "conjugate_length_tangent_mm", "conjugate_length_concave_mm")
        out = {k: (np.zeros(nd), np.zeros((nd, n))) for k in (*ZONE_KEYS, "blank_zone_deg", "contact_poses_deg",
                                                                "teeth_in_contact")}
        ph = np.c_[KPH[P.start], KPH[P.end]]
        g2 = np.repeat(P.gid, 2)
        dphi = self.phi_grads(g2, ph.ravel(), dphi1.reshape(-1, n)).reshape(-1, 2, n)
        phi = b.phi(ph, P.gid[:, None])
        for d, ps in enumerate(self.by_design()):
            ivs, grads = [], []
            for q in ps:
                (a, ga), (c, gc) = (u[q, 0], du[q, 0]), (u[q, 1], du[q, 1])
                if a > c:
                    (a, ga), (c, gc) = (c, gc), (a, ga)
                ivs.append((a, c))
                grads.append((ga, gc))
            tol = 1e-12 * b.T["l3"][d]
            segs = P.seg[ps]
            for s in range(3):
                sel = [i for i in range(len(ps)) if segs[i] == s]
                out[names[s]][0][d] = measure_covered([ivs[i] for i in sel], 1)
                out[names[s]][1][d] = measure_grad([ivs[i] for i in sel], [grads[i] for i in sel], 1, tol, n)
            for k in (0, 1):
                out["conjugate_length_mm"][k][d] = sum(out[nm][k][d] for nm in names)
            out["secondary_length_mm"][0][d] = measure_covered(ivs, 2)
            out["secondary_length_mm"][1][d] = measure_grad(ivs, grads, 2, tol, n)
            # the pose intervals: phi ascending along a piece
            pivs = [(phi[q, 0], phi[q, 1]) for q in ps]
            pgrads = [(dphi[q, 0], dphi[q, 1]) for q in ps]
            z = rec.zones[d]
            out["contact_poses_deg"][0][d] = z.contact_poses
            out["contact_poses_deg"][1][d] = measure_grad(pivs, pgrads, 1, POSE_TOL, n)
            for k in (0, 1):
                out["teeth_in_contact"][k][d] = teeth_in_contact(b.sh.z_f, out["contact_poses_deg"][k][d])
            out["blank_zone_deg"][0][d] = z.blank_zone
            if z.blank_between is not None:
                lo, hi = z.blank_between
                g_lo = next((g[1] for iv, g in zip(pivs, pgrads) if abs(iv[1] - lo) < POSE_TOL), np.nan)
                g_hi = next((g[0] for iv, g in zip(pivs, pgrads) if abs(iv[0] - hi) < POSE_TOL), np.nan)
                out["blank_zone_deg"][1][d] = g_hi - g_lo
        return out

    # -- the conjugate CS points and the fitted circles --------------------------------------------------------
    def cs_points(self, du_ends) -> dict:
        """The primary contacts that make the conjugate CS of every design, from the graphs: gid, seg, x, y,
        R, th (N,) and their d/dp dP (N, 2, n) (x, y), dR, dth (N, n), through their contact poses."""
        b, rec = self.b, self.rec
        c = rec.points
        g, u, seg, phi1, src = c.gid, c.u, c.seg, c.phi1, c.src
        n = b.sh.numerics.n_flank
        du = np.zeros((len(g), self.n))
        grid = src < n
        du[grid] = (src[grid] / (n - 1))[:, None] * self.dl[g[grid], 2]
        du[src == n] = self.dl[g[src == n], 0]
        du[src == n + 1] = self.dl[g[src == n + 1], 1]
        pe = np.nonzero(src >= n + 2)[0]
        if pe.size:
            col = src[pe] - n
            piece = rec.extra_piece[g[pe], col]
            P, KU = rec.pieces, rec.pieces.knot_u
            lo_is_start = KU[P.start[piece]] <= KU[P.end[piece]]
            is_lo = col % 2 == 0
            du[pe] = du_ends[piece, np.where(is_lo == lo_is_start, 0, 1)]
        x, y = np.zeros(len(g)), np.zeros(len(g))
        dP = np.zeros((len(g), 2, self.n))
        for s in range(3):
            m = np.nonzero(seg == s)[0]
            if m.size == 0:
                continue
            r = self.contact(s, g[m], phi1[m], radius=False)
            with np.errstate(divide="ignore", invalid="ignore"):
                dphi1 = (du[m] - r["du_dp"]) / r["du_dphi1"][:, None]
            dphi1 = np.where(np.isfinite(dphi1), dphi1, 0.0)        # a turning point: the pose is stationary
            pt = self.point(s, g[m], u[m], phi1[m])
            x[m], y[m] = np.ravel(pt["x"]), np.ravel(pt["y"])
            for i, name in enumerate(("x", "y")):
                dP[m, i] = (blocks(pt[f"d{name}_dp"], self.n)[:, 0] + np.ravel(pt[f"d{name}_du"])[:, None] * du[m]
                            + np.ravel(pt[f"d{name}_dphi1"])[:, None] * dphi1)
        R = np.hypot(x, y)
        dR = (x[:, None] * dP[:, 0] + y[:, None] * dP[:, 1]) / R[:, None]
        dth = (y[:, None] * dP[:, 0] - x[:, None] * dP[:, 1]) / (R * R)[:, None]
        return {"gid": g, "seg": seg, "x": c.x2, "y": c.y2, "R": R, "th": np.arctan2(x, y), "dP": dP,
                "dR": dR, "dth": dth}

    def offset_motion(self, dc):
        """dc (nd, 6, n) of double-arc CS circles with the motion of the CS flank offset added, where it is a
        parameter (`spline.offset_circles`: R1 + offset, R2 - offset)."""
        if "cs_offset" in self.m.fields:
            k = self.m.fields.index("cs_offset")
            dc = dc.copy()
            dc[:, 2, k] += 1.0
            dc[:, 5, k] -= 1.0
        return dc

    def circle_grads(self, pts):
        """dc/dp (nd, 6, n), c = (K1x, K1y, R1, K2x, K2y, R2): the implicit function theorem on each circle
        fit's optimum."""
        b, rec = self.b, self.rec
        nd, n = b.nd, self.n
        C = rec.circles                                                                     # (nd, 6)
        m = np.nonzero(pts["seg"] != 1)[0]
        if m.size == 0:                                   # no design of the batch has a fitted CS
            return np.full((nd, 6, n), np.nan)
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

    # -- theta_CS(R) with its derivatives ---------------------------------------------------------------------
    def fitted_theta(self, prof, d, R, dc):
        """theta_CS(R) of designs d at radii R against their double-arc CS of profile prof (whose circles
        move by dc (nd, 6, n)), d theta/dp at fixed R (N, n) and d theta/dR."""
        tabs = self.rec.tables[prof]
        rt = np.array([tabs[i].r_tangent for i in d]).reshape(-1, 2)
        piece = np.where(R >= rt[:, 0], 0, np.where(R >= rt[:, 1], 1, 2))
        th, dth, dR = np.zeros(len(R)), np.zeros((len(R), self.n)), np.zeros(len(R))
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

    def conjugate_tables(self, pts) -> list:
        """Each design's conjugate CS as `FlankTable.from_points` makes it, from the graphs' values of its
        points: (R, theta, dR, dtheta) ascending in R, with the span's ends' motion (d_lo, d_hi)."""
        out = []
        order = np.argsort(pts["gid"], kind="stable")
        bounds = np.searchsorted(pts["gid"][order], np.arange(self.b.nd + 1))
        for d in range(self.b.nd):
            own = order[bounds[d]:bounds[d + 1]]
            idx = own[FlankTable.order(pts["R"][own])] if own.size else own
            dR, dth = (pts["dR"][idx], pts["dth"][idx]) if not self.fixed_cs else (np.zeros((len(idx), self.n)),) * 2
            out.append((pts["R"][idx], pts["th"][idx], dR, dth))
        return out

    def conjugate_theta(self, d, R, tabs):
        """theta_CS(R) of designs d at radii R against the conjugate CS (linear between its points), d theta/dp
        at fixed R (N, n) and d theta/dR."""
        th, dth, dR = np.zeros(len(R)), np.zeros((len(R), self.n)), np.zeros(len(R))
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

    # -- the gap at poses ---------------------------------------------------------------------------------------
    def source(self, prof):
        """The engine's gap source of profile prof (`engine.gaps`: `ExactGap`, `SampledGap`), as its backlash
        recorded it."""
        return self.rec.backlash[prof].source

    def end_motion(self, d, u):
        """du/dp of flank points held at their place: the root end D moves with l3, every other point is held
        at fixed u (the tip end A is u = 0; elsewhere the point is stationary in what it serves)."""
        return np.where((u == self.b.T["l3"][d])[:, None], self.dl[d, 2], 0.0)

    def exact_gap(self, prof, d, phi1, dc, ex=None):
        """gap_R (mm) of designs d at poses phi1 against the fitted CS with its d/dp (N, n) and d/dphi1, from
        the active point of `gap.fitted_gap` (ex: as the engine found it; else worked out again): a
        stationary point of the gap along the flank (envelope: held at fixed u), an end of the flank, or a
        crossing of the span's end (kind 1: the band's lo, 2: hi), which stays on it as it moves. The gap
        is an angle times r_c, which moves too."""
        b = self.b
        if ex is None:
            ex = self.source(prof).fields(d, b.kin(phi1, d), ("u", "kind"))
        u = ex["u"]
        span_end = np.where((ex["kind"] == 1)[:, None], self.dgear[d, 1], self.dgear[d, 2])
        return active_gap_grads(self.point_partials(d, u, phi1), ex["kind"] > 0, self.end_motion(d, u),
                                lambda R: self.fitted_theta(prof, d, R, dc), b.r_c[d], span_end, self.dgear[d, 0])

    def samples_at(self, d, phi1, idx):
        """R, theta of the FS flank samples idx of designs d at poses phi1 (they move with l3), with d/dp and
        d/dphi1: (R, th, dR (N, n), dth (N, n), dRf, dthf)."""
        su = self.source("conjugate").su
        n_u = su.shape[1]
        R, th, Rp, thp, Ru, thu, dRf, dthf = self.point_partials(d, su[d, idx], phi1)
        du = (idx / (n_u - 1))[:, None] * self.dl[d, 2]
        return R, th, Rp + Ru[:, None] * du, thp + thu[:, None] * du, dRf, dthf

    def span_motion(self, d, tabs):
        """d(lowest, highest radius)/dp (N, n) of the conjugate CS of designs d: its end points'."""
        return (np.array([tabs[k][2][0] for k in d]).reshape(-1, self.n),
                np.array([tabs[k][2][-1] for k in d]).reshape(-1, self.n))

    def sampled_gap(self, d, phi1, tabs):
        """gap_R (mm) of designs d at poses phi1 against the conjugate CS, from the FS flank samples, with its
        d/dp (N, n) and d/dphi1: the derivative of the candidate that is active in the numeric solution
        (`gaps.SampledGap.active`) - a sample, the vertex of the parabola through the least sample and its
        neighbours, or an end of the common span (the FS flank interpolated between two samples there)."""
        b, src = self.b, self.source("conjugate")
        n = len(d)
        kind, k, R_num = src.active(d, phi1)
        rows = np.arange(n)
        i_min, i_max = np.argmin(R_num, axis=1), np.argmax(R_num, axis=1)
        lo_cs, hi_cs = src.lo[d], src.hi[d]
        is_v, is_lo, is_hi = kind == 1, kind == 2, kind == 3
        own_lo, own_hi = R_num[rows, i_min] >= lo_cs, R_num[rows, i_max] <= hi_cs
        ext = np.where(is_lo, i_min, i_max)
        edge = is_lo | is_hi
        cols = np.stack([np.where(is_v | edge, k - 1, k), k, np.where(is_v, k + 1, np.where(edge, ext, k))], axis=1)
        R, th, dR, dth, dRf, dthf = (x.reshape(n, 3, *x.shape[1:]) for x in
                                     self.samples_at(np.repeat(d, 3), np.repeat(phi1, 3), cols.ravel()))
        t, tp, tR = self.conjugate_theta(np.repeat(d, 3), R.ravel(), tabs)
        t, tp, tR = t.reshape(n, 3), tp.reshape(n, 3, self.n), tR.reshape(n, 3)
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
            d_lo, d_hi = self.span_motion(d[edge], tabs)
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
            te, tpe, tRe = self.conjugate_theta(d[edge], Re, tabs)
            v[edge] = te - (tha + w * (thb - tha))
            g[edge] = (tpe + tRe[:, None] * dRe - (dtha + w[:, None] * (dthb - dtha) + (thb - tha)[:, None] * dw))
            gf[edge] = tRe * dRef - (dthf[edge, 0] + w * (dthf[edge, 1] - dthf[edge, 0]) + (thb - tha) * dwf)
        r_c = b.r_c[d]
        return r_c * v, r_c[:, None] * g + v[:, None] * self.dgear[d, 0], r_c * gf

    def gap(self, prof, d, phi1, ctx, ex=None):
        """gap_R (mm), d/dp (N, n), d/dphi1 of designs d at poses phi1 against CS profile prof."""
        if prof in EXACT_PROFILES:
            return self.exact_gap(prof, d, phi1, ctx, ex)
        return self.sampled_gap(d, phi1, ctx)

    def edge_pose(self, prof, d, phi1, ctx):
        """d(pose where the common span closes)/dp (N, n): overlap = min(R_fs_max, hi) - max(R_fs_min, lo) = 0;
        the fitted CS spans the band (which moves with the gear set only), the conjugate CS its end points."""
        b, n, src = self.b, len(d), self.source(prof)
        if prof in EXACT_PROFILES:
            ex = src.fields(d, b.kin(phi1, d), ("u_rmin", "u_rmax"))
            u = np.r_[ex["u_rmin"], ex["u_rmax"]]
            dd, ph = np.r_[d, d], np.r_[phi1, phi1]
            R, _, Rp, _, Ru, _, Rf, _ = self.point_partials(dd, u, ph)
            dR = Rp + Ru[:, None] * self.end_motion(dd, u)
            lo, hi, d_lo, d_hi = src.lo[d], src.hi[d], self.dgear[d, 1], self.dgear[d, 2]
        else:
            _, _, R_num = src.active(d, phi1)
            idx = np.r_[np.argmin(R_num, axis=1), np.argmax(R_num, axis=1)]
            R, _, dR, _, Rf, _ = self.samples_at(np.r_[d, d], np.r_[phi1, phi1], idx)
            lo, hi = src.lo[d], src.hi[d]
            d_lo, d_hi = self.span_motion(d, ctx)
        return edge_pose_grads(R[:n], R[n:], dR[:n], dR[n:], Rf[:n], Rf[n:], lo, hi, d_lo, d_hi)

    def local_gaps(self, prof, d, x, kind, ctx):
        """(value, d/dp (N, n)) of the local least gaps of designs d at poses x, of kinds kind (index of
        backlash.GAP_KINDS): an end of engagement (1) moves with the design, the others are stationary."""
        v, gm, gf = self.gap(prof, d, x, ctx)
        edge = np.nonzero(kind == 1)[0]
        if edge.size:
            gm[edge] += gf[edge, None] * self.edge_pose(prof, d[edge], x[edge], ctx)
        return v, gm

    # -- the backlash metrics ----------------------------------------------------------------------------------
    def backlash(self, prof, ctx) -> dict:
        """{short name: (values (nd,), d/dp (nd, n))} (mm) of backlash max, mean, std, the margin and the least
        gap against CS profile prof (with the engine's smoothing: the smooth max and margin)."""
        b, n, nd = self.b, self.n, self.b.nd
        out = {k: (np.full(nd, np.nan), np.full((nd, n), np.nan))
               for k in ("max", "mean", "std", "cv", "working_mean", "working_max", "margin", "least_gap")}
        r = self.rec.backlash.get(prof)
        if r is None:
            return out
        dd, rows, pose = r.dd, r.rows, r.pose
        nj = len(b.sh.phi_j)
        working = b.sh.working
        phi1 = b.pair_phi1(rows, pose)
        v, g = np.full(len(rows), np.nan), np.full((len(rows), n), np.nan)
        f = np.nonzero(np.isfinite(r.gap))[0]
        if f.size:
            ex = {k: r.active[k][f] for k in ("u", "kind")} if prof in EXACT_PROFILES else None
            v[f], g[f], gf = self.gap(prof, rows[f], phi1[f], ctx, ex)
            if self.moves:                      # a pair sits at a fixed phi: its phi1 moves with the wave
                _, dphi = self.pose_motion(rows[f], phi1[f])
                g[f] -= gf[:, None] * dphi / b.dphi(phi1[f], rows[f])[:, None]
        v, g = v.reshape(len(dd), 2 * nj), g.reshape(len(dd), 2 * nj, n)
        B, dB = v[:, :nj] + v[:, nj:], g[:, :nj] + g[:, nj:]
        for row, d in enumerate(dd):
            e = np.isfinite(B[row])
            if not e.any():
                continue
            Bv, dBv = B[row][e], dB[row][e]
            mean, std = Bv.mean(), Bv.std()
            d_mean = dBv.mean(axis=0)
            out["mean"][0][d], out["mean"][1][d] = mean, d_mean
            out["std"][0][d] = std
            out["std"][1][d] = ((Bv - mean)[:, None] * (dBv - d_mean)).mean(axis=0) / std if std > 0 else np.zeros(n)
            out["cv"][0][d], out["cv"][1][d] = std / mean, (out["std"][1][d] * mean - std * d_mean) / mean ** 2
            if self.rec.tau > 0.0:
                out["max"][0][d], w = soft_extreme(Bv, self.rec.tau, "max")
                out["max"][1][d] = w @ dBv
            else:
                i = int(np.argmax(Bv))
                out["max"][0][d], out["max"][1][d] = Bv[i], dBv[i]
            ew = e & working
            if ew.any():                        # the working zone's pairs: their mean and the active max
                out["working_mean"][0][d], out["working_mean"][1][d] = B[row][ew].mean(), dB[row][ew].mean(axis=0)
                i = int(np.argmax(np.where(ew, B[row], -np.inf)))
                out["working_max"][0][d], out["working_max"][1][d] = B[row, i], dB[row, i]
        for key in ("margin", "least_gap"):
            x, kind = getattr(r, key)
            ok = np.nonzero(np.isfinite(x))[0]
            if ok.size:
                out[key][0][dd[ok]], out[key][1][dd[ok]] = self.local_gaps(prof, dd[ok], x[ok], kind[ok], ctx)
        if self.rec.tau > 0.0:                          # the smooth margin: log-sum-exp of its elements
            el_rows, x, kind = r.elements
            val, grad = self.local_gaps(prof, dd[el_rows], x, kind, ctx)
            for row in np.unique(el_rows):
                m = el_rows == row
                out["margin"][0][dd[row]], w = soft_extreme(val[m], self.rec.tau, "min")
                out["margin"][1][dd[row]] = w @ grad[m]
        return out

    # -- all ------------------------------------------------------------------------------------------------------
    def metrics(self, keys=None) -> dict:
        """{(name, profile or None): (values from the graphs (nd,), d/dp (nd, n))} of every differentiable
        metric, in the metrics' units (mm, deg; um for the backlash metrics); keys: only those (name,
        profile) pairs (and what they need: no zones without a zone metric, no conjugate CS points where the
        CS is held and double-arc)."""
        want = None if keys is None else set(keys)
        zones = want is None or any(prof is None and name != "root_stress_index" for name, prof in want)
        profiles = [p for p in self.rec.profiles if want is None or any(q == p for _, q in want)]
        points = "conjugate" in profiles or ("fitted" in profiles and not self.fixed_cs)
        out = {}
        if zones or points:
            u, du, dphi1 = self.piece_ends()
        if zones:
            for k, (v, g) in self.zone_grads(u, du, dphi1).items():
                s = METRIC[k].scale
                out[(k, None)] = (v * s, g * s)
        if want is None or ("root_stress_index", None) in want:
            r = self.m.call(self.m.root, self.p.T, self.turns.T)
            out[("root_stress_index", None)] = (np.ravel(r["index"]), blocks(r["dindex_dp"], self.n)[:, 0])
        pts = self.cs_points(du) if points else None
        held = np.zeros((self.b.nd, 6, self.n))
        ctx = {}
        for prof in profiles:
            if prof == "conjugate":
                ctx[prof] = self.conjugate_tables(pts)
            else:               # a given CS is held; the fitted one moves with its fit unless held
                ctx[prof] = self.offset_motion(self.circle_grads(pts) if prof == "fitted" and not self.fixed_cs
                                               else held)
        for prof, c in ctx.items():
            for short, (v, g) in self.backlash(prof, c).items():
                name = SUMMARY_METRICS[short]
                s = METRIC[name].scale
                out[(name, prof)] = (v * s, g * s)
        return out


# -- the pieces the derivatives are made of ------------------------------------------------------------------------
def active_gap_grads(partials, span, du_held, cs_theta, r_c, d_span, d_rc):
    """gap_R (mm) at the active points of `gap.fitted_gap`, with its d/dp (n, np) and d/dphi1.

    partials: `BatchGradients.point_partials` of the points; span: where the point is a crossing of an end of the CS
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


def measure_grad(intervals, grads, k: int, tol: float, width: int) -> np.ndarray:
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
