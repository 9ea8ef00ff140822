"""Exact derivatives of the design-batched metrics, for many designs at once (`Objectives.jacobian`).

    grads = BatchGradients(batch, model).metrics()   # {(metric, profile): (nd, np) d metric / dp}

A batch run with record=True (`engine.batch.Batch`) leaves every solved quantity of every design: the ends
of the contact pieces (and what ends each), the primary contacts of the flank points (and where each
flank point comes from), the fitted circles, the active flank point of every gap. Their derivatives
follow as in `sensitivity` - the implicit function theorem at each root, the active element of each
minimum or maximum, the circle fit's optimality condition - with the model's partial derivatives from
the CasADi graphs of `symbolic` evaluated on all elements of all designs at once (`SymbolicModel.call`,
one mapped call per graph and segment). p is the model's parameters (`SymbolicModel.fields`): the tooth's
rho_a, rho_f, gamma, and any other field of the gear set; as those move, so do the wave generator (the
poses at a fixed phi1, the tooth pairs' phi1 at their fixed phi), r_c and the CS band.
"""
from __future__ import annotations

import numpy as np

from ..engine.batch import KNOT_TURN, ZONE_KEYS, Batch
from ..metrics import METRIC, SUMMARY_METRICS
from .sensitivity import active_gap_grads, edge_pose_grads, measure_grad, point_partials
from .symbolic import blocks, circle_fit_functions, dense, fitted_flank_functions, mapped


