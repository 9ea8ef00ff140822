"""The tooth root strength index of the flexspline tooth (MODEL.md §7a): a ranking index, not a stress.

The concave arc CD is the root fillet; its outward normal turns from gamma at C to psi_d at D. The
critical section is at the fillet point T whose tangent makes 30 deg with the tooth axis (ISO 6336-3's
30-deg tangent): its normal at 30 deg, clipped to the arc (T = C where gamma > 30 deg, T = D where
psi_d < 30 deg). With the chord thickness s_F = 2 x1(T) and the load arm h_F = y1(A) - y1(T):
Lewis' form factor Y_F = 6 h_F m / s_F^2 and ISO's stress correction Y_S = (1.2 + 0.13 L) q_s^(1 /
(1.21 + 2.3 / L)), L = s_F / h_F, q_s = s_F / (2 rho_f); the index is Y_F Y_S. Written once for any
array namespace: numpy for the engine's values, CasADi for their derivatives (`derivatives.symbolic`).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from types import SimpleNamespace

import numpy as np

ROOT_TANGENT = math.radians(30.0)        # ISO 6336-3: the critical section's tangent to the tooth axis
ROOT_RULES = ("30deg", "D", "C")         # what placed T: the 30-deg point, the root end D, the fillet's start C


def root_strength(t, m, xp=np) -> SimpleNamespace:
    """The root strength of tooth t (fields O_a, rho_a, psi_a, O_f, rho_f, gamma, psi_d: `FlexsplineTooth`,
    `profile.tooth_formulas`, or arrays of them) with module m: psi (the normal's angle at T), T (x1, y1),
    s_F, h_F (mm), Y_F, Y_S and index = Y_F Y_S; kinks where T reaches C or D (the active end's derivative)."""
    psi = xp.minimum(xp.maximum(ROOT_TANGENT + 0.0 * t.gamma, t.gamma), t.psi_d)
    T = (t.O_f[0] - t.rho_f * xp.cos(psi), t.O_f[1] - t.rho_f * xp.sin(psi))
    s_F = 2.0 * T[0]
    h_F = t.O_a[1] + t.rho_a * xp.sin(t.psi_a) - T[1]
    L = s_F / h_F
    y_f = 6.0 * h_F * m / (s_F * s_F)
    y_s = (1.2 + 0.13 * L) * (s_F / (2.0 * t.rho_f)) ** (1.0 / (1.21 + 2.3 / L))
    return SimpleNamespace(psi=psi, T=T, s_F=s_F, h_F=h_F, Y_F=y_f, Y_S=y_s, index=y_f * y_s)


def root_index(t, m) -> np.ndarray:
    """The root stress index of the teeth t (numpy arrays of their fields) with modules m (NaN: s_F <= 0)."""
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.asarray(root_strength(t, m).index, dtype=float)


def root_rules(t) -> np.ndarray:
    """The index in ROOT_RULES of what placed T for teeth t (numpy arrays): 0 the 30-deg point, 1 D, 2 C."""
    gamma, psi_d = np.asarray(t.gamma, dtype=float), np.asarray(t.psi_d, dtype=float)
    return np.where(gamma > ROOT_TANGENT, 2, np.where(psi_d < ROOT_TANGENT, 1, 0))


@dataclass(frozen=True)
class RootStrength:
    """One tooth's root strength (MODEL.md §7a): the index Y_F Y_S, its parts, the critical point T in S1 (mm)
    and what placed it (ROOT_RULES)."""

    index: float
    s_F: float
    h_F: float
    Y_F: float
    Y_S: float
    T: tuple[float, float]
    rule: str

    def summary(self) -> dict:
        """summary.json's parts of `root_stress_index`."""
        return {"s_F_mm": self.s_F, "h_F_mm": self.h_F, "Y_F": self.Y_F, "Y_S": self.Y_S, "T": list(self.T),
                "rule": self.rule}


def root_strengths(t, m) -> list[RootStrength]:
    """`root_strength` of the teeth t (numpy arrays of their fields) with modules m, one RootStrength each (NaN
    parts where the critical section has no thickness: s_F <= 0)."""
    with np.errstate(invalid="ignore", divide="ignore"):
        r = root_strength(t, m)
    rules = root_rules(t)
    cols = [np.broadcast_to(np.asarray(v, dtype=float), rules.shape)
            for v in (r.index, r.s_F, r.h_F, r.Y_F, r.Y_S, r.T[0], r.T[1])]
    return [RootStrength(*(float(c[i]) for c in cols[:5]), (float(cols[5][i]), float(cols[6][i])), ROOT_RULES[k])
            for i, k in enumerate(rules.tolist())]
