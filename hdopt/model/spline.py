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
from .contact import Contacts
from .profile import first_crossings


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

    def piece_of(self, R):
        R = np.asarray(R, dtype=float)
        return np.where(R >= self.r_tangent[0], 0, np.where(R >= self.r_tangent[1], 1, 2))

    def theta_at(self, R):
        R = np.asarray(R, dtype=float)
        return pieces_theta(self.constants, self.r_tangent, R)


PIECES = ("concave", "line", "convex")


def fitted_tables(R, theta, c, side, P1, P2):
    """The FittedTables of many fitted flanks at once: R, theta (n, m) their dense points from the band top
    down, c the circles (six (n,) arrays), side (n,), P1, P2 the tangent points ((n,), (n,)); each piece's
    intersection sign chosen so that the piece passes its tangent point. Returns table(i): the i-th."""
    signs, K = [], []
    with np.errstate(invalid="ignore", divide="ignore"):
        for piece, P in zip(PIECES, (P1, P1, P2)):
            r, th = np.hypot(*P), np.arctan2(P[0], P[1])
            errs = [np.abs(fitted_theta_piece(piece, c, s, side, r) - th) for s in (1.0, -1.0)]
            signs.append(np.where(errs[0] <= errs[1], 1.0, -1.0))
            K.append(np.broadcast_arrays(*fitted_piece_constants(piece, c, signs[-1], side)))
    K = np.moveaxis(np.array(K, dtype=float), -1, 0)              # (n, 3, 5)
    rt = np.c_[np.hypot(*P1), np.hypot(*P2)].tolist()
    sg = np.stack(signs, axis=1).tolist()
    cs, sides = np.stack(c, axis=1).tolist(), np.asarray(side, dtype=float).tolist()

    def table(i) -> FittedTable:
        return FittedTable(R[i, ::-1], theta[i, ::-1], tuple(cs[i]), sides[i], tuple(rt[i]), tuple(sg[i]), K[i])
    return table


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
        """The profile of one design's contacts c (`conjugate_profiles` of one); flank_u: its flank points
        (default: the contacts' u)."""
        m = c.branch == 1
        u = c.u[m]
        grid = np.unique(c.u) if flank_u is None else np.asarray(flank_u)
        same = np.diff(c.curve[m]) == 0 if c.curve is not None else np.abs(np.diff(c.phi[m])) <= PHI_JUMP
        return conjugate_profiles(np.zeros(len(u), dtype=int), 1, u, np.searchsorted(grid, u), c.x2[m], c.y2[m],
                                  c.phi[m], c.segment[m], same)[0]

    def distance(self, x, y):
        """Unsigned distance of S2 points to the curve (its pieces as polylines, isolated points as points):
        `profile_distances` on one."""
        x = np.asarray(x, dtype=float)
        return profile_distances([self], x, y, np.zeros(x.shape, dtype=int))


