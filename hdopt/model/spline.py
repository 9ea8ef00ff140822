"""Circular spline right flank, in S2: the conjugate profile and the fitted double circular arc (MODEL.md §6).

Both are handed to the backlash as a `FlankTable`: the flank as theta(R) (theta clockwise from +y2),
radii ascending, single-valued.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np
from scipy.spatial import cKDTree

from ..errors import InvalidDesign
from ..numerics.circles import fit_circle
from .contact import Contacts
from .profile import first_crossing, math_ns


@dataclass(frozen=True)
class FlankTable:
    """A CS right flank as theta(R) on ascending radii (S2, rad)."""

    R: np.ndarray
    theta: np.ndarray

    @staticmethod
    def order(R) -> np.ndarray:
        """Indices of the points that make the table: sorted by radius, the first of equal radii."""
        order = np.argsort(R, kind="stable")
        return order[np.r_[True, np.diff(R[order]) > 0.0][: len(order)]]

    @classmethod
    def from_points(cls, x, y) -> "FlankTable":
        R, th = np.hypot(x, y), np.arctan2(x, y)
        idx = cls.order(R)
        return cls(R[idx], th[idx])

    @property
    def span(self) -> tuple[float, float]:
        return float(self.R[0]), float(self.R[-1])

    def theta_at(self, R):
        return np.interp(R, self.R, self.theta)


PHI_JUMP = math.radians(1.0)     # without curve ids: primary points further apart in pose are not joined
HIDE_TOL = 1e-6                  # mm: a point this far behind another piece at its radius is hidden


def fitted_piece_constants(piece: str, c, sign, side, xp=np):
    """(A, S, P, Q, W) of one piece of the fitted flank, c = (K1x, K1y, R1, K2x, K2y, R2), any namespace:
    at radius R the piece is at theta = A + S arccos((P R^2 + Q) / (W R)) (`piece_theta`).

    The concave arc is the circle (K1, R1), the convex arc (K2, R2), joined by their common tangent at
    xi0 = angle(K2 - K1) + side * arccos((R1 + R2) / |K2 - K1|). A circle (K, r) meets |q| = R at
    theta_K +- arccos((R^2 + |K|^2 - r^2) / (2 R |K|)) (law of cosines), the line at distance d from O2
    at theta_foot +- arccos(|d| / R); `sign` (S) picks the intersection that is the flank.
    """
    K1x, K1y, R1, K2x, K2y, R2 = c
    if piece in ("concave", "convex"):
        kx, ky, r = (K1x, K1y, R1) if piece == "concave" else (K2x, K2y, R2)
        k2 = kx * kx + ky * ky
        return xp.arctan2(kx, ky), sign, 1.0, k2 - r * r, 2.0 * xp.sqrt(k2)
    Dx, Dy = K2x - K1x, K2y - K1y
    xi0 = xp.arctan2(Dy, Dx) + side * xp.arccos((R1 + R2) / xp.sqrt(Dx * Dx + Dy * Dy))
    nx, ny = xp.cos(xi0), xp.sin(xi0)                    # the line's normal; P1 = K1 + R1 n
    d = (K1x + R1 * nx) * nx + (K1y + R1 * ny) * ny     # signed distance of the line from O2 along n
    return xp.arctan2(d * nx, d * ny), sign, 0.0, xp.abs(d), 1.0


def piece_theta(k, R, xp=np):
    """theta = A + S arccos((P R^2 + Q) / (W R)) of the piece constants k = (A, S, P, Q, W)."""
    A, S, P, Q, W = k
    return A + S * xp.arccos((P * R * R + Q) / (W * R))


def fitted_theta_piece(piece: str, c, sign, side, R, xp=np):
    """theta at radius R on one piece of the fitted flank (`fitted_piece_constants`), any namespace."""
    return piece_theta(fitted_piece_constants(piece, c, sign, side, xp), R, xp)


@dataclass(frozen=True)
class FittedTable(FlankTable):
    """The fitted flank: R, theta sampled densely (for figures and checks), theta(R) in closed form."""

    c: tuple[float, ...] = ()
    side: float = 1.0
    r_tangent: tuple[float, float] = (0.0, 0.0)     # radii of the tangent points on the concave, convex arc
    signs: tuple[float, float, float] = (1.0, 1.0, 1.0)   # the intersection of each piece (concave, line, convex)
    constants: np.ndarray | None = None   # (3, 5) `fitted_piece_constants` of the pieces, in that order

    @classmethod
    def build(cls, R, theta, c, side, P1, P2) -> "FittedTable":
        """The table with each piece's intersection sign chosen so that the piece passes its tangent point."""
        signs = []
        for piece, P in zip(PIECES, (P1, P1, P2)):
            r, th = math.hypot(*P), math.atan2(P[0], P[1])
            errs = [abs(fitted_theta_piece(piece, c, s, side, r) - th) for s in (1.0, -1.0)]
            signs.append(1.0 if errs[0] <= errs[1] else -1.0)
        K = np.array([[float(v) for v in fitted_piece_constants(name, c, signs[k], side, math_ns)]
                      for k, name in enumerate(PIECES)])
        return cls(R, theta, tuple(c), side, (math.hypot(*P1), math.hypot(*P2)), tuple(signs), K)

    def piece_of(self, R):
        R = np.asarray(R, dtype=float)
        return np.where(R >= self.r_tangent[0], 0, np.where(R >= self.r_tangent[1], 1, 2))

    def theta_at(self, R):
        R = np.asarray(R, dtype=float)
        return pieces_theta(self.constants, self.r_tangent, R)


