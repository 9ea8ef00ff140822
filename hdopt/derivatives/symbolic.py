"""CasADi graphs of the model's closed forms, built from the same functions the numpy path runs.

For one gear set, `SymbolicModel` holds CasADi Functions of the design parameters
p = (rho_a [mm], rho_f [mm], gamma [rad], *extra) - extra: any other continuous fields of the Design
(`TOOTH_FIELDS` + `EXTRA_FIELDS`: the module, w0, the heights, ...), each then a symbol of the graphs -
and of the pose or flank position, with their exact Jacobians. Branch selectors (whole turns of the
crossing angles, the arcs' middle angles) are inputs: they come from the numeric solution and only pick
which root a formula stands for. So is the wave generator's free constant w (the ellipse's minor axis,
the cosine's e: `NeutralCurve.free`, what the numeric model solves for), with its derivative dw/dp by
the implicit function theorem on the curve's inextensibility (`free_grads`); `contact_at` and
`point_at` give derivatives in p with w's motion included.
"""
from __future__ import annotations

import dataclasses
from functools import lru_cache

import casadi as ca
import numpy as np

from ..model.contact import segment_contact
from ..model.design import Design
from ..model.profile import segment_point, tooth_formulas
from ..model.spline import fitted_theta_piece
from ..model.strength import root_strength
from ..model.wave import Kinematics, build_wave, to_s2, wave_formulas
from .backend import casadi_ns