def profile_distances(profiles: list, x, y, owner):
    """Unsigned distance of the S2 points (x, y) each to its conjugate CS profiles[owner[i]], all at once: to
    each of its pieces, the distance to the two segments at the piece's vertex nearest the point (an
    isolated point: to it), and the least of those. The nearest vertices come from one k-d tree of every
    piece, each piece lifted PIECE_LIFT mm apart from the others in a third coordinate (0 within a piece:
    the distances within a piece are the plane's)."""
    x, y, owner = np.asarray(x, dtype=float), np.asarray(y, dtype=float), np.asarray(owner, dtype=int)
    if x.size == 0:
        return np.zeros(0)
    vx, vy = np.concatenate([p.x2 for p in profiles]), np.concatenate([p.y2 for p in profiles])
    # each vertex's piece (numbered over every profile), each piece's first vertex and length, and each
    # profile's first piece and number of pieces
    breaks = np.concatenate([np.r_[True, ~np.asarray(p.joined, dtype=bool)[:len(p.x2) - 1]] for p in profiles])
    piece = np.cumsum(breaks) - 1
    p_start = np.flatnonzero(breaks)
    p_len = np.diff(np.r_[p_start, len(vx)])
    n_pieces = np.bincount(np.repeat(np.arange(len(profiles)), [len(p.x2) for p in profiles])[p_start],
                           minlength=len(profiles))
    first = np.cumsum(n_pieces) - n_pieces
    # every (point, piece of its profile) pair, and the piece's vertex nearest the point
    cnt = n_pieces[owner]
    rp = np.repeat(np.arange(len(x)), cnt)
    rg = np.repeat(first[owner], cnt) + np.arange(cnt.sum()) - np.repeat(np.cumsum(cnt) - cnt, cnt)
    lift = PIECE_LIFT * piece.astype(float)
    _, nearest = cKDTree(np.c_[vx, vy, lift]).query(np.c_[x[rp], y[rp], lift[p_start[rg]]])
    px, py, s, n = x[rp], y[rp], p_start[rg], p_len[rg]
    dist = np.full(len(rp), np.inf)
    for off in (-1, 0):
        i0 = np.clip(nearest - s + off, 0, np.maximum(n - 2, 0)) + s
        i1 = np.minimum(i0 + 1, s + n - 1)
        dist = np.minimum(dist, _dist_to_segment(px, py, vx[i0], vy[i0], vx[i1] - vx[i0], vy[i1] - vy[i0]))
    best = np.where(n > 1, dist, np.hypot(px - vx[s], py - vy[s]))      # an isolated point: to it
    return np.minimum.reduceat(best, np.flatnonzero(np.r_[True, rp[1:] != rp[:-1]]))


PIECE_LIFT = 1e6     # mm: far beyond any distance within a drive, exact to add (the lift of one piece is one number)


def conjugate_profiles(g, nd: int, u, k, x2, y2, phi, seg, same) -> list[ConjugateCS]:
    """The conjugate CS of nd designs at once, from their primary contacts, flat in (design, u) order: g the
    design, u, k the index of its flank point on the design's flank points, x2, y2, phi, seg; same[i]:
    contacts i and i + 1 lie on one contact curve. A design without a contact gets an empty profile.

    Consecutive points are joined where they are neighbours on the flank (k one apart) and on one curve.
    Where a design's profile folds back in radius (R rising by more than 1e-12 R0 from one point to the
    next) it undercuts itself, and the points behind another piece at their radius (HIDE_TOL) are dropped;
    the others keep every point. Its table: the points sorted by radius, the first of equal radii."""
    g, k = np.asarray(g, dtype=int), np.asarray(k)
    R, th = np.hypot(x2, y2), np.arctan2(x2, y2)
    bounds = np.searchsorted(g, np.arange(nd + 1))
    one = g[1:] == g[:-1]                                  # consecutive points of one design
    joined = (np.diff(k) == 1) & same & one
    rise = one & (np.diff(R) > 1e-12 * R[bounds[g[:-1]]])
    undercut = np.bincount(g[:-1][rise], minlength=nd) > 0
    order = np.lexsort((R, g))                             # by design, then radius (stable)
    first = np.r_[True, (np.diff(R[order]) > 0.0) | (g[order][1:] != g[order][:-1])][:len(order)]
    tab = order[first]
    tab_bounds = np.searchsorted(g[tab], np.arange(nd + 1))
    out = []
    for d in range(nd):
        lo, hi = bounds[d], bounds[d + 1]
        sl, js = slice(lo, hi), joined[lo:max(lo, hi - 1)]
        if not undercut[d]:
            t = tab[tab_bounds[d]:tab_bounds[d + 1]]
            out.append(ConjugateCS(x2[sl], y2[sl], u[sl], phi[sl], seg[sl], js, False, FlankTable(R[t], th[t])))
            continue
        env = _upper_envelope(R[sl], th[sl], js)
        keep = th[sl] >= env - HIDE_TOL / R[sl]
        idx = np.nonzero(keep)[0]
        joined_kept = js[idx[:-1]] & (np.diff(idx) == 1) if len(idx) > 1 else np.zeros(0, bool)
        x, y = x2[sl][keep], y2[sl][keep]
        out.append(ConjugateCS(x, y, u[sl][keep], phi[sl][keep], seg[sl][keep], joined_kept, True,
                               FlankTable.from_points(x, y)))
    return out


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
        return flank_polyline(self.circles, self.xi, n_arc)

    def distance(self, x, y, signed: bool = False):
        """Distance of S2 points to the fitted flank (arcs, tangent segment); signed: + into the CS material
        (`flank_distances` on one flank)."""
        x = np.asarray(x, dtype=float)
        return flank_distances([self], x, y, np.zeros(x.shape, dtype=int), signed)