PIECES = ("concave", "line", "convex")


def pieces_theta(K, r_tangent, R):
    """theta of the fitted flank at radii R: the concave arc above r_tangent[0], the convex arc below
    r_tangent[1], the line between. K: the pieces' constants (3, 5), or per row of R (rows, 3, 5) with
    r_tangent (rows, 2) (one design a row: R (rows, m))."""
    K, rt = np.asarray(K, dtype=float), np.asarray(r_tangent, dtype=float)
    if K.ndim == 3 and np.ndim(R) == 2:
        K, rt = K[:, None], rt[:, None]
    hi, lo = R >= rt[..., 0], R >= rt[..., 1]
    A, S, P, Q, W = (np.where(hi, K[..., 0, i], np.where(lo, K[..., 1, i], K[..., 2, i])) for i in range(5))
    with np.errstate(invalid="ignore"):
        return piece_theta((A, S, P, Q, W), R)


@dataclass(frozen=True)
class ConjugateCS:
    """The curve of the primary contacts, one point per u (ordered by u), undercut parts removed.

    The primary branch may jump from one contact curve to another (a new, earlier contact appears):
    consecutive points are joined only when they are neighbours on the flank and on one contact curve
    (Contacts.curve; without it, when they are within 1 deg of pose), so the profile is a set of pieces. Where the curve folds back in radius (R not monotone along u) it
    undercuts itself; at each radius the point of larger theta (less CS material) is kept.
    """

    x2: np.ndarray
    y2: np.ndarray
    u: np.ndarray
    phi: np.ndarray
    segment: np.ndarray
    joined: np.ndarray        # joined[i]: point i and i+1 are on one piece
    undercut: bool
    table: FlankTable

    @classmethod
    def from_contacts(cls, c: Contacts, flank_u: np.ndarray | None = None) -> "ConjugateCS":
        m = c.branch == 1
        x, y, u, phi, seg = c.x2[m], c.y2[m], c.u[m], c.phi[m], c.segment[m]
        R, th = np.hypot(x, y), np.arctan2(x, y)
        grid = np.unique(c.u) if flank_u is None else np.asarray(flank_u)
        pos = np.searchsorted(grid, u)
        same = np.diff(c.curve[m]) == 0 if c.curve is not None else np.abs(np.diff(phi)) <= PHI_JUMP
        joined = (np.diff(pos) == 1) & same
        undercut = bool(len(R) > 1 and np.any(np.diff(R) > 1e-12 * R[0]))
        keep = np.ones(len(R), dtype=bool)
        if undercut:
            env = _upper_envelope(R, th, joined)
            keep = th >= env - HIDE_TOL / R
        idx = np.nonzero(keep)[0]
        joined_kept = joined[idx[:-1]] & (np.diff(idx) == 1) if len(idx) > 1 else np.zeros(0, bool)
        table = FlankTable.from_points(x[keep], y[keep])
        return cls(x[keep], y[keep], u[keep], phi[keep], seg[keep], joined_kept, undercut, table)

    def distance(self, x, y):
        """Unsigned distance of S2 points to the curve (its pieces as polylines, isolated points as points)."""
        P = np.c_[x, y]
        V = np.c_[self.x2, self.y2]
        cuts = np.nonzero(~self.joined)[0] + 1
        best = np.full(len(P), np.inf)
        for piece in np.split(np.arange(len(V)), cuts):
            if len(piece):
                best = np.minimum(best, _dist_to_polyline(P, V[piece]))
        return best