class BatchGradients:
    """The derivatives of one recorded batch (`Batch(..., record=True).run()`)."""

    def __init__(self, b: Batch, model):
        self.b, self.m = b, model
        n = self.n = model.n
        self.p = model.params(b.designs)                                          # (nd, n)
        self.turns = np.array([t.turns for t in b.teeth], dtype=float)          # (nd, 2)
        L = self.m.call(self.m.lengths, self.p.T, self.turns.T)
        self.dl = blocks(L["dl_dp"], n)                                          # (nd, 3 (l1, l2, l3), n)
        # the wave generators' free constants with their motion, and d(r_c, band lo, band hi)/dp
        waves = [b.sh.waves[i] for i in b.widx]
        self.w = np.array([getattr(v, v.free) if v.free else 0.0 for v in waves], dtype=float)
        self.dw = model.free_grads(self.p, self.w)                              # (nd, n)
        self.moves = bool(model.extra)            # whether p holds more than the tooth (else: no gear-set motion)
        self.dgear = (blocks(self.m.call(self.m.gear, self.p.T)["dgear_dp"], n) if self.moves
                      else np.zeros((b.nd, 3, n)))                                # (nd, 3, n)

    def mid(self, seg, g):
        return self.b.mid[seg][g] if seg != 1 else np.zeros(len(g))

    def contact(self, seg, g, phi1):
        """`SymbolicModel.contact_at` of segment seg at poses phi1 of designs g."""
        return self.m.contact_at(seg, self.p[g].T, self.turns[g].T, phi1, self.mid(seg, g)[None, :],
                                 self.w[g][None, :], self.dw[g])

    def pose_motion(self, g, phi1):
        """d(rho, g, beta)/dp (N, 3, n) and dphi/dp (N, n) of designs g at fixed poses phi1 (None: no motion)."""
        if not self.moves:
            return None, None
        return self.m.pose_grads(self.p[g].T, phi1, self.w[g][None, :], self.dw[g])

    def point(self, seg, g, u, phi1):
        return self.m.point_at(seg, self.p[g].T, self.turns[g].T, u[None, :], phi1, self.b.kin(phi1, g),
                               self.pose_motion(g, phi1)[0])

    # -- the contact pieces' ends ---------------------------------------------------------------------------
    def piece_end_grads(self):
        """du/dp (npieces, 2, n) of every piece's start and end knot (`Sensitivity._piece_ends`)."""
        rec, n = self.b.rec, self.n
        P = rec["P"]
        npc = len(P["gid"])
        out = np.zeros((npc, 2, n))
        for e, key in enumerate(("start", "end")):
            kn = P[key]
            for seg in range(3):
                m = np.nonzero(P["seg"] == seg)[0]
                if m.size == 0:
                    continue
                g = P["gid"][m]
                r = self.contact(seg, g, rec["KPH"][kn[m]])
                du_dp, dR_dp, du_f, dR_f = r["du_dp"], r["dR_dp"], r["du_dphi1"], r["dR_dphi1"]
                kind = rec["KK"][kn[m]]
                lo_b = (np.zeros((len(m), n)) if seg == 0 else self.dl[g, seg - 1])
                hi_b = self.dl[g, seg]
                # an end on the band: the contact's radius stays on the band's edge (kind 3: lo, 4: hi)
                edge = np.where((kind == 3)[:, None], self.dgear[g, 1], self.dgear[g, 2])
                with np.errstate(divide="ignore", invalid="ignore"):
                    band = du_dp + du_f[:, None] * ((edge - dR_dp) / dR_f[:, None])
                out[m, e] = np.where((kind == 1)[:, None], lo_b, np.where((kind == 2)[:, None], hi_b,
                                     np.where(((kind == 0) | (kind == KNOT_TURN))[:, None], du_dp, band)))
        return out

    def zone_grads(self, ends):
        """d(zone lengths)/dp of every design (`Sensitivity.conjugate_length_by_segment`, `secondary_length`)."""
        rec, nd = self.b.rec, self.b.nd
        P = rec["P"]
        u0, u1 = rec["KU"][P["start"]], rec["KU"][P["end"]]
        out = {k: np.zeros((nd, self.n)) for k in ZONE_KEYS}
        order = np.argsort(P["gid"], kind="stable")
        bounds = np.searchsorted(P["gid"][order], np.arange(nd + 1))
        names = ("conjugate_length_convex_mm", "conjugate_length_tangent_mm", "conjugate_length_concave_mm")
        for d in range(nd):
            ps = order[bounds[d]:bounds[d + 1]]
            ivs, grads = [], []
            for q in ps:
                (a, ga), (c, gc) = (u0[q], ends[q, 0]), (u1[q], ends[q, 1])
                if a > c:
                    (a, ga), (c, gc) = (c, gc), (a, ga)
                ivs.append((a, c))
                grads.append((ga, gc))
            tol = 1e-12 * self.b.T["l3"][d]
            segs = P["seg"][ps]
            for s in range(3):
                sel = [i for i in range(len(ps)) if segs[i] == s]
                out[names[s]][d] = measure_grad([ivs[i] for i in sel], [grads[i] for i in sel], 1, tol, self.n)
            out["conjugate_length_mm"][d] = sum(out[nm][d] for nm in names)
            out["secondary_length_mm"][d] = measure_grad(ivs, grads, 2, tol, self.n)
        return out

    # -- the conjugate CS points and the fitted circles --------------------------------------------------------
    def cs_point_grads(self, ends):
        """d(x2, y2)/dp (N, 2, n) of the primary contacts (`BacklashSensitivity._cs_points`)."""
        b, rec = self.b, self.b.rec
        c = rec["prim"]
        g, u, seg, phi1, src = c["gid"], c["u"], c["seg"], c["phi1"], c["src"]
        n = b.sh.numerics.n_flank
        du = np.zeros((len(g), self.n))
        grid = src < n
        du[grid] = (src[grid] / (n - 1))[:, None] * self.dl[g[grid], 2]
        du[src == n] = self.dl[g[src == n], 0]
        du[src == n + 1] = self.dl[g[src == n + 1], 1]
        pe = np.nonzero(src >= n + 2)[0]
        if pe.size:
            col = src[pe] - n
            piece = b.extra_piece[g[pe], col]
            P, KU = rec["P"], rec["KU"]
            lo_is_start = KU[P["start"][piece]] <= KU[P["end"][piece]]
            is_lo = col % 2 == 0
            du[pe] = ends[piece, np.where(is_lo == lo_is_start, 0, 1)]
        dP = np.zeros((len(g), 2, self.n))
        for s in range(3):
            m = np.nonzero(seg == s)[0]
            if m.size == 0:
                continue
            r = self.contact(s, g[m], phi1[m])
            du_dp, du_f = r["du_dp"], r["du_dphi1"]
            with np.errstate(divide="ignore", invalid="ignore"):
                dphi1 = (du[m] - du_dp) / du_f[:, None]
            dphi1 = np.where(np.isfinite(dphi1), dphi1, 0.0)        # a turning point: the pose is stationary
            pt = self.point(s, g[m], u[m], phi1[m])
            for i, name in enumerate(("x", "y")):
                dP[m, i] = (blocks(pt[f"d{name}_dp"], self.n)[:, 0] + np.ravel(pt[f"d{name}_du"])[:, None] * du[m]
                            + np.ravel(pt[f"d{name}_dphi1"])[:, None] * dphi1)
        return dP

    def circle_grads(self, dP):
        """dc/dp (nd, 6, n), c = (K1x, K1y, R1, K2x, K2y, R2): the implicit function theorem on each circle
        fit's optimum (`BacklashSensitivity._fit`)."""
        b, rec = self.b, self.b.rec
        c = rec["prim"]
        nd, n = b.nd, self.n
        C = np.array([t.c if t is not None else (np.nan,) * 6 for t in rec["tables"]])      # (nd, 6)
        m = np.nonzero(c["seg"] != 1)[0]
        if m.size == 0:                                   # no design of the batch has a fitted CS
            return np.full((nd, 6, n), np.nan)
        g = c["gid"][m]
        hi_grp = (c["seg"][m] == 2).astype(int)
        cc = np.where(hi_grp[:, None] == 1, C[g][:, 3:], C[g][:, :3])                          # (N, 3)
        out = mapped(circle_fit_functions(), len(m))(cc.T, np.vstack([c["x2"][m], c["y2"][m]]))
        Hcc = blocks(dense(out[0]), 3)                                                           # (N, 3, 3)
        HcP = blocks(dense(out[1]), 2)                                                           # (N, 3, 2)
        rhs_p = np.einsum("nij,njk->nik", HcP, dP[m])                                            # (N, 3, n)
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

    # -- gaps -------------------------------------------------------------------------------------------------
    def cs_theta(self, d, R, dc):
        """theta_CS(R) of designs d at radii R, d theta/dp at fixed R (N, n) and d theta/dR
        (`BacklashSensitivity.cs_theta`, the fitted profile)."""
        tabs = self.b.rec["tables"]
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

    def _end_motion(self, d, u):
        return np.where((u == self.b.T["l3"][d])[:, None], self.dl[d, 2], 0.0)

    def point_partials(self, d, u, phi1):
        """(R, th, dR/dp, dth/dp, dR/du, dth/du, dR/dphi1, dth/dphi1) of flank points u of designs d
        (`sensitivity.point_partials`)."""
        seg = np.where(u <= self.b.T["l1"][d], 0, np.where(u <= self.b.T["l2"][d], 1, 2))
        return point_partials(self.m, seg, u, phi1, lambda m: (self.p[d[m]].T, self.turns[d[m]].T,
                                                               self.b.kin(phi1[m], d[m]),
                                                               self.pose_motion(d[m], phi1[m])[0]))

    def gap_grads(self, d, phi1, ex, dc):
        """gap_R (mm) of designs d at poses phi1 with its d/dp (N, n) and d/dphi1, from the active points ex
        of `backlash.fitted_gap` (`BacklashSensitivity._exact_gap_grads`): a crossing of the span's end
        (kind 1: the band's lo, 2: hi) stays on it as it moves; the gap is an angle times r_c, which moves."""
        u = ex["u"]
        span_end = np.where((ex["kind"] == 1)[:, None], self.dgear[d, 1], self.dgear[d, 2])
        return active_gap_grads(self.point_partials(d, u, phi1), ex["kind"] > 0, self._end_motion(d, u),
                                lambda R: self.cs_theta(d, R, dc), self.b.r_c[d], span_end, self.dgear[d, 0])

    def backlash_grads(self, dc):
        """d(backlash max, mean, std, interference margin, least gap)/dp (mm) of every design
        (`BacklashSensitivity.summary`)."""
        b, rec = self.b, self.b.rec
        nd, n = b.nd, self.n
        out = {k: np.full((nd, n), np.nan) for k in ("max", "mean", "std", "margin", "least_gap")}
        pr = rec.get("pairs")
        if pr is None:
            return out
        dd, rows, pose = pr["dd"], pr["rows"], pr["pose"]
        nj = len(b.sh.phi_j)
        phi1 = b.pair_phi1(rows, pose)
        fin = np.isfinite(pr["gap"])
        v, g = np.full(len(rows), np.nan), np.full((len(rows), n), np.nan)
        f = np.nonzero(fin)[0]
        if f.size:
            v[f], g[f], gf = self.gap_grads(rows[f], phi1[f], {k: pr[k][f] for k in ("u", "kind")}, dc)
            if self.moves:                      # a pair sits at a fixed phi: its phi1 moves with the wave
                _, dphi = self.pose_motion(rows[f], phi1[f])
                dphi_dphi1 = (1.0 - self.b.kin(phi1[f], rows[f]).dg) * b.designs[0].z_c / b.designs[0].z_f
                g[f] += gf[:, None] * (-dphi / dphi_dphi1[:, None])
        v, g = v.reshape(len(dd), 2 * nj), g.reshape(len(dd), 2 * nj, n)
        B, dB = v[:, :nj] + v[:, nj:], g[:, :nj] + g[:, nj:]
        for row, d in enumerate(dd):
            e = np.isfinite(B[row])
            if not e.any():
                continue
            Bv, dBv = B[row][e], dB[row][e]
            mean, std = Bv.mean(), Bv.std()
            d_mean = dBv.mean(axis=0)
            out["mean"][d] = d_mean
            out["std"][d] = ((Bv - mean)[:, None] * (dBv - d_mean)).mean(axis=0) / std if std > 0 else np.zeros(n)
            out["max"][d] = dBv[int(np.argmax(Bv))]
        lg = rec["least_gaps"]
        for key in ("margin", "least_gap"):
            phi1, kind = lg[key]
            ok = np.nonzero(np.isfinite(phi1))[0]
            if ok.size:
                out[key][lg["dd"][ok]] = self.local_gap_grads(lg["dd"][ok], phi1[ok], kind[ok], dc)
        return out

    def local_gap_grads(self, d, x, kind, dc):
        """d/dp of the local least gaps of designs d at poses x, of kinds kind (index of backlash.GAP_KINDS):
        an end of engagement (1) moves with the design, the others are stationary
        (`BacklashSensitivity.local_gap`)."""
        b = self.b
        ex = b.fitted_gap(d, b.kin(x, d), ("u", "kind", "u_rmin", "u_rmax"))
        _, gm, gf = self.gap_grads(d, x, ex, dc)
        edge = np.nonzero(kind == 1)[0]
        if edge.size:
            gm[edge] += gf[edge, None] * self._edge_pose_grads(d[edge], x[edge], ex["u_rmin"][edge], ex["u_rmax"][edge])
        return gm

    def _edge_pose_grads(self, d, phi1, u_min, u_max):
        """d(pose where the common span closes)/dp (`BacklashSensitivity._edge_pose_grad`, the fitted CS:
        its span is the band, which moves with the gear set only)."""
        u = np.r_[u_min, u_max]
        dd, ph = np.r_[d, d], np.r_[phi1, phi1]
        R, _, Rp, _, Ru, _, Rf, _ = self.point_partials(dd, u, ph)
        dR = Rp + Ru[:, None] * self._end_motion(dd, u)
        n = len(d)
        return edge_pose_grads(R[:n], R[n:], dR[:n], dR[n:], Rf[:n], Rf[n:], self.b.cs_lo[d], self.b.cs_hi[d],
                               self.dgear[d, 1], self.dgear[d, 2])

    # -- all -------------------------------------------------------------------------------------------------------
    def metrics(self) -> dict:
        """{(name, profile): d metric/dp (nd, n)} in the metrics' units (mm; um for the backlash metrics)."""
        ends = self.piece_end_grads()
        out = {(k, None): v for k, v in self.zone_grads(ends).items()}
        dc = self.circle_grads(self.cs_point_grads(ends))
        for k, v in self.backlash_grads(dc).items():
            out[(SUMMARY_METRICS[k], "fitted")] = v * METRIC[SUMMARY_METRICS[k]].scale
        return out