def flank_distances(flanks: list, x, y, owner, signed: bool = False):
    """Distance of the S2 points (x, y) each to its double-arc flank flanks[owner[i]] (`FittedCS`: the two
    arcs and the tangent segment between them), all at once; signed: + into the CS material."""
    x, y, owner = np.asarray(x, dtype=float), np.asarray(y, dtype=float), np.asarray(owner, dtype=int)

    # each point's flank: xi (3), the concave and the convex circle (3 each), the tangent points (4)
    xi0, xi_top, xi_bot, c1x, c1y, r1, c2x, c2y, r2, ax, ay, bx, by = np.array(
        [[*f.xi, *f.circles, *np.ravel(f.tangent_points)] for f in flanks], dtype=float)[owner].T
    d_cc = _dist_to_arc(x, y, c1x, c1y, r1, +1.0, xi0, xi_top)
    d_cv = _dist_to_arc(x, y, c2x, c2y, r2, -1.0, xi0, xi_bot)
    d = np.minimum(np.minimum(d_cc, d_cv), _dist_to_segment(x, y, ax, ay, bx - ax, by - ay))
    if not signed:
        return d
    K = np.array([f.table.constants for f in flanks], dtype=float)[owner]
    rt = np.array([f.table.r_tangent for f in flanks], dtype=float)[owner]
    return np.sign(np.arctan2(x, y) - pieces_theta(K, rt, np.hypot(x, y))) * d


def flank_polyline(c, xi, n_arc: int = 400):
    """(x, y) of n_arc points on each arc of a double-arc flank, from the band top down: c = (K1x, K1y, R1,
    K2x, K2y, R2), xi = (tangent angle, the concave arc's end angle, the convex arc's), numbers or arrays
    (n,) of many flanks (then (n, 2 n_arc) each)."""
    K1x, K1y, R1, K2x, K2y, R2 = (np.asarray(v, dtype=float)[..., None] for v in c)
    xi0, xi_top, xi_bot = xi
    a = np.linspace(xi_top, xi0, n_arc, axis=-1)
    b = np.linspace(xi0, xi_bot, n_arc, axis=-1)
    return (np.concatenate([K1x + R1 * np.cos(a), K2x - R2 * np.cos(b)], axis=-1),
            np.concatenate([K1y + R1 * np.sin(a), K2y - R2 * np.sin(b)], axis=-1))


def _dist_to_segment(x, y, ax, ay, abx, aby):
    """Distance of the points (x, y) to the segments a + t ab, 0 <= t <= 1 (each a point's own; one of no
    length: to a)."""
    t = np.clip(((x - ax) * abx + (y - ay) * aby) / np.maximum(abx * abx + aby * aby, 1e-300), 0.0, 1.0)
    return np.hypot(x - ax - t * abx, y - ay - t * aby)