def _upper_envelope(R, th, joined):
    """At each point's radius, the largest theta of the curve over its points and joined edges."""
    env = th.copy()
    for i in np.nonzero(joined)[0]:
        r0, r1 = sorted((R[i], R[i + 1]))
        if r1 == r0:
            continue
        inside = (R >= r0) & (R <= r1)
        w = (R[inside] - R[i]) / (R[i + 1] - R[i])
        env[inside] = np.maximum(env[inside], th[i] + w * (th[i + 1] - th[i]))
    # an isolated point, or a piece's end, hides what lies behind it at the same radius only
    return env


def _dist_to_polyline(P, V):
    if len(V) == 1:
        return np.hypot(*(P - V[0]).T)
    _, idx = cKDTree(V).query(P)
    best = np.full(len(P), np.inf)
    for off in (-1, 0):
        i0 = np.clip(idx + off, 0, len(V) - 2)
        a, ab = V[i0], V[i0 + 1] - V[i0]
        t = np.clip(np.einsum("ij,ij->i", P - a, ab) / np.maximum(np.einsum("ij,ij->i", ab, ab), 1e-300), 0, 1)
        best = np.minimum(best, np.hypot(*(P - a - t[:, None] * ab).T))
    return best


# ----------------------------------------------------------------------------------- fitted profile
@dataclass(frozen=True)
class FittedCS:
    """Two least-squares circles joined by their common tangent, spanning the band (S2, mm)."""

    concave_centre: tuple[float, float]     # CS concave arc: generated by the FS convex arc
    concave_radius: float
    convex_centre: tuple[float, float]      # CS convex arc: generated by the FS concave arc
    convex_radius: float
    tangent_points: tuple[tuple[float, float], tuple[float, float]]   # on the concave, on the convex arc
    xi: tuple[float, float, float]          # tangent angle, end angle of the concave arc, of the convex arc
    max_dev: float
    rms_dev: float
    max_dev_signed: tuple[float, float]
    table: FlankTable
    n_fit: tuple[int, int]

    @property
    def circles(self) -> tuple[float, ...]:
        """(K1x, K1y, R1, K2x, K2y, R2): the concave arc's circle, the convex arc's (as `Design.given_cs`)."""
        return (*self.concave_centre, self.concave_radius, *self.convex_centre, self.convex_radius)

    def polyline(self, n_arc: int = 400):
        """Dense points of the flank from the CS root (band top) to the CS tip (band bottom)."""
        xi0, xi_top, xi_bot = self.xi
        a = np.linspace(xi_top, xi0, n_arc)
        K1, K2 = self.concave_centre, self.convex_centre
        x1 = K1[0] + self.concave_radius * np.cos(a)
        y1 = K1[1] + self.concave_radius * np.sin(a)
        b = np.linspace(xi0, xi_bot, n_arc)
        x2 = K2[0] - self.convex_radius * np.cos(b)
        y2 = K2[1] - self.convex_radius * np.sin(b)
        return np.r_[x1, x2], np.r_[y1, y2]

    def distance(self, x, y, signed: bool = False):
        """Distance of S2 points to the fitted flank (arcs, tangent segment); signed: + into the CS material."""
        P = np.c_[x, y]
        xi0, xi_top, xi_bot = self.xi
        d_cc = _dist_to_arc(P, self.concave_centre, self.concave_radius, +1.0, xi0, xi_top)
        d_cv = _dist_to_arc(P, self.convex_centre, self.convex_radius, -1.0, xi0, xi_bot)
        (ax, ay), (bx, by) = self.tangent_points
        ab = np.array([bx - ax, by - ay])
        t = np.clip(((P - (ax, ay)) @ ab) / (ab @ ab), 0.0, 1.0)
        d_ln = np.hypot(*(P - (ax, ay) - t[:, None] * ab).T)
        d = np.minimum(np.minimum(d_cc, d_cv), d_ln)
        if not signed:
            return d
        th_p = np.arctan2(x, y)
        side = np.sign(th_p - self.table.theta_at(np.hypot(x, y)))
        return side * d