TOOTH_FIELDS = ("rho_a", "rho_f", "gamma")
# the Design's other continuous fields, any of which may be a parameter of the derivatives
EXTRA_FIELDS = ("m", "w0", "ha", "hf", "ks", "tb", "tc", "rim", "ha_c", "hf_c", "fs_offset", "cs_offset",
                "w0_scale", "fs_shift")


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
    """CasADi Functions of one gear set (its fields in `extra` symbols too); evaluate them on many points
    at once with `call`."""

    def __init__(self, design: Design, extra: tuple[str, ...] = ()):
        unknown = [f for f in extra if f not in EXTRA_FIELDS]
        if unknown:
            raise ValueError(f"no derivatives in {unknown}: the parameters are {TOOTH_FIELDS + EXTRA_FIELDS}")
        self.design, self.extra = design, tuple(extra)
        self.fields = TOOTH_FIELDS + self.extra
        self.n = len(self.fields)
        xp = casadi_ns()
        wave = build_wave(design)
        p = ca.SX.sym("p", self.n)
        w = ca.SX.sym("w")
        turns = ca.SX.sym("turns", 2)
        phi1, u, mid = ca.SX.sym("phi1"), ca.SX.sym("u"), ca.SX.sym("mid")
        pose = ca.SX.sym("pose", 3)                  # rho, g, beta of the pose
        ds = dataclasses.replace(design, **{f: p[3 + i] for i, f in enumerate(self.extra)})
        swave = wave_formulas(ds, w, xp)
        t = tooth_formulas(ds, p[0], p[1], p[2], (turns[0], turns[1]), xp)
        kin = swave.kinematics(phi1, xp)
        self.lengths = _jac_function("lengths", [p, turns], ["p", "turns"],
                                     [ca.vertcat(t.l1, t.l2, t.l3)], ["l"], ["p"])
        self.root = _jac_function("root", [p, turns], ["p", "turns"], [root_strength(t, ds.m, xp).index],
                                  ["index"], ["p"])
        # w moves only with the gear set: without it, no derivative in w (its quadrature costs)
        wrt = ["p", "w", "phi1"] if self.extra else ["p", "phi1"]
        self.contact, self.contact_u, self.point = [], [], []
        rates = swave.kinematics(phi1, xp, pose=False)          # u needs the rates only, not the pose
        for seg in range(3):
            cu, cx, cy = segment_contact(seg, t, kin, mid, xp)
            X, Y = to_s2(kin, cx, cy, xp)
            names = ["p", "w", "turns", "phi1", "mid"]
            self.contact.append(_jac_function(f"contact{seg}", [p, w, turns, phi1, mid], names,
                                              [cu, ca.sqrt(X * X + Y * Y)], ["u", "R"], wrt))
            self.contact_u.append(_jac_function(f"contact_u{seg}", [p, w, turns, phi1, mid], names,
                                                [segment_contact(seg, t, rates, mid, xp)[0]], ["u"], wrt))
            # a flank point in S2 depends on the pose through rho, g and beta only: those are inputs (from
            # the numeric wave, `point_at`), so that the graph does without the arc-length quadrature
            x1, y1, _, _ = segment_point(seg, t, u, xp)
            X, Y = to_s2(Kinematics(pose[0], None, pose[1], pose[2], None, None, None), x1, y1, xp)
            outs = {"R": ca.sqrt(X * X + Y * Y), "theta": ca.atan2(X, Y), "x": X, "y": Y}
            self.point.append({which: _jac_function(f"point{seg}_{''.join(which)}", [p, turns, u, pose],
                                                    ["p", "turns", "u", "pose"], [outs[k] for k in which],
                                                    list(which), ["p", "u", "pose"])
                               for which in POINT_OUTPUTS})
        # the pose (rho, g, beta) and phi at a fixed phi1 as the gear set moves; the band and r_c; the
        # inextensibility whose root is w
        self.pose = _jac_function("pose", [p, w, phi1], ["p", "w", "phi1"],
                                  [ca.vertcat(kin.rho, kin.g, kin.beta), swave.phi_of_phi1_xp(phi1, xp)],
                                  ["pose", "phi"], ["p", "w"])
        lo, hi = ds.band
        self.gear = _jac_function("gear", [p], ["p"], [ca.vertcat(ds.r_c, lo, hi)], ["gear"], ["p"])
        self.inextensible = (_jac_function("inextensible", [p, w], ["p", "w"], [swave.perimeter_excess(xp)],
                                           ["excess"], ["p", "w"]) if swave.free else None)
        self.wave = wave
        self.w = float(getattr(wave, wave.free)) if wave.free else 0.0

    def params(self, designs) -> np.ndarray:
        """(n, len(fields)): the parameters p of designs."""
        return np.array([[getattr(d, f) for f in self.fields] for d in designs], dtype=float).reshape(-1, self.n)

    def free_grads(self, p, w) -> np.ndarray:
        """dw/dp (N, n) at parameters p (N, n) and free constants w (N,): the implicit function theorem on
        the curve's inextensibility, perimeter_excess(p, w) = 0. Zero where nothing but the tooth moves."""
        p = np.atleast_2d(p)
        if self.inextensible is None or not self.extra:
            return np.zeros(p.shape)
        out = self.call(self.inextensible, p.T, np.atleast_1d(w)[None, :])
        return -blocks(out["dexcess_dp"], self.n)[:, 0] / np.ravel(out["dexcess_dw"])[:, None]

    def contact_at(self, seg: int, p, turns, phi1, mid, w=None, dw=None, radius: bool = True) -> dict:
        """u and (with radius) R of segment seg's contact at poses phi1 (N,) of parameters p, turns (one
        column, or one per pose: (n, N), (2, N)) with du_dp, dR_dp (N, n) (w moving by dw (N, n), if
        given and the gear set has parameters) and du_dphi1, dR_dphi1 (N,)."""
        phi1 = np.ravel(np.asarray(phi1, dtype=float))
        w = self.w if w is None else w
        f = (self.contact if radius else self.contact_u)[seg]
        r = self.call(f, p, np.atleast_2d(w), turns, phi1[None, :], np.atleast_2d(mid))
        out = {}
        for k in ("u", "R") if radius else ("u",):
            out[k], out[f"d{k}_dphi1"] = np.ravel(r[k]), np.ravel(r[f"d{k}_dphi1"])
            d = blocks(r[f"d{k}_dp"], self.n)[:, 0]
            out[f"d{k}_dp"] = d if dw is None or not self.extra else d + np.ravel(r[f"d{k}_dw"])[:, None] * dw
        return out

    def pose_grads(self, p, phi1, w=None, dw=None) -> tuple[np.ndarray, np.ndarray]:
        """d(rho, g, beta)/dp (N, 3, n) and dphi/dp (N, n) at fixed poses phi1 (N,), w moving by dw (N, n)."""
        phi1 = np.ravel(np.asarray(phi1, dtype=float))
        w = self.w if w is None else w
        r = self.call(self.pose, p, np.atleast_2d(w), phi1[None, :])
        dpose = blocks(r["dpose_dp"], self.n)
        dphi = blocks(r["dphi_dp"], self.n)[:, 0]
        if dw is not None:
            dpose = dpose + blocks(r["dpose_dw"], 1)[:, :, 0][:, :, None] * dw[:, None, :]
            dphi = dphi + np.ravel(r["dphi_dw"])[:, None] * dw
        return dpose, dphi

    def point_at(self, seg: int, p, turns, u, phi1, kin=None, dpose=None, which=("R", "theta")) -> dict:
        """`point[seg][which]` (`POINT_OUTPUTS`: R and theta, or x and y) at flank positions u and poses phi1
        (any of them one per column), with the pose derivatives d*_dphi1 by the chain rule through
        (rho, g, beta)' = (rho', g', beta'). kin: the kinematics at phi1 (default: this gear set's wave);
        dpose (N, 3, n): the pose's motion with p at fixed phi1 (`pose_grads`), added to d*_dp (N, n)."""
        phi1 = np.ravel(np.asarray(phi1, dtype=float))
        k = self.wave.kinematics(phi1) if kin is None else kin
        out = self.call(self.point[seg][which], p, turns, u,
                        np.vstack([np.ravel(k.rho), np.ravel(k.g), np.ravel(k.beta)]))
        rates = np.vstack([np.ravel(k.drho), np.ravel(k.dg), np.ravel(k.dbeta)])     # (3, N)
        for name in which:
            dpo = blocks(out[f"d{name}_dpose"], 3)[:, 0]                               # (N, 3)
            out[f"d{name}_dphi1"] = np.sum(dpo * rates.T, axis=1)[None, :]
            if dpose is not None:
                out[f"d{name}_dp"] = (blocks(out[f"d{name}_dp"], self.n)[:, 0]
                                      + np.einsum("ni,nij->nj", dpo, dpose)).reshape(1, -1)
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
POINT_OUTPUTS = (("R", "theta"), ("x", "y"))      # the point graphs' outputs: what the gap, the CS points read


def blocks(arr, width: int) -> np.ndarray:
    """Split a mapped Jacobian (rows, width * N), blocks side by side, into (N, rows, width)."""
    arr = np.asarray(arr)
    n = arr.shape[1] // width
    return arr.reshape(arr.shape[0], n, width).transpose(1, 0, 2)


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