def _dist_to_arc(x, y, cx, cy, radius, sign, xi_a, xi_b):
    """Distance of the points (x, y) to the arcs centre + sign*radius*e(xi), xi between xi_a and xi_b (each
    a point's own)."""
    lo, hi = np.minimum(xi_a, xi_b), np.maximum(xi_a, xi_b)
    vx, vy = (x - cx) * sign, (y - cy) * sign
    ang = lo + np.mod(np.arctan2(vy, vx) - lo, 2 * np.pi)
    d_on = np.abs(np.hypot(vx, vy) - radius)
    d_end = np.minimum(*(np.hypot(x - (cx + sign * radius * np.cos(a)), y - (cy + sign * radius * np.sin(a)))
                         for a in (lo, hi)))
    return np.where(ang <= hi, d_on, d_end)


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
    """The flank of the two circles, offset by `offset` (mm, `offset_circles`): a fitted CS's, or a
    given CS's; cs None: without the deviations from the conjugate CS (NaN). Where the circles make no flank
    in the band, InvalidDesign with a rule of the CS's name ("fitted" or "given": {name}_circles_overlap,
    {name}_not_monotonic, {name}_radius_not_positive). `fitted_flanks` on one."""
    out = fitted_flanks(np.array([[K1[0], K1[1], R1, K2[0], K2[1], R2]], dtype=float), np.array([band], dtype=float),
                        [n_fit], np.array([offset], dtype=float), name)[0]
    if isinstance(out, InvalidDesign):
        raise out
    return out if cs is None else with_deviations(out, cs)


def with_deviations(f: FittedCS, cs: ConjugateCS) -> FittedCS:
    """f with its deviations from the conjugate CS cs (signed: + into the CS material): `many_with_deviations`
    on one."""
    return many_with_deviations([f], [cs])[0]


def many_with_deviations(flanks: list, profiles: list) -> list:
    """Each flank (`FittedCS`) with its deviations from its conjugate CS (signed: + into the CS material): the
    largest, the rms and the signed extremes, the points of every profile at once (`flank_distances`)."""
    if not flanks:
        return []
    n = np.array([len(c.x2) for c in profiles])
    owner = np.repeat(np.arange(len(flanks)), n)
    dev = flank_distances(flanks, np.concatenate([c.x2 for c in profiles]), np.concatenate([c.y2 for c in profiles]),
                          owner, signed=True)
    at = np.cumsum(n) - n
    lo, hi = np.minimum.reduceat(dev, at), np.maximum.reduceat(dev, at)
    rms = np.sqrt(np.bincount(owner, dev * dev, minlength=len(flanks)) / n)
    return [replace(f, max_dev=float(max(-a, b)), rms_dev=float(r), max_dev_signed=(float(a), float(b)))
            for f, a, b, r in zip(flanks, lo.tolist(), hi.tolist(), rms.tolist())]


