"""Exact first derivatives of an analysis with respect to p = (rho_a [mm], rho_f [mm], gamma [rad]).

Every reported number is, at a given design, an explicit function of a few solved quantities: roots
(contact poses, ends of contact runs, ends of engagement), extrema (turning points of the contact
curves) and optima (the fitted circles). Their derivatives follow from the implicit function theorem
at the numeric solution, with the model's partial derivatives from the CasADi graphs of
hdopt.symbolic; a minimum or maximum takes the derivative of its active element.
"""
from __future__ import annotations

import numpy as np

from .analysis import Analysis
from .conjugate import Piece
from .symbolic import SymbolicModel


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
        self._ends = [self._piece_ends(pc) for pc in a.pieces]

    # -- ends of the contact pieces ----------------------------------------------------------------
    def _bound_grad(self, seg: int, side: str) -> np.ndarray:
        """d(segment bound)/dp: the bounds are 0, l1, l2, l3."""
        idx = {("seg_lo", 0): None, ("seg_lo", 1): 0, ("seg_lo", 2): 1,
               ("seg_hi", 0): 0, ("seg_hi", 1): 1, ("seg_hi", 2): 2}[(side, seg)]
        return np.zeros(3) if idx is None else self.dl[idx]

    def _piece_ends(self, pc: Piece):
        """[(du/dp, dphi1/dp)] for the start and the end knot of a piece."""
        f = self.m.contact[pc.segment]
        phi1 = np.array([pc.phi1[0], pc.phi1[-1]])
        r = self.m.call(f, self.p, self.turns, phi1[None, :], self.mids[pc.segment])
        out = []
        du_dp_all, dR_dp_all = blocks(r["du_dp"], 3), blocks(r["dR_dp"], 3)
        for i, kind in enumerate(pc.kinds):
            du_dp, dR_dp = du_dp_all[i, 0], dR_dp_all[i, 0]
            du_dphi1 = float(np.ravel(r["du_dphi1"])[i])
            dR_dphi1 = float(np.ravel(r["dR_dphi1"])[i])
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

    def conjugate_length(self) -> np.ndarray:
        return self.conjugate_length_by_segment().sum(axis=0)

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


def blocks(arr, width: int) -> np.ndarray:
    """Split a mapped Jacobian (rows, width * n), blocks side by side, into (n, rows, width)."""
    arr = np.asarray(arr)
    n = arr.shape[1] // width
    return arr.reshape(arr.shape[0], n, width).transpose(1, 0, 2)


def measure_grad(intervals, grads, k: int, tol: float) -> np.ndarray:
    """d/dp of the measure covered at least k times by closed intervals whose ends move by grads.

    Ends that coincide and are of one kind (starts, or ends) move together: a group of m of them at x,
    with c other intervals strictly covering x, changes the measure by its motion when c < k <= c + m.
    """
    pts = []
    for (a, b), (ga, gb) in zip(intervals, grads):
        pts.append((a, -1, np.asarray(ga, float)))
        pts.append((b, +1, np.asarray(gb, float)))
    total = np.zeros(3)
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