def _dist_to_arc(P, centre, radius, sign, xi_a, xi_b):
    """Distance to the arc centre + sign*radius*e(xi), xi between xi_a and xi_b."""
    lo, hi = min(xi_a, xi_b), max(xi_a, xi_b)
    v = (P - centre) * sign
    ang = np.arctan2(v[:, 1], v[:, 0])
    ang = lo + np.mod(ang - lo, 2 * np.pi)
    on = ang <= hi
    d_on = np.abs(np.hypot(v[:, 0], v[:, 1]) - radius)
    ends = [np.asarray(centre) + sign * radius * np.array([math.cos(a), math.sin(a)]) for a in (lo, hi)]
    d_end = np.minimum(np.hypot(*(P - ends[0]).T), np.hypot(*(P - ends[1]).T))
    return np.where(on, d_on, d_end)


def fit_cs(cs: ConjugateCS, band: tuple[float, float], min_points: int = 5) -> FittedCS:
    """The fitted double circular arc; raises InvalidDesign (rule fitted_*) where it does not exist."""
    g1 = cs.segment == 0          # FS convex arc -> CS concave arc
    g2 = cs.segment == 2          # FS concave arc -> CS convex arc
    n1, n2 = int(g1.sum()), int(g2.sum())
    check_fit_points(n1, n2, min_points)
    K1, R1 = fit_circle(cs.x2[g1], cs.y2[g1])
    K2, R2 = fit_circle(cs.x2[g2], cs.y2[g2])
    return fitted_from_circles(cs, band, K1, R1, K2, R2, (n1, n2))


def check_fit_points(n1: int, n2: int, min_points: int = 5) -> None:
    """InvalidDesign (fitted_too_few_points) unless both arcs have min_points conjugate points to fit."""
    if n1 < min_points or n2 < min_points:
        raise InvalidDesign("fitted_too_few_points",
                            f"{n1} and {n2} conjugate points on the two arcs; the fit needs {min_points} each")


def offset_circles(c, offset):
    """The circles c = (K1x, K1y, R1, K2x, K2y, R2) of a double-arc CS flank offset by `offset` (mm) along its
    normal, + removing CS material (MODEL.md §10): the concave arc's centre lies in the tooth space, the
    convex arc's in the CS tooth, so R1 grows and R2 shrinks; the common tangent keeps its direction
    (R1 + R2 is unchanged) and moves parallel. Any namespace."""
    K1x, K1y, R1, K2x, K2y, R2 = c
    return K1x, K1y, R1 + offset, K2x, K2y, R2 - offset


