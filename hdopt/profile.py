"""The double-circular-arc flexspline tooth, right flank, in S1 (MODEL.md §3).

S1: origin on the neutral curve, +y1 along the tooth axis, gear centre at c0 = (0, -r_m). The flank is
parameterised by its arc length u from the tip point A (u = 0) through B (l1) and C (l2) to the root
point D (l3): convex arc AB (centre O_a), common tangent BC, concave arc CD (centre O_f).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .design import Design
from .errors import InvalidDesign

SEGMENTS = ("convex", "tangent", "concave")


def first_crossing(centre, radius: float, sign: float, target: float, psi0: float) -> float | None:
    """First psi > psi0 at which p(psi) = centre + sign*radius*(cos psi, sin psi) is at |p| = target.

    With d = centre, |p|^2 = target^2 reads d.e(psi) = K; the caller starts on the side where
    d.e(psi0) < K, so the crossing is where d.e(psi) - K = |d| cos(psi - delta) - K turns positive:
    psi = delta - arccos(K/|d|) (mod 2 pi). None where the circle never reaches that radius.
    """
    dx, dy = float(centre[0]), float(centre[1])
    dn = math.hypot(dx, dy)
    k = sign * (target ** 2 - dn ** 2 - radius ** 2) / (2.0 * radius)
    if dn == 0.0 or abs(k) > dn or dx * math.cos(psi0) + dy * math.sin(psi0) >= k:
        return None
    psi = math.atan2(dy, dx) - math.acos(k / dn)
    return psi0 + (psi - psi0) % (2.0 * math.pi)


@dataclass(frozen=True)
class FlexsplineTooth:
    """Right flank geometry; build it with `FlexsplineTooth.from_design` (which checks validity)."""

    rho_a: float
    rho_f: float
    gamma: float
    r_m: float
    P: tuple[float, float]
    B: tuple[float, float]
    C: tuple[float, float]
    O_a: tuple[float, float]
    O_f: tuple[float, float]
    psi_a: float          # angle of A on the convex circle (psi runs from psi_a at A down to gamma at B)
    psi_d: float          # angle of D on the concave circle (psi runs from gamma at C up to psi_d at D)
    l1: float
    l2: float
    l3: float

    @classmethod
    def from_design(cls, d: Design) -> "FlexsplineTooth":
        for name, value in (("rho_a", d.rho_a), ("rho_f", d.rho_f)):
            if not value > 0.0:
                raise InvalidDesign("radius_not_positive", f"{name} = {value} mm must be > 0")
        if not abs(d.gamma) < math.pi / 2:
            raise InvalidDesign("gamma_out_of_range", f"gamma = {math.degrees(d.gamma):.6g} deg must be in (-90, 90)")
        r_m, g = d.r_m, d.gamma
        tau = d.ks * math.pi * d.m / (2.0 * d.r_f)
        P = (d.r_f * math.sin(tau), d.r_f * math.cos(tau) - r_m)
        t = (-math.sin(g), math.cos(g))
        n = (math.cos(g), math.sin(g))
        B = (P[0] + d.tb * d.m * t[0], P[1] + d.tb * d.m * t[1])
        C = (P[0] - d.tc * d.m * t[0], P[1] - d.tc * d.m * t[1])
        O_a = (B[0] - d.rho_a * n[0], B[1] - d.rho_a * n[1])
        O_f = (C[0] + d.rho_f * n[0], C[1] + d.rho_f * n[1])
        c0y = -r_m
        if math.hypot(B[0], B[1] - c0y) >= d.r_tip:
            raise InvalidDesign("tangent_beyond_tip", "the common tangent reaches the tip circle (B outside it)")
        if math.hypot(C[0], C[1] - c0y) <= d.r_root:
            raise InvalidDesign("tangent_beyond_root", "the common tangent reaches the root circle (C inside it)")
        psi_a = first_crossing((O_a[0], O_a[1] - c0y), d.rho_a, +1.0, d.r_tip, g)
        if psi_a is None or psi_a - g >= math.pi:
            raise InvalidDesign("tip_not_reached", "the convex arc does not meet the tip circle (no point A)")
        psi_d = first_crossing((O_f[0], O_f[1] - c0y), d.rho_f, -1.0, d.r_root, g)
        if psi_d is None or psi_d - g >= math.pi:
            raise InvalidDesign("root_not_reached", "the concave arc does not meet the root circle (no point D)")
        l1 = d.rho_a * (psi_a - g)
        l2 = l1 + (d.tb + d.tc) * d.m
        l3 = l2 + d.rho_f * (psi_d - g)
        tooth = cls(d.rho_a, d.rho_f, g, r_m, P, B, C, O_a, O_f, psi_a, psi_d, l1, l2, l3)
        tooth._check(d)
        return tooth

    def _check(self, d: Design) -> None:
        A, D = self.point(0.0), self.point(self.l3)
        if not A[0] > 0.0:
            raise InvalidDesign("tip_land_vanishes", f"the tip point A has x1 = {A[0]:.6g} mm <= 0: "
                                "the flanks meet before the tip circle")
        u = np.linspace(0.0, self.l3, 401)
        x, y = self.point(u)
        theta = np.arctan2(x, y + self.r_m)
        if np.any(x <= 0.0):
            raise InvalidDesign("flanks_cross", "the right flank crosses the tooth axis")
        if theta.max() >= math.pi / d.z_f:
            raise InvalidDesign("space_closed", "the flank reaches beyond the tooth space's axis "
                                f"({math.degrees(theta.max()):.4g} deg >= {180.0 / d.z_f:.4g} deg)")
        if not np.all(np.diff(np.hypot(x, y + self.r_m)) < 0.0):
            raise InvalidDesign("flank_not_monotonic", "the flank's radius does not fall steadily from tip to root")
        del D

    # -- evaluation ----------------------------------------------------------------------------------
    def segment_bounds(self) -> dict[str, tuple[float, float]]:
        return {"convex": (0.0, self.l1), "tangent": (self.l1, self.l2), "concave": (self.l2, self.l3)}

    def segment_index(self, u):
        """0 convex, 1 tangent, 2 concave (a junction belongs to the segment above it)."""
        u = np.asarray(u, dtype=float)
        return np.where(u <= self.l1, 0, np.where(u <= self.l2, 1, 2))

    def point_normal(self, u):
        """r1(u) and the outward unit normal n1(u) of the right flank: (x, y, nx, ny)."""
        u = np.asarray(u, dtype=float)
        seg = self.segment_index(u)
        g = self.gamma
        psi_cv = self.psi_a - u / self.rho_a
        psi_cc = g + (u - self.l2) / self.rho_f
        s = u - self.l1
        nx = np.choose(seg, [np.cos(psi_cv), np.full_like(u, math.cos(g)), np.cos(psi_cc)])
        ny = np.choose(seg, [np.sin(psi_cv), np.full_like(u, math.sin(g)), np.sin(psi_cc)])
        x = np.choose(seg, [self.O_a[0] + self.rho_a * nx, self.B[0] + s * math.sin(g), self.O_f[0] - self.rho_f * nx])
        y = np.choose(seg, [self.O_a[1] + self.rho_a * ny, self.B[1] - s * math.cos(g), self.O_f[1] - self.rho_f * ny])
        return x, y, nx, ny

    def point(self, u):
        x, y, _, _ = self.point_normal(u)
        return x, y

    @property
    def A(self):
        return tuple(float(v) for v in self.point(0.0))

    @property
    def D(self):
        return tuple(float(v) for v in self.point(self.l3))
