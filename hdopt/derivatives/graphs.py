"""The CasADi graphs of `symbolic` at elements of a recorded batch's designs: the model's parameters p of
each design, its flank's turns and segment lengths, its wave generator's free constant and the gear set's
motion, and the graphs of contacts, poses and flank points (with their partial derivatives) at given
elements - what every stage's derivative (`zones`, `profiles`, `gaps`, `backlash`) is made of."""
from __future__ import annotations

import numpy as np

from ..engine.grid import Designs
from .symbolic import blocks


class Graphs:
    """The graphs at elements of a recorded batch's designs b (`grid.Designs`) for model
    (`SymbolicModel`): p (nd, n), turns (nd, 2), l (nd, 3: l1, l2, l3) and dl (nd, 3, n), the wave generators'
    free constants w (nd,) with their motion dw (nd, n), moves (whether p holds more than the tooth) and
    dgear (nd, 3, n): d(r_c, band lo, band hi)/dp."""

    def __init__(self, b: Designs, model):
        self.b, self.m = b, model
        n = self.n = model.n
        self.nd = b.nd
        self.p = model.params(b.designs)                                          # (nd, n)
        self.turns = np.array([t.turns for t in b.teeth], dtype=float)          # (nd, 2)
        L = model.call(model.lengths, self.p.T, self.turns.T)
        self.l = L["l"].T                                                        # (nd, 3): l1, l2, l3 (CasADi)
        self.dl = blocks(L["dl_dp"], n)                                          # (nd, 3 (l1, l2, l3), n)
        waves = [b.sh.waves[i] for i in b.widx]
        self.w = np.array([getattr(v, v.free) if v.free else 0.0 for v in waves], dtype=float)
        self.dw = model.free_grads(self.p, self.w)                              # (nd, n)
        self.moves = bool(model.extra)
        self.dgear = (blocks(model.call(model.gear, self.p.T)["dgear_dp"], n) if self.moves
                      else np.zeros((b.nd, 3, n)))                                # (nd, 3, n)

    def mid(self, seg, g):
        """The engine's mid constant of segment seg of designs g (0 on the line)."""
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
        T = self.b.T
        seg = np.where(u <= T["l1"][d], 0, np.where(u <= T["l2"][d], 1, 2))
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

    def end_motion(self, d, u):
        """du/dp of flank points held at their place: the root end D moves with l3, every other point is held
        at fixed u (the tip end A is u = 0; elsewhere the point is stationary in what it serves)."""
        return np.where((u == self.b.T["l3"][d])[:, None], self.dl[d, 2], 0.0)

    def root(self):
        """(root stress index (nd,), its d/dp (nd, n)) from its graph."""
        r = self.m.call(self.m.root, self.p.T, self.turns.T)
        return np.ravel(r["index"]), blocks(r["dindex_dp"], self.n)[:, 0]
