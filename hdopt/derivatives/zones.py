"""The derivatives of the contact pieces' ends and of the zone metrics (MODEL.md §5): the lengths covered
once by each segment's pieces and twice by all, the poses with contact, the teeth in contact and the blank
zone, as the pieces' ends move (`numerics.intervals.measure_covered` with its gradient)."""
from __future__ import annotations

import numpy as np

from ..engine.conjugate import KNOT_TURN, ZONE_KEYS, PieceTable, teeth_in_contact
from ..numerics.intervals import measure_covered
from .graphs import Graphs

POSE_TOL = 1e-13         # rad: the ends of pose intervals that are one end
LENGTHS = ("conjugate_length_convex_mm", "conjugate_length_tangent_mm", "conjugate_length_concave_mm")


class ZoneGrads:
    """The contact pieces of a recorded batch and the zone metrics' derivatives: graphs (`Graphs`), pieces
    (`engine.conjugate.PieceTable`: their designs, segments, knots' poses and kinds), zones (each design's
    `conjugate` zones, as the engine measured them)."""

    def __init__(self, graphs: Graphs, pieces: PieceTable, zones):
        self.gr, self.P, self.zones = graphs, pieces, zones
        self.KPH, self.KK = pieces.knot_phi1, pieces.knot_kind

    def piece_ends(self):
        """u (npieces, 2) from the graphs, du/dp and dphi1/dp (npieces, 2, n) of every piece's start and end
        knot: a grid pose or a turning point holds its pose, an end on a segment's bound holds u there, an
        end on the band holds the contact's radius on the band's edge."""
        gr, P, n = self.gr, self.P, self.gr.n
        npc = len(P.gid)
        u, du, dphi1 = np.zeros((npc, 2)), np.zeros((npc, 2, n)), np.zeros((npc, 2, n))
        for e, key in enumerate(("start", "end")):
            kn = getattr(P, key)
            for seg in range(3):
                m = np.nonzero(P.seg == seg)[0]
                if m.size == 0:
                    continue
                g = P.gid[m]
                r = gr.contact(seg, g, self.KPH[kn[m]])
                du_dp, dR_dp, du_f, dR_f = r["du_dp"], r["dR_dp"], r["du_dphi1"], r["dR_dphi1"]
                kind = self.KK[kn[m]][:, None]
                lo = gr.dl[g, seg - 1] if seg > 0 else np.zeros((len(m), n))
                hi = gr.dl[g, seg]
                bound = np.where(kind == 1, lo, hi)
                edge = np.where(kind == 3, gr.dgear[g, 1], gr.dgear[g, 2])     # kind 3: the band's lo, 4: hi
                held = (kind == 0) | (kind == KNOT_TURN)
                on_bound = (kind == 1) | (kind == 2)
                with np.errstate(divide="ignore", invalid="ignore"):
                    f = np.where(held, 0.0, np.where(on_bound, (bound - du_dp) / du_f[:, None],
                                                      (edge - dR_dp) / dR_f[:, None]))
                dphi1[m, e] = f
                du[m, e] = np.where(on_bound, bound, du_dp + du_f[:, None] * f)
                l_lo = gr.l[g, seg - 1] if seg > 0 else np.zeros(len(m))
                u[m, e] = np.where(kind[:, 0] == 1, l_lo, np.where(kind[:, 0] == 2, gr.l[g, seg], r["u"]))
        return u, du, dphi1

    def by_design(self):
        """The pieces of each design: a list of index arrays."""
        gid = self.P.gid
        order = np.argsort(gid, kind="stable")
        bounds = np.searchsorted(gid[order], np.arange(self.gr.nd + 1))
        return [order[bounds[d]:bounds[d + 1]] for d in range(self.gr.nd)]

    def metrics(self, u, du, dphi1) -> dict:
        """{zone metric: (values from the graphs (nd,), d/dp (nd, n))} in mm and rad from the pieces' ends
        (`piece_ends`): the lengths covered once by each segment's pieces and twice by all (their
        u-intervals), the poses with contact and the blank zone (their pose intervals)."""
        b, P, gr, nd, n = self.gr.b, self.P, self.gr, self.gr.nd, self.gr.n
        out = {k: (np.zeros(nd), np.zeros((nd, n))) for k in (*ZONE_KEYS, "blank_zone_deg", "contact_poses_deg",
                                                                "teeth_in_contact")}
        ph = np.c_[self.KPH[P.start], self.KPH[P.end]]
        dphi = gr.phi_grads(np.repeat(P.gid, 2), ph.ravel(), dphi1.reshape(-1, n)).reshape(-1, 2, n)
        phi = b.phi(ph, P.gid[:, None])
        flip = u[:, 0] > u[:, 1]                       # the u-intervals: ascending
        ivs = np.where(flip[:, None], u[:, ::-1], u)
        grads = np.where(flip[:, None, None], du[:, ::-1], du)
        for d, ps in enumerate(self.by_design()):
            tol = 1e-12 * b.T["l3"][d]
            segs = P.seg[ps]
            for s, name in enumerate(LENGTHS):
                sel = ps[segs == s]
                out[name][0][d], out[name][1][d] = measure_covered(
                    [tuple(iv) for iv in ivs[sel]], 1, grads[sel], tol)
            for k in (0, 1):
                out["conjugate_length_mm"][k][d] = sum(out[nm][k][d] for nm in LENGTHS)
            out["secondary_length_mm"][0][d], out["secondary_length_mm"][1][d] = measure_covered(
                [tuple(iv) for iv in ivs[ps]], 2, grads[ps], tol)
            self.poses(d, ps, phi, dphi, out)
        return out

    def poses(self, d, ps, phi, dphi, out) -> None:
        """Design d's contact poses, teeth in contact and blank zone into out, from its pieces ps' pose
        intervals phi (ascending along a piece) and their d/dp dphi."""
        pivs = [(phi[q, 0], phi[q, 1]) for q in ps]
        z = self.zones[d]
        out["contact_poses_deg"][0][d] = z.contact_poses
        out["contact_poses_deg"][1][d] = measure_covered(pivs, 1, dphi[ps].reshape(len(ps), 2, -1), POSE_TOL)[1]
        for k in (0, 1):
            out["teeth_in_contact"][k][d] = teeth_in_contact(self.gr.b.sh.z_f, out["contact_poses_deg"][k][d])
        out["blank_zone_deg"][0][d] = z.blank_zone
        if z.blank_between is not None:
            lo, hi = z.blank_between
            g_lo = next((dphi[q, 1] for iv, q in zip(pivs, ps) if abs(iv[1] - lo) < POSE_TOL), np.nan)
            g_hi = next((dphi[q, 0] for iv, q in zip(pivs, ps) if abs(iv[0] - hi) < POSE_TOL), np.nan)
            out["blank_zone_deg"][1][d] = g_hi - g_lo
