"""The double-circular-arc flexspline tooth, right flank, in S1 (MODEL.md §3).

S1: origin on the neutral curve, +y1 along the tooth axis, gear centre at c0 = (0, -r_m). The flank is
parameterised by its arc length u from the tip point A (u = 0) through B (l1) and C (l2) to the root
point D (l3): convex arc AB (centre O_a), common tangent BC, concave arc CD (centre O_f).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace
from types import SimpleNamespace

import numpy as np

from ..errors import InvalidDesign
from .design import Design

SEGMENTS = ("convex", "tangent", "concave")
SHIFTED = ("P", "B", "C", "O_a", "O_f")        # the tooth's points in S1: what a rigid shift along y1 moves


def crossing_angle(dx, dy, radius, sign: float, target: float, xp=np):
    """The angle psi at which p(psi) = d + sign*radius*(cos psi, sin psi) enters |p| = target (mod 2 pi).

    |p|^2 = target^2 reads d.e(psi) = K with K = sign (target^2 - |d|^2 - radius^2) / (2 radius); from
    the side where d.e(psi) < K the crossing is where |d| cos(psi - delta) - K turns positive:
    psi = delta - arccos(K/|d|). Used by the flank construction, and with any array namespace.
    """
    dn = xp.sqrt(dx * dx + dy * dy)
    k = sign * (target * target - dn * dn - radius * radius) / (2.0 * radius)
    return xp.arctan2(dy, dx) - xp.arccos(k / dn)


def first_crossing(centre, radius: float, sign: float, target: float, psi0: float) -> float | None:
    """First psi > psi0 at which centre + sign*radius*(cos psi, sin psi) is at |p| = target.

    The caller starts on the inner side (d.e(psi0) < K, see crossing_angle); None where the circle
    never reaches that radius (`first_crossings` on one).
    """
    psi = float(first_crossings(float(centre[0]), float(centre[1]), radius, sign, target, psi0))
    return None if math.isnan(psi) else psi


def first_crossings(dx, dy, radius, sign: float, target, psi0) -> np.ndarray:
    """`first_crossing` of many circles at once (arrays of one shape): NaN where one never reaches target."""
    dn = np.hypot(dx, dy)
    k = sign * (target ** 2 - dn ** 2 - radius ** 2) / (2.0 * radius)
    with np.errstate(invalid="ignore", divide="ignore"):
        psi = crossing_angle(dx, dy, radius, sign, target)
    none = (dn == 0.0) | (np.abs(k) > dn) | (dx * np.cos(psi0) + dy * np.sin(psi0) >= k)
    return np.where(none, np.nan, psi0 + np.mod(psi - psi0, 2.0 * math.pi))


class _MathNS:
    """math as an array namespace, for scalar use of the shared formulas."""

    sin, cos, sqrt, arctan2, arccos, abs = math.sin, math.cos, math.sqrt, math.atan2, math.acos, abs


math_ns = _MathNS()


def tooth_formulas(d: Design, rho_a, rho_f, gamma, turns: tuple[int, int] | None, xp=np) -> SimpleNamespace:
    """MODEL.md §3 as formulas of (rho_a, rho_f, gamma): the right flank's construction in S1, offset by
    d.fs_offset along its normal (the returned rho_a, rho_f are the offset flank's radii) and moved rigidly by
    -d.fs_shift along y1 (MODEL.md §12: the angles and lengths are the unshifted tooth's).

    `turns` (whole turns added to the crossing angles of A and D) selects the crossings that the
    numeric construction found (None: stop before A and D); any namespace `xp` (numpy, math, CasADi)
    evaluates the same formulas.
    """
    r_m = d.r_m
    tau = d.ks * math.pi * d.m / (2.0 * d.r_f)
    sin, cos = (math.sin, math.cos) if isinstance(tau, float) else (xp.sin, xp.cos)   # the gear set's symbols too
    sg, cg = xp.sin(gamma), xp.cos(gamma)
    # a flank offset (MODEL.md §10) moves the whole flank along its normal n = (cos gamma, sin gamma): the
    # arcs keep their centres (the convex radius grows, the concave one shrinks), the tangent moves parallel
    off = d.fs_offset
    P = (d.r_f * sin(tau) + off * cg, d.r_f * cos(tau) - r_m + off * sg)
    rho_a, rho_f = rho_a + off, rho_f - off
    B = (P[0] - d.tb * d.m * sg, P[1] + d.tb * d.m * cg)
    C = (P[0] + d.tc * d.m * sg, P[1] - d.tc * d.m * cg)
    O_a = (B[0] - rho_a * cg, B[1] - rho_a * sg)
    O_f = (C[0] + rho_f * cg, C[1] + rho_f * sg)
    if turns is None:
        return SimpleNamespace(rho_a=rho_a, rho_f=rho_f, gamma=gamma, r_m=r_m,
                               **shifted_points(d.fs_shift, P=P, B=B, C=C, O_a=O_a, O_f=O_f))
    psi_a = crossing_angle(O_a[0], O_a[1] + r_m, rho_a, +1.0, d.r_tip, xp) + 2.0 * math.pi * turns[0]
    psi_d = crossing_angle(O_f[0], O_f[1] + r_m, rho_f, -1.0, d.r_root, xp) + 2.0 * math.pi * turns[1]
    l1 = rho_a * (psi_a - gamma)
    l2 = l1 + (d.tb + d.tc) * d.m
    l3 = l2 + rho_f * (psi_d - gamma)
    return SimpleNamespace(rho_a=rho_a, rho_f=rho_f, gamma=gamma, r_m=r_m, psi_a=psi_a, psi_d=psi_d, l1=l1, l2=l2,
                           l3=l3, **shifted_points(d.fs_shift, P=P, B=B, C=C, O_a=O_a, O_f=O_f))


def shifted_points(shift, **points) -> dict:
    """The tooth's points (x1, y1) moved rigidly by -shift along y1 (MODEL.md §12's taper: the whole tooth,
    tip and root circles with it, so its angles and lengths are the unshifted tooth's); unchanged, the very
    same tuples, where shift is the number 0."""
    if isinstance(shift, (int, float)) and shift == 0.0:
        return points
    return {name: (p[0], p[1] - shift) for name, p in points.items()}


# the tooth fields a segment's points (`segment_point`) and its contact (`contact.segment_contact`) read
SEGMENT_FIELDS = {0: ("O_a", "rho_a", "psi_a"), 1: ("gamma", "B", "l1"), 2: ("O_f", "rho_f", "l2", "gamma")}


def segment_point(seg: int, t, u, xp=np):
    """r1(u) and the outward unit normal on segment seg of the tooth t (any namespace): (x, y, nx, ny)."""
    if seg == 0:
        psi = t.psi_a - u / t.rho_a
        nx, ny = xp.cos(psi), xp.sin(psi)
        return t.O_a[0] + t.rho_a * nx, t.O_a[1] + t.rho_a * ny, nx, ny
    if seg == 2:
        psi = t.gamma + (u - t.l2) / t.rho_f
        nx, ny = xp.cos(psi), xp.sin(psi)
        return t.O_f[0] - t.rho_f * nx, t.O_f[1] - t.rho_f * ny, nx, ny
    s = u - t.l1
    sg, cg = xp.sin(t.gamma), xp.cos(t.gamma)
    return t.B[0] + s * sg, t.B[1] - s * cg, cg + 0.0 * s, sg + 0.0 * s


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
    turns: tuple[int, int]   # whole turns of the crossing angles of A and D (see tooth_formulas)

    @classmethod
    def from_design(cls, d: Design, check: bool = True) -> "FlexsplineTooth":
        """The tooth of design d (InvalidDesign where it does not exist); without check, the flank's shape
        is not checked (`flank_rules`: the caller checks many teeth at once)."""
        flat = replace(d, fs_shift=0.0) if d.fs_shift != 0.0 else d
        tooth = cls._from_centres(flat) if d.centres is not None else cls._from_parameters(flat)
        if d.fs_shift != 0.0:                  # MODEL.md §12: the whole tooth moved along -y1
            tooth = replace(tooth, **shifted_points(d.fs_shift, **{f: getattr(tooth, f) for f in SHIFTED}))
        if check and (err := flank_rules([tooth], [d])[0]) is not None:
            raise err
        return tooth

    @classmethod
    def _from_parameters(cls, d: Design) -> "FlexsplineTooth":
        for name, value in (("rho_a", d.rho_a), ("rho_f", d.rho_f)):
            if not value > 0.0:
                raise InvalidDesign("radius_not_positive", f"{name} = {value} mm must be > 0")
        if not abs(d.gamma) < math.pi / 2:
            raise InvalidDesign("gamma_out_of_range", f"gamma = {math.degrees(d.gamma):.6g} deg must be in (-90, 90)")
        g = d.gamma
        geo = tooth_formulas(d, d.rho_a, d.rho_f, g, None, xp=math_ns)
        rho_a, rho_f = geo.rho_a, geo.rho_f
        if not (rho_a > 0.0 and rho_f > 0.0):
            raise InvalidDesign("radius_not_positive", f"the flank offset {d.fs_offset * 1e3:.6g} um leaves an arc "
                                f"radius <= 0 (rho_a {rho_a:.6g} mm, rho_f {rho_f:.6g} mm)")
        B, C, O_a, O_f, r_m = geo.B, geo.C, geo.O_a, geo.O_f, geo.r_m
        if math.hypot(B[0], B[1] + r_m) >= d.r_tip:
            raise InvalidDesign("tangent_beyond_tip", "the common tangent reaches the tip circle (B outside it)")
        if math.hypot(C[0], C[1] + r_m) <= d.r_root:
            raise InvalidDesign("tangent_beyond_root", "the common tangent reaches the root circle (C inside it)")
        psi_a = first_crossing((O_a[0], O_a[1] + r_m), rho_a, +1.0, d.r_tip, g)
        if psi_a is None or psi_a - g >= math.pi:
            raise InvalidDesign("tip_not_reached", "the convex arc does not meet the tip circle (no point A)")
        psi_d = first_crossing((O_f[0], O_f[1] + r_m), rho_f, -1.0, d.r_root, g)
        if psi_d is None or psi_d - g >= math.pi:
            raise InvalidDesign("root_not_reached", "the concave arc does not meet the root circle (no point D)")
        geo = tooth_formulas(d, d.rho_a, d.rho_f, g, (0, 0), xp=math_ns)
        turns = (round((psi_a - geo.psi_a) / (2 * math.pi)), round((psi_d - geo.psi_d) / (2 * math.pi)))
        geo = tooth_formulas(d, d.rho_a, d.rho_f, g, turns, xp=math_ns)
        P, psi_a, psi_d, l1, l2, l3 = geo.P, geo.psi_a, geo.psi_d, geo.l1, geo.l2, geo.l3
        return cls(rho_a, rho_f, g, r_m, P, B, C, O_a, O_f, psi_a, psi_d, l1, l2, l3, turns)

    @classmethod
    def _from_centres(cls, d: Design) -> "FlexsplineTooth":
        """Liu et al. 2025 (MODEL.md §9): the arc centres are given and gamma follows; in S1 the pitch,
        tip and root are the lines y1 = ds + hf, ds + hf + ha and ds."""
        r1, c1, e1, r2, c2, e2, ha, hf, _, _ = d.centres
        for name, value in (("r1", r1), ("r2", r2)):
            if not value > 0.0:
                raise InvalidDesign("radius_not_positive", f"{name} = {value} mm must be > 0")
        r1, r2 = r1 + d.fs_offset, r2 - d.fs_offset          # a flank offset keeps the centres (MODEL.md §10)
        if not (r1 > 0.0 and r2 > 0.0):
            raise InvalidDesign("radius_not_positive", f"the flank offset {d.fs_offset * 1e3:.6g} um leaves an arc "
                                f"radius <= 0 (r1 {r1:.6g} mm, r2 {r2:.6g} mm)")
        ds = d.liu_ds
        O1 = (-c1, ds + hf - e1)
        O2 = (math.pi * d.m / 2.0 + c2, ds + hf + e2)
        dist = math.dist(O1, O2)
        if dist <= r1 + r2:
            raise InvalidDesign("arcs_overlap", f"the arc circles overlap (|O1O2| = {dist:.6g} <= r1 + r2)")
        gamma = math.acos((r1 + r2) / dist) + math.atan((O1[1] - O2[1]) / (O1[0] - O2[0]))
        if abs((ha + e1) / r1) >= 1.0:
            raise InvalidDesign("tip_not_reached", "the convex arc does not meet the tip line (|ha + e1| >= r1)")
        if abs((e2 + hf) / r2) >= 1.0:
            raise InvalidDesign("root_not_reached", "the concave arc does not meet the root line (|e2 + hf| >= r2)")
        alpha = math.asin((ha + e1) / r1)
        psi_d = math.asin((e2 + hf) / r2)
        if not alpha > gamma:
            raise InvalidDesign("tangent_beyond_tip", "the tangent point B lies above the tip line")
        if not psi_d > gamma:
            raise InvalidDesign("tangent_beyond_root", "the tangent point C lies below the root line")
        n = (math.cos(gamma), math.sin(gamma))
        B = (O1[0] + r1 * n[0], O1[1] + r1 * n[1])
        C = (O2[0] - r2 * n[0], O2[1] - r2 * n[1])
        l1 = r1 * (alpha - gamma)
        l2 = l1 + math.dist(B, C)
        l3 = l2 + r2 * (psi_d - gamma)
        return cls(r1, r2, gamma, d.r_m, (math.nan, math.nan), B, C, O1, O2, alpha, psi_d, l1, l2, l3, (0, 0))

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
        parts = [segment_point(k, self, u) for k in range(3)]
        return tuple(np.choose(seg, [p[i] for p in parts]) for i in range(4))

    def point(self, u):
        x, y, _, _ = self.point_normal(u)
        return x, y

    @property
    def A(self):
        return tuple(float(v) for v in self.point(0.0))

    @property
    def D(self):
        return tuple(float(v) for v in self.point(self.l3))


def by_segment(seg, fun, shape=()):
    """The values fun(s, k) of the elements k of each flank segment s (seg: each element's, 1-D), put together:
    one call of fun a segment that has elements; shape: a leading shape of each value (e.g. (2,))."""
    seg = np.asarray(seg)
    out = np.empty((*shape, len(seg)))
    for s in range(3):
        k = np.nonzero(seg == s)[0]
        if k.size:
            out[..., k] = fun(s, k)
    return out


FLANK_CHECK_POINTS = 401       # points along u at which a flank's shape is checked (u = 0: the tip point A)


def flank_rules(teeth: list[FlexsplineTooth], designs: list[Design]) -> list[InvalidDesign | None]:
    """Whether each tooth's right flank makes a tooth space (checked at FLANK_CHECK_POINTS points, all teeth
    at once): InvalidDesign where it does not - the tip land vanishes (A at x1 <= 0), the flank crosses
    the tooth axis, reaches beyond the space's axis (pi / z_f), or its radius does not fall steadily from
    tip to root -, else None."""
    out: list[InvalidDesign | None] = [None] * len(teeth)
    if not teeth:
        return out
    t = {f: np.array([getattr(k, f) for k in teeth]) for f in ("rho_a", "rho_f", "gamma", "psi_a", "l1", "l2", "l3",
                                                                 "r_m")}
    t.update({f: tuple(np.array([getattr(k, f)[i] for k in teeth]) for i in (0, 1)) for f in ("O_a", "O_f", "B")})
    u = np.linspace(0.0, t["l3"], FLANK_CHECK_POINTS, axis=-1)
    seg = np.where(u <= t["l1"][:, None], 0, np.where(u <= t["l2"][:, None], 1, 2))
    row = np.repeat(np.arange(len(teeth)), FLANK_CHECK_POINTS)

    def point(s, k):                      # segment s's points k (of the flat arrays), each tooth's own fields
        r = row[k]
        return segment_point(s, SimpleNamespace(**{f: tuple(c[r] for c in t[f]) if isinstance(t[f], tuple) else t[f][r]
                                                   for f in SEGMENT_FIELDS[s]}), u.ravel()[k])[:2]

    x, y = (v.reshape(u.shape) for v in by_segment(seg.ravel(), point, (2,)))
    r_m = t["r_m"][:, None]
    theta_max = np.arctan2(x, y + r_m).max(axis=1)
    crosses = np.any(x <= 0.0, axis=1)
    falls = np.all(np.diff(np.hypot(x, y + r_m), axis=1) < 0.0, axis=1)
    for i in np.nonzero(~(x[:, 0] > 0.0) | crosses | (theta_max >= math.pi / np.array([d.z_f for d in designs]))
                        | ~falls)[0]:
        z_f = designs[i].z_f
        if not x[i, 0] > 0.0:
            out[i] = InvalidDesign("tip_land_vanishes", f"the tip point A has x1 = {x[i, 0]:.6g} mm <= 0: "
                                   "the flanks meet before the tip circle")
        elif crosses[i]:
            out[i] = InvalidDesign("flanks_cross", "the right flank crosses the tooth axis")
        elif theta_max[i] >= math.pi / z_f:
            out[i] = InvalidDesign("space_closed", "the flank reaches beyond the tooth space's axis "
                                   f"({math.degrees(theta_max[i]):.4g} deg >= {180.0 / z_f:.4g} deg)")
        else:
            out[i] = InvalidDesign("flank_not_monotonic",
                                   "the flank's radius does not fall steadily from tip to root")
    return out
