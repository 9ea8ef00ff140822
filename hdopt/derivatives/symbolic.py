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

from ..model.contact import segment_contact
from ..model.design import Design
from ..model.profile import segment_point, tooth_formulas
from ..model.spline import fitted_theta_piece
from ..model.wave import Kinematics, build_wave, to_s2
from .backend import casadi_ns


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
        wave = build_wave(design)
        p = ca.SX.sym("p", 3)
        turns = ca.SX.sym("turns", 2)
        phi1, u, mid = ca.SX.sym("phi1"), ca.SX.sym("u"), ca.SX.sym("mid")
        pose = ca.SX.sym("pose", 3)                  # rho, g, beta of the pose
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
            # a flank point in S2 depends on the pose through rho, g and beta only: those are inputs (from
            # the numeric wave, `point_at`), so that the graph does without the arc-length quadrature
            x1, y1, _, _ = segment_point(seg, t, u, xp)
            X, Y = to_s2(Kinematics(pose[0], None, pose[1], pose[2], None, None, None), x1, y1, xp)
            self.point.append(_jac_function(
                f"point{seg}", [p, turns, u, pose], ["p", "turns", "u", "pose"],
                [ca.sqrt(X * X + Y * Y), ca.atan2(X, Y), X, Y], ["R", "theta", "x", "y"], ["p", "u", "pose"]))
        self.wave = wave

    def point_at(self, seg: int, p, turns, u, phi1) -> dict:
        """`point[seg]` at flank positions u and poses phi1 (any of them one per column), with the pose
        derivatives d*_dphi1 by the chain rule through (rho, g, beta)' = (rho', g', beta')."""
        phi1 = np.ravel(np.asarray(phi1, dtype=float))
        k = self.wave.kinematics(phi1)
        out = self.call(self.point[seg], p, turns, u, np.vstack([k.rho, k.g, k.beta]))
        rates = np.vstack([k.drho, k.dg, k.dbeta])                        # (3, n)
        for name in ("R", "theta", "x", "y"):
            out[f"d{name}_dphi1"] = np.sum(blocks3(out[f"d{name}_dpose"]) * rates.T, axis=1)[None, :]
        return out

    @staticmethod
    def call(f: ca.Function, *args):
        """Evaluate f on columns: every argument is broadcast to N columns; outputs as numpy (rows, N).
        Many columns go through one map of CALL_BLOCK columns, block by block (a map of each size would
        be built anew: that costs more than the evaluation)."""
        cols = [np.atleast_2d(np.asarray(a, dtype=float)) for a in args]
        cols = [c.T if c.shape[0] != f.size1_in(i) and c.shape[1] == f.size1_in(i) else c
                for i, c in enumerate(cols)]
        n = max(c.shape[1] for c in cols)
        if min(c.shape[1] for c in cols) == 0:                    # no columns: empty outputs
            return {name: np.zeros((f.size1_out(i), 0)) for i, name in enumerate(f.name_out())}
        cols = [np.broadcast_to(c, (c.shape[0], n)) if c.shape[1] == 1 else c for c in cols]
        if n <= CALL_BLOCK:
            out = mapped(f, n)(*cols)
            out = out if isinstance(out, (list, tuple)) else [out]
            return {name: dense(o) for name, o in zip(f.name_out(), out)}
        fm = mapped(f, CALL_BLOCK)
        parts = []
        for b0 in range(0, n, CALL_BLOCK):
            blk = [c[:, b0:b0 + CALL_BLOCK] for c in cols]
            w = blk[0].shape[1]
            if w < CALL_BLOCK:                                   # the last block, padded with its last column
                blk = [np.concatenate([c, np.repeat(c[:, -1:], CALL_BLOCK - w, axis=1)], axis=1) for c in blk]
            out = fm(*blk)
            out = [dense(o) for o in (out if isinstance(out, (list, tuple)) else [out])]
            parts.append([o[:, :w * (o.shape[1] // CALL_BLOCK)] for o in out])
        return {name: np.concatenate([pt[i] for pt in parts], axis=1) for i, name in enumerate(f.name_out())}


CALL_BLOCK = 1024


def blocks3(arr) -> np.ndarray:
    """A mapped (1, 3 n) Jacobian row as (n, 3)."""
    return np.asarray(arr).reshape(-1, 3)


def dense(x) -> np.ndarray:
    """A CasADi numeric result as a numpy array (never a numpy function on a casadi value)."""
    return x.full() if hasattr(x, "full") else np.asarray(x, dtype=float)


@lru_cache(maxsize=512)
def mapped(f: ca.Function, n: int) -> ca.Function:
    """f.map(n), memoised (least recently used first out; a Function hashes by identity, and the cache
    holds it, so its key cannot be taken by another Function while the entry lives)."""
    return f.map(n)


@lru_cache(maxsize=1)
def fitted_flank_functions():
    """CasADi Functions of theta on each piece of the fitted flank (spline.fitted_theta_piece), with
    their Jacobians in c = (K1x, K1y, R1, K2x, K2y, R2) and in R; `side` picks the common tangent."""
    xp = casadi_ns()
    c = ca.SX.sym("c", 6)
    sign, side, R = ca.SX.sym("sign"), ca.SX.sym("side"), ca.SX.sym("R")
    out = {}
    for name in ("concave", "line", "convex"):
        th = fitted_theta_piece(name, [c[i] for i in range(6)], sign, side, R, xp)
        out[name] = _jac_function(f"theta_{name}", [c, sign, side, R], ["c", "sign", "side", "R"], [th], ["theta"],
                                  ["c", "R"])
    return out


@lru_cache(maxsize=1)
def circle_fit_functions():
    """Per-point Hessian blocks of the geometric circle fit S = sum (|P - K| - R)^2, c = (Kx, Ky, R)."""
    c, P = ca.SX.sym("c", 3), ca.SX.sym("P", 2)
    r = ca.sqrt((P[0] - c[0]) ** 2 + (P[1] - c[1]) ** 2) - c[2]
    g = ca.gradient(r * r, c)
    return ca.Function("fit_point", [c, P], [ca.jacobian(g, c), ca.jacobian(g, P)], ["c", "P"], ["Hcc", "HcP"])
