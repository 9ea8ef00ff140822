"""CasADi graphs of the model's closed forms, built from the same functions the numpy path runs.

For one gear set (every input but rho_a, rho_f, gamma), `SymbolicModel` holds CasADi Functions of the
design variables p = (rho_a [mm], rho_f [mm], gamma [rad]) and of the pose or flank position, with
their exact Jacobians. Branch selectors (whole turns of the crossing angles, the arcs' middle angles)
are inputs: they come from the numeric solution and only pick which root a formula stands for.
"""
from __future__ import annotations

from functools import lru_cache

import casadi as ca
import numpy as np

from .backend import casadi_ns
from .conjugate import segment_contact
from .design import Design
from .profile import crossing_angle, segment_point, tooth_formulas
from .wave import EllipticWave, to_s2


def _jac_function(name, inputs, names_in, outputs, names_out, wrt):
    """A Function returning each output and its Jacobian with respect to each input named in wrt."""
    outs, labels = [], []
    for o, on in zip(outputs, names_out):
        outs.append(o)
        labels.append(on)
        for w in wrt:
            outs.append(ca.jacobian(o, inputs[names_in.index(w)]))
            labels.append(f"d{on}_d{w}")
    return ca.Function(name, inputs, outs, names_in, labels)


class SymbolicModel:
    """CasADi Functions of one gear set; evaluate them on many points at once with `call`."""

    def __init__(self, design: Design):
        self.design = design
        xp = casadi_ns()
        wave = EllipticWave.from_design(design)
        p = ca.SX.sym("p", 3)
        turns = ca.SX.sym("turns", 2)
        phi1, u, mid = ca.SX.sym("phi1"), ca.SX.sym("u"), ca.SX.sym("mid")
        t = tooth_formulas(design, p[0], p[1], p[2], (turns[0], turns[1]), xp)
        kin = wave.kinematics(phi1, xp)
        self.lengths = _jac_function("lengths", [p, turns], ["p", "turns"],
                                     [ca.vertcat(t.l1, t.l2, t.l3)], ["l"], ["p"])
        self.contact, self.point = [], []
        for seg in range(3):
            cu, cx, cy = segment_contact(seg, t, kin, mid, xp)
            X, Y = to_s2(kin, cx, cy, xp)
            self.contact.append(_jac_function(
                f"contact{seg}", [p, turns, phi1, mid], ["p", "turns", "phi1", "mid"],
                [cu, ca.sqrt(X * X + Y * Y)], ["u", "R"], ["p", "phi1"]))
            x1, y1, _, _ = segment_point(seg, t, u, xp)
            X, Y = to_s2(kin, x1, y1, xp)
            self.point.append(_jac_function(
                f"point{seg}", [p, turns, u, phi1], ["p", "turns", "u", "phi1"],
                [ca.sqrt(X * X + Y * Y), ca.atan2(X, Y), X, Y], ["R", "theta", "x", "y"], ["p", "u", "phi1"]))

    @staticmethod
    def call(f: ca.Function, *args):
        """Evaluate f on columns: every argument is broadcast to N columns; outputs as numpy (rows, N)."""
        cols = [np.atleast_2d(np.asarray(a, dtype=float)) for a in args]
        cols = [c.T if c.shape[0] != f.size1_in(i) and c.shape[1] == f.size1_in(i) else c
                for i, c in enumerate(cols)]
        n = max(c.shape[1] for c in cols)
        cols = [np.broadcast_to(c, (c.shape[0], n)) if c.shape[1] == 1 else c for c in cols]
        out = _mapped(f, n)(*cols)
        out = out if isinstance(out, (list, tuple)) else [out]
        return {name: np.asarray(o) for name, o in zip(f.name_out(), out)}


@lru_cache(maxsize=256)
def _mapped_cached(f_ser: str, n: int):
    return ca.Function.deserialize(f_ser).map(n)


_MAPS: dict = {}


def _mapped(f: ca.Function, n: int) -> ca.Function:
    key = (id(f), n)
    if key not in _MAPS:
        _MAPS[key] = f.map(n)
    return _MAPS[key]


def fitted_flank_functions():
    """CasADi Functions of the fitted flank: c = (K1x, K1y, R1, K2x, K2y, R2), the tangent side s = +-1."""
    xp = casadi_ns()
    c = ca.SX.sym("c", 6)
    s, R, turn = ca.SX.sym("s"), ca.SX.sym("R"), ca.SX.sym("turn")
    K1, R1, K2, R2 = (c[0], c[1]), c[2], (c[3], c[4]), c[5]
    # concave arc (centre K1, points K1 + R1 e) and convex arc (centre K2, points K2 - R2 e) at radius R
    xi1 = crossing_angle(K1[0], K1[1], R1, +1.0, R, xp) + 2 * np.pi * turn
    th_cc = ca.atan2(K1[0] + R1 * ca.cos(xi1), K1[1] + R1 * ca.sin(xi1))
    xi2 = crossing_angle(K2[0], K2[1], R2, -1.0, R, xp) + 2 * np.pi * turn
    th_cv = ca.atan2(K2[0] - R2 * ca.cos(xi2), K2[1] - R2 * ca.sin(xi2))
    # the common tangent: P1 = K1 + R1 e(xi0), P2 = K2 - R2 e(xi0), xi0 = angle(D) + s acos((R1+R2)/|D|)
    Dx, Dy = K2[0] - K1[0], K2[1] - K1[1]
    xi0 = ca.atan2(Dy, Dx) + s * ca.acos((R1 + R2) / ca.sqrt(Dx * Dx + Dy * Dy))
    P1 = (K1[0] + R1 * ca.cos(xi0), K1[1] + R1 * ca.sin(xi0))
    P2 = (K2[0] - R2 * ca.cos(xi0), K2[1] - R2 * ca.sin(xi0))
    # the line point at radius R: |P1 + t (P2 - P1)| = R, the root with t in [0, 1] (|P1| > R > |P2|)
    ex, ey = P2[0] - P1[0], P2[1] - P1[1]
    qa = ex * ex + ey * ey
    qb = 2 * (P1[0] * ex + P1[1] * ey)
    qc = P1[0] * P1[0] + P1[1] * P1[1] - R * R
    tq = (-qb + s * 0 + ca.sqrt(qb * qb - 4 * qa * qc)) / (2 * qa)
    th_ln = ca.atan2(P1[0] + tq * ex, P1[1] + tq * ey)
    out = {}
    for name, th in (("concave", th_cc), ("line", th_ln), ("convex", th_cv)):
        out[name] = _jac_function(f"theta_{name}", [c, s, R, turn], ["c", "s", "R", "turn"],
                                  [th], ["theta"], ["c", "R"])
    out["tangent"] = ca.Function("tangent", [c, s], [ca.sqrt(P1[0] ** 2 + P1[1] ** 2),
                                                     ca.sqrt(P2[0] ** 2 + P2[1] ** 2)], ["c", "s"], ["R1", "R2"])
    return out


def circle_fit_functions():
    """Per-point Hessian blocks of the geometric circle fit S = sum (|P - K| - R)^2, c = (Kx, Ky, R)."""
    c, P = ca.SX.sym("c", 3), ca.SX.sym("P", 2)
    r = ca.sqrt((P[0] - c[0]) ** 2 + (P[1] - c[1]) ** 2) - c[2]
    g = ca.gradient(r * r, c)
    return ca.Function("fit_point", [c, P], [ca.jacobian(g, c), ca.jacobian(g, P)], ["c", "P"], ["Hcc", "HcP"])