def fitted_flanks(circles, band, n_fit, offset, name: str = "fitted", n_arc: int = 400) -> list:
    """The double-arc flanks of many pairs of circles at once: circles (n, 6) = (K1x, K1y, R1, K2x, K2y, R2)
    each, band (n, 2) = (r_bot, r_top), n_fit the points each was fitted to, offset (n,) mm
    (`offset_circles`). Each FittedCS without its deviations (NaN), or the InvalidDesign of
    `fitted_from_circles` where the circles make no flank in the band."""
    c = np.asarray(circles, dtype=float)
    off = np.asarray(offset, dtype=float)
    K1x, K1y, R1, K2x, K2y, R2 = offset_circles(tuple(c.T), off)
    r_bot, r_top = np.asarray(band, dtype=float).T
    with np.errstate(invalid="ignore", divide="ignore"):
        Dx, Dy = K2x - K1x, K2y - K1y
        dist = np.hypot(Dx, Dy)
        alpha = np.arccos((R1 + R2) / dist)
        base = np.arctan2(Dy, Dx)
        # the common tangent of the side whose concave (root side) point lies above the convex (tip side)
        # one; where both sides do, the second (-1)
        sides = []
        for side in (1.0, -1.0):
            xi = base + side * alpha
            ex, ey = np.cos(xi), np.sin(xi)
            P1, P2 = (K1x + R1 * ex, K1y + R1 * ey), (K2x - R2 * ex, K2y - R2 * ey)
            sides.append((xi, P1, P2, np.hypot(*P1) > np.hypot(*P2)))
        neg = sides[1][3]
        side = np.where(neg, -1.0, 1.0)
        xi0 = np.where(neg, sides[1][0], sides[0][0])
        P1 = tuple(np.where(neg, sides[1][1][k], sides[0][1][k]) for k in (0, 1))
        P2 = tuple(np.where(neg, sides[1][2][k], sides[0][2][k]) for k in (0, 1))
        r1, r2 = np.hypot(*P1), np.hypot(*P2)
        xi_top = first_crossings(K1x, K1y, R1, +1.0, r_top, xi0)
        xi_bot = first_crossings(K2x, K2y, R2, -1.0, r_bot, xi0)
        x, y = flank_polyline((K1x, K1y, R1, K2x, K2y, R2), (xi0, xi_top, xi_bot), n_arc)
        R = np.hypot(x, y)
        monotonic = np.all(np.diff(R, axis=1) < 0.0, axis=1)
    checks = ((off != 0.0) & ~((R1 > 0.0) & (R2 > 0.0)), ~(dist > R1 + R2), ~(sides[0][3] | neg),
              ~((r_bot < r2) & (r1 < r_top)), ~(xi_top - xi0 < math.pi) | ~(xi_bot - xi0 < math.pi), ~monotonic)
    table = fitted_tables(R, np.arctan2(x, y), (K1x, K1y, R1, K2x, K2y, R2), side, P1, P2)
    fails = np.argmax(np.c_[np.stack(checks, axis=1), np.ones(len(c), dtype=bool)], axis=1).tolist()   # first failed
    k1x, k1y, r1_, k2x, k2y, r2_, p1x, p1y, p2x, p2y, x0, xt, xb = (
        v.tolist() for v in (K1x, K1y, R1, K2x, K2y, R2, *P1, *P2, xi0, xi_top, xi_bot))
    out: list = []
    for i, fail in enumerate(fails):
        if fail < len(checks):
            out.append(_flank_error(name, fail, off[i], R1[i], R2[i]))
            continue
        out.append(FittedCS((k1x[i], k1y[i]), r1_[i], (k2x[i], k2y[i]), r2_[i], ((p1x[i], p1y[i]), (p2x[i], p2y[i])),
                            (x0[i], xt[i], xb[i]), math.nan, math.nan, (math.nan, math.nan), table(i),
                            tuple(int(v) for v in n_fit[i])))
    return out


def _flank_error(name: str, fail: int, offset: float, R1: float, R2: float) -> InvalidDesign:
    """The InvalidDesign of check `fail` of `fitted_flanks` (in their order)."""
    if fail == 0:
        return InvalidDesign(f"{name}_radius_not_positive", f"the CS flank offset {offset * 1e3:.6g} um leaves "
                             f"an arc radius <= 0 ({R1:.6g}, {R2:.6g} mm)")
    if fail == 1:
        return InvalidDesign(f"{name}_circles_overlap", f"the two {name} circles overlap: no common tangent")
    return InvalidDesign(f"{name}_not_monotonic", (
        "no common tangent keeps the flank monotonic in radius", "the common tangent leaves the radial band",
        f"a {name} arc does not reach the edge of the band", f"the {name} flank is not monotonic in radius")[fail - 2])


def given_flanks(designs) -> list:
    """The designs' given CS (`Design.given_cs`: K1x, K1y, R1, K2x, K2y, R2) as flanks in their bands, offset
    by their cs_offset, all at once (`fitted_flanks`, rules given_*): a FittedCS or an InvalidDesign each."""
    n = len(designs)
    return fitted_flanks(np.array([d.given_cs for d in designs], dtype=float).reshape(n, 6),
                         np.array([d.band for d in designs], dtype=float).reshape(n, 2), [(0, 0)] * n,
                         np.array([d.cs_offset for d in designs], dtype=float), "given")


def given_flank(design, cs: ConjugateCS | None = None) -> FittedCS:
    """The design's given CS as a flank (`given_flanks` of one; InvalidDesign where it makes none); cs: with
    its deviations from that conjugate CS."""
    out = given_flanks([design])[0]
    if isinstance(out, InvalidDesign):
        raise out
    return out if cs is None else with_deviations(out, cs)
