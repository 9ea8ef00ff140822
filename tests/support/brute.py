"""A deliberately simple, independent implementation of MODEL.md §2-§7 for cross-checks.

No closed forms, no elliptic integrals, no M21: the ellipse's minor axis from a quadrature of its
perimeter; phi(phi1) by a cumulative trapezoid on a dense pose grid; each tooth frame from finite
differences of the neutral curve; the conjugate condition as n . dr2/dphi1 by central differences
along the grid; roots by sign change and linear interpolation; the gap by interpolation on the brute
conjugate curve over a dense set of flank points. Only the flank shape r1(u) is taken from hdopt.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import brentq


def rot_cw(x, y, a):
    """Rotate (x, y) clockwise by a (angles clockwise from +y)."""
    return x * np.cos(a) + y * np.sin(a), y * np.cos(a) - x * np.sin(a)


@dataclass
class BruteMesh:
    design: object
    tooth: object
    n_pose: int = 20001

    def __post_init__(self):
        d = self.design
        self.r_m = d.r_m
        self.a = self.r_m + d.deflection              # w0, or a face section's w0 (L + z) / L
        t = np.linspace(0.0, 2 * math.pi, 4097)[:-1]       # trapezoid rule: exact for a periodic integrand
        if d.wave_generator == "cosine":
            # rho = r0 + e cos 2 phi1 with r0 + e = a; the perimeter by finite differences of the points
            tt = np.linspace(0.0, 2 * math.pi, 65537)[:-1]
            def per_c(e):
                x, y = self._cosine(tt, e)
                return float(np.sum(np.hypot(np.diff(np.r_[x, x[0]]), np.diff(np.r_[y, y[0]]))))
            self.e = brentq(lambda e: per_c(e) - 2 * math.pi * self.r_m, 1e-9, 3 * d.w0, xtol=1e-14)
            self.b = self.a - 2 * self.e
        else:
            per = lambda b: float(np.mean(np.sqrt(self.a ** 2 * np.sin(t) ** 2 + b ** 2 * np.cos(t) ** 2))) * 2 * math.pi
            self.b = brentq(lambda b: per(b) - 2 * math.pi * self.r_m, 0.5 * self.a, self.a, xtol=1e-14)
        self.grid = np.linspace(-math.pi / 2, math.pi / 2, self.n_pose)
        x, y = self.curve(self.grid)
        seg = np.hypot(np.diff(x), np.diff(y))
        s = np.r_[0.0, np.cumsum(seg)]
        s -= np.interp(0.0, self.grid, s)
        self.phi = s / self.r_m                       # undeformed angle on the grid

    def _cosine(self, phi1, e):
        rho = (self.a - e) + e * np.cos(2 * phi1)
        return rho * np.sin(phi1), rho * np.cos(phi1)

    def curve(self, phi1):
        """Neutral curve points (clockwise angle phi1 from +y)."""
        if self.design.wave_generator == "cosine":
            return self._cosine(phi1, self.e)
        e2 = self.a ** 2 / self.b ** 2 - 1.0
        rho = self.a / np.sqrt(1.0 + e2 * np.sin(phi1) ** 2)
        return rho * np.sin(phi1), rho * np.cos(phi1)

    def frame(self, phi1, h=1e-6):
        """Origin and axes of S1 in the wave-generator frame, from finite differences of the curve."""
        ox, oy = self.curve(phi1)
        xp, yp = self.curve(phi1 + h)
        xm, ym = self.curve(phi1 - h)
        tx, ty = xp - xm, yp - ym
        n = np.hypot(tx, ty)
        tx, ty = tx / n, ty / n
        ey = (-ty, tx)                                # outward normal
        ex = (ey[1], -ey[0])
        return (ox, oy), ex, ey

    def phi1_of_phi(self, phi):
        return np.interp(phi, self.phi, self.grid)

    def to_s2(self, phi1, x1, y1):
        """S1 points (x1, y1) at poses phi1 (broadcast) in S2."""
        (ox, oy), ex, ey = self.frame(phi1)
        X = ox + x1 * ex[0] + y1 * ey[0]
        Y = oy + x1 * ex[1] + y1 * ey[1]
        phi = np.interp(phi1, self.grid, self.phi)
        return rot_cw(X, Y, -phi * self.design.z_f / self.design.z_c)

    def flank(self, u, h=1e-7):
        x, y = self.tooth.point(u)
        xp, yp = self.tooth.point(np.minimum(u + h, self.tooth.l3))
        xm, ym = self.tooth.point(np.maximum(u - h, 0.0))
        tx, ty = xp - xm, yp - ym
        n = np.hypot(tx, ty)
        return x, y, ty / n, -tx / n                  # outward normal: tangent (towards the root) turned

    def contacts(self, u):
        """All roots of n . dr2/dphi1 = 0 in the band, per flank point: list of (u, phi, x2, y2)."""
        x, y, nx, ny = self.flank(np.asarray(u, float))
        g = self.grid[:, None]
        X, Y = self.to_s2(g, x[None, :], y[None, :])
        NX0, NY0 = self.to_s2(g, (x + nx)[None, :], (y + ny)[None, :])
        NX, NY = NX0 - X, NY0 - Y
        vX, vY = np.gradient(X, self.grid, axis=0), np.gradient(Y, self.grid, axis=0)
        f = NX * vX + NY * vY
        lo, hi = self.design.band
        out = []
        i, j = np.nonzero(np.sign(f[:-1]) * np.sign(f[1:]) < 0)
        w = f[i, j] / (f[i, j] - f[i + 1, j])
        px = X[i, j] + w * (X[i + 1, j] - X[i, j])
        py = Y[i, j] + w * (Y[i + 1, j] - Y[i, j])
        ph = self.phi[i] + w * (self.phi[i + 1] - self.phi[i])
        R = np.hypot(px, py)
        keep = (R >= lo) & (R <= hi)
        for k in np.nonzero(keep)[0]:
            out.append((float(np.asarray(u)[j[k]]), float(ph[k]), float(px[k]), float(py[k])))
        return sorted(out)

    def primary(self, u, refine: int = 0):
        """The first contact by pose for each flank point: arrays u, phi, x2, y2. With refine, each interval
        of u between a point with a primary contact and one without is sampled again at that many points
        (the curve then reaches the band's edge, where its contacts end, to 1/refine of a step)."""
        u = np.asarray(u, float)
        if refine:
            us = self.primary(u)[0]
            have = np.isin(u, us)
            cut = np.nonzero(have[1:] != have[:-1])[0]
            extra = [np.linspace(u[i], u[i + 1], refine + 2)[1:-1] for i in cut]
            u = np.unique(np.r_[u, *extra])
        first = {}
        for uu, ph, x2, y2 in self.contacts(u):
            if uu not in first or ph < first[uu][0]:
                first[uu] = (ph, x2, y2)
        us = np.array(sorted(first))
        vals = np.array([first[k] for k in us]).reshape(-1, 3)
        return us, vals[:, 0], vals[:, 1], vals[:, 2]

    @staticmethod
    def envelope(cs_x, cs_y, cs_phi=None, n_radii=6001):
        """theta_CS(R) on a dense radius grid: the largest theta of the curve at each radius.

        The curve is the points in flank order, joined where consecutive poses differ by < 1 deg.
        """
        R, th = np.hypot(cs_x, cs_y), np.arctan2(cs_x, cs_y)
        grid = np.linspace(R.min(), R.max(), n_radii)
        env = np.full(n_radii, -np.inf)
        joined = np.ones(len(R) - 1, bool) if cs_phi is None else np.abs(np.diff(cs_phi)) < math.radians(1.0)
        for i in np.nonzero(joined)[0]:
            r0, r1 = sorted((R[i], R[i + 1]))
            m = (grid >= r0) & (grid <= r1)
            if r1 > r0 and m.any():
                env[m] = np.maximum(env[m], th[i] + (grid[m] - R[i]) / (R[i + 1] - R[i]) * (th[i + 1] - th[i]))
        ok = np.isfinite(env)
        return grid[ok], env[ok]

    def gap_right(self, phi, cs_x, cs_y, n_flank=4001, cs_phi=None):
        """r_c * min over FS points inside the CS span of theta_CS(R) - theta_FS (mm), NaN: no overlap."""
        u = np.linspace(0.0, self.tooth.l3, n_flank)
        x1, y1 = self.tooth.point(u)
        Rc, tc = self.envelope(cs_x, cs_y, cs_phi)
        phi1 = self.phi1_of_phi(np.atleast_1d(phi))[:, None]
        X, Y = self.to_s2(phi1, x1[None, :], y1[None, :])
        R, th = np.hypot(X, Y), np.arctan2(X, Y)
        d = np.interp(R, Rc, tc) - th
        d = np.where((R >= Rc[0]) & (R <= Rc[-1]), d, np.inf)
        g = d.min(axis=1) * self.design.r_c
        return np.where(np.isfinite(g), g, np.nan)


def margin_beyond_walls(phi, gap, basin, tol):
    """The interference margin of MODEL.md §7 on a dense pose grid, walked point by point: g0 the least gap
    at the grid poses in the basin [basin[0], basin[1]] (primary contacts' poses); from the basin outward
    on each side, the wall is the first point that stands tol above g0 and no lower than either engaged
    neighbour (a point beside a non-engaged one has no neighbour there: an end of engagement the gap rises
    into is a wall); the side's least gap from its wall on, or, without a wall, over the side and the
    basin. Returns (margin, its pose) in the units of gap and phi."""
    phi, gap = np.asarray(phi, float), np.asarray(gap, float)
    inside = np.nonzero((phi >= basin[0]) & (phi <= basin[1]))[0]
    if inside.size == 0:                               # a basin narrower than the grid: its two neighbours
        k = int(np.searchsorted(phi, basin[0]))
        inside = np.array([k - 1, k])
    g0 = np.nanmin(gap[inside])
    n = len(gap)

    def value(i):
        return gap[i] if 0 <= i < n and math.isfinite(gap[i]) else -math.inf

    best = (math.inf, math.nan)
    for first, step in ((int(inside[-1]) + 1, 1), (int(inside[0]) - 1, -1)):
        wall = None
        i = first
        while 0 <= i < n:
            g = gap[i]
            if math.isfinite(g) and g >= g0 + tol and g >= value(i - 1) and g >= value(i + 1):
                wall = i
                break
            i += step
        if wall is None:                                # the side and the basin
            idx = np.arange(int(inside[0]), n) if step == 1 else np.arange(0, int(inside[-1]) + 1)
        else:
            idx = np.arange(wall, n) if step == 1 else np.arange(0, wall + 1)
        vals = gap[idx]
        if np.isfinite(vals).any():
            j = idx[int(np.nanargmin(vals))]
            if gap[j] < best[0]:
                best = (float(gap[j]), float(phi[j]))
    return best


def assert_brute_backlash(a, result, cs_x, cs_y, tol: float = 0.3e-3) -> None:
    """The brute force (a `BruteMesh` of Analysis a's design and tooth) against result, a's BacklashResult
    against the CS polyline (cs_x, cs_y) in S2: per engaged pair, the least gap over a dense pose grid and
    the margin beyond the walls, each within tol (mm)."""
    bm = BruteMesh(a.design, a.tooth)
    p = result.pairs
    g_r, g_l = bm.gap_right(p.phi, cs_x, cs_y), bm.gap_right(-p.phi, cs_x, cs_y)
    e = p.engaged & np.isfinite(g_r) & np.isfinite(g_l)
    assert e.sum() >= p.engaged.sum() - 1
    assert np.max(np.abs(g_r[e] + g_l[e] - p.backlash[e])) < tol
    phi = np.linspace(-math.pi / 2, math.pi / 2, 6001)
    gap = bm.gap_right(phi, cs_x, cs_y, n_flank=801)
    assert abs(np.nanmin(gap) - result.least_gap.value) <= tol
    _, bphi, _, _ = bm.primary(np.linspace(0.0, a.tooth.l3, 241), refine=80)
    margin, _ = margin_beyond_walls(phi, gap, (bphi.min(), bphi.max()), a.numerics.contact_tolerance)
    assert abs(margin - result.margin.value) <= tol