def fitted_from_circles(cs: ConjugateCS | None, band: tuple[float, float], K1, R1, K2, R2, n_fit,
                        offset: float = 0.0, name: str = "fitted") -> FittedCS:
    """The flank of the two circles, offset by `offset` (mm, `offset_circles`): the rest of `fit_cs`, or a
    given CS; cs None: without the deviations from the conjugate CS (NaN). Where the circles make no flank
    in the band, InvalidDesign with a rule of the CS's name ("fitted" or "given": {name}_circles_overlap,
    {name}_not_monotonic, {name}_radius_not_positive)."""
    n1, n2 = n_fit
    if offset:
        _, _, R1, _, _, R2 = offset_circles((0.0, 0.0, R1, 0.0, 0.0, R2), offset)
        if not (R1 > 0.0 and R2 > 0.0):
            raise InvalidDesign(f"{name}_radius_not_positive", f"the CS flank offset {offset * 1e3:.6g} um leaves "
                                f"an arc radius <= 0 ({R1:.6g}, {R2:.6g} mm)")
    D = (K2[0] - K1[0], K2[1] - K1[1])
    dist = math.hypot(*D)
    if dist <= R1 + R2:
        raise InvalidDesign(f"{name}_circles_overlap", f"the two {name} circles overlap: no common tangent")
    alpha = math.acos((R1 + R2) / dist)
    base = math.atan2(D[1], D[0])
    best = None
    for side in (1.0, -1.0):
        xi0 = base + side * alpha
        e = (math.cos(xi0), math.sin(xi0))
        P1 = (K1[0] + R1 * e[0], K1[1] + R1 * e[1])
        P2 = (K2[0] - R2 * e[0], K2[1] - R2 * e[1])
        if math.hypot(*P1) > math.hypot(*P2):          # concave (root side) above the convex (tip side)
            best = (side, xi0, P1, P2)
    if best is None:
        raise InvalidDesign(f"{name}_not_monotonic", "no common tangent keeps the flank monotonic in radius")
    side, xi0, P1, P2 = best
    r_bot, r_top = band
    if not (r_bot < math.hypot(*P2) and math.hypot(*P1) < r_top):
        raise InvalidDesign(f"{name}_not_monotonic", "the common tangent leaves the radial band")
    xi_top = first_crossing(K1, R1, +1.0, r_top, xi0)
    xi_bot = first_crossing(K2, R2, -1.0, r_bot, xi0)
    if xi_top is None or xi_bot is None or xi_top - xi0 >= math.pi or xi_bot - xi0 >= math.pi:
        raise InvalidDesign(f"{name}_not_monotonic", f"a {name} arc does not reach the edge of the band")
    proto = FittedCS(K1, R1, K2, R2, (P1, P2), (xi0, xi_top, xi_bot), 0.0, 0.0, (0.0, 0.0),
                     FlankTable(np.zeros(2), np.zeros(2)), (n1, n2))
    x, y = proto.polyline()
    R = np.hypot(x, y)
    if not np.all(np.diff(R) < 0.0):
        raise InvalidDesign(f"{name}_not_monotonic", f"the {name} flank is not monotonic in radius")
    table = FittedTable.build(R[::-1], np.arctan2(x, y)[::-1], (*K1, R1, *K2, R2), side, P1, P2)
    proto = FittedCS(K1, R1, K2, R2, (P1, P2), (xi0, xi_top, xi_bot), 0.0, 0.0, (0.0, 0.0), table, (n1, n2))
    if cs is None:
        return replace(proto, max_dev=math.nan, rms_dev=math.nan, max_dev_signed=(math.nan, math.nan))
    dev = proto.distance(cs.x2, cs.y2, signed=True)
    return FittedCS(K1, R1, K2, R2, (P1, P2), (xi0, xi_top, xi_bot), float(np.abs(dev).max()),
                    float(np.sqrt(np.mean(dev ** 2))), (float(dev.min()), float(dev.max())), table, (n1, n2))


def given_flank(design, cs: ConjugateCS | None = None) -> FittedCS:
    """The design's given CS (`Design.given_cs`: K1x, K1y, R1, K2x, K2y, R2) as a flank in its band, offset by
    its cs_offset (`fitted_from_circles`, rules given_*); cs: with its deviations from that conjugate CS."""
    c = design.given_cs
    return fitted_from_circles(cs, design.band, c[0:2], c[2], c[3:5], c[5], (0, 0), design.cs_offset, "given")
