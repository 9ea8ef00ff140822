"""Circular spline profiles (MODEL.md §6): the conjugate curve and the fitted double arc."""
import math

import numpy as np
import pytest
from conftest import DESIGNS, cached_analysis

from hdopt.numerics.circles import fit_circle


def test_fit_circle_recovers_a_circle():
    t = np.linspace(0.2, 1.1, 40)
    x, y = 0.3 + 0.7 * np.cos(t), -25.0 + 0.7 * np.sin(t)
    (cx, cy), r = fit_circle(x, y)
    assert (cx, cy, r) == pytest.approx((0.3, -25.0, 0.7), abs=1e-11)




@pytest.mark.parametrize("name", DESIGNS)
def test_fitted_flank_is_tangent_continuous_and_spans_the_band(name):
    a = cached_analysis(name)
    f = a.fitted_cs
    P1, P2 = f.tangent_points
    line = np.subtract(P2, P1)
    line /= np.hypot(*line)
    for centre, radius, p in ((f.concave_centre, f.concave_radius, P1), (f.convex_centre, f.convex_radius, P2)):
        assert math.dist(centre, p) == pytest.approx(radius, abs=1e-12)
        assert abs(np.dot(np.subtract(p, centre), line)) < 1e-12      # radius normal to the line
    lo, hi = a.design.band
    assert f.table.span == pytest.approx((lo, hi), abs=1e-12)
    assert np.all(np.diff(f.table.R) > 0)
    assert f.max_dev >= f.rms_dev >= 0


@pytest.mark.parametrize("name", DESIGNS)
def test_flank_touches_the_conjugate_profile_at_each_conjugate_point(name):
    """Envelope: the FS flank at the generating pose has the CS point and the CS tangent there (481 flank
    points: the tangent of the CS curve is differenced along it)."""
    a = cached_analysis(name, n_flank=481)
    cs = a.conjugate_cs
    k = a.wave.kinematics(a.wave.phi1_of_phi(cs.phi))
    x, y, nx, ny = a.tooth.point_normal(cs.u)
    cb, sb = np.cos(k.beta), np.sin(k.beta)
    from hdopt.model.wave import to_s2
    X, Y = to_s2(k, x, y)
    assert np.max(np.hypot(X - cs.x2, Y - cs.y2)) < 1e-12
    tx, ty = -ny, nx                                   # FS tangent, turned into S2 below
    t2x, t2y = cb * tx + sb * ty, -sb * tx + cb * ty
    # CS tangent d r2 / du by the three-point formula on the (non-uniform) u of the curve
    h1, h2 = np.diff(cs.u)[:-1], np.diff(cs.u)[1:]
    def d_du(v):
        return (-h2 / (h1 * (h1 + h2)) * v[:-2] + (h2 - h1) / (h1 * h2) * v[1:-1] + h1 / (h2 * (h1 + h2)) * v[2:])
    dx, dy = d_du(cs.x2), d_du(cs.y2)
    same_segment = (cs.segment[:-2] == cs.segment[1:-1]) & (cs.segment[2:] == cs.segment[1:-1])
    junction = np.isin(cs.u[1:-1], [a.tooth.l1, a.tooth.l2])      # curvature jumps there
    ok = (h1 < 2e-3) & (h2 < 2e-3) & (np.hypot(dx, dy) > 1e-9) & same_segment & ~junction
    cross = (t2x[1:-1] * dy - t2y[1:-1] * dx) / np.hypot(dx, dy)
    assert ok.sum() > 0.9 * len(ok)
    assert np.max(np.abs(cross[ok])) < 1e-5


def test_undercut_keeps_the_larger_theta():
    from hdopt.model.contact import Contacts
    from hdopt.model.spline import ConjugateCS
    # an S-shaped curve in radius: R goes 1.0 -> 0.8 -> 0.9 -> 0.7 with theta growing slowly
    R = np.array([1.0, 0.9, 0.8, 0.85, 0.9, 0.8, 0.7])
    th = np.array([0.0, 0.01, 0.02, 0.015, 0.03, 0.04, 0.05])
    n = len(R)
    c = Contacts(np.arange(n) * 0.1, np.zeros(n, int), np.ones(n, int), np.zeros(n), np.zeros(n),
                 R * np.sin(th), R * np.cos(th))
    cs = ConjugateCS.from_contacts(c)
    assert cs.undercut
    assert np.all(np.diff(cs.table.R) > 0)
    # at R = 0.9 the kept theta is the larger one (0.03)
    assert cs.table.theta_at(0.9) == pytest.approx(0.03)


def test_the_flanks_of_many_circle_pairs_are_those_of_each():
    """`fitted_flanks` builds the flanks of many circle pairs at once (the engine's fit and given CS);
    `fitted_from_circles` is it on one. Each pair's flank (circles, tangent points, angles, table) or
    rule and message is its own, valid and invalid pairs mixed (overlapping circles, a tangent that
    leaves the band, a flank offset that leaves a radius <= 0)."""
    from hdopt.errors import InvalidDesign
    from hdopt.model.spline import fitted_flanks, fitted_from_circles

    a = cached_analysis("seed_base")
    base = np.array(a.fitted_cs.circles)
    band = a.design.band
    rng = np.random.default_rng(5)
    circles = base + rng.normal(0.0, [0.05, 0.05, 0.05, 0.05, 0.05, 0.05], (300, 6)) * rng.uniform(0, 8, (300, 1))
    offsets = np.where(rng.random(300) < 0.2, rng.uniform(-0.8, 0.8, 300), 0.0)
    many = fitted_flanks(circles, np.tile(band, (300, 1)), [(7, 9)] * 300, offsets)
    kinds = set()
    for c, off, got in zip(circles, offsets, many):
        try:
            one = fitted_from_circles(None, band, c[:2], c[2], c[3:5], c[5], (7, 9), off)
        except InvalidDesign as exc:
            assert isinstance(got, InvalidDesign) and (got.rule, str(got)) == (exc.rule, str(exc))
            kinds.add(exc.rule)
            continue
        kinds.add("valid")
        assert got.circles == one.circles and got.tangent_points == one.tangent_points and got.xi == one.xi
        assert np.array_equal(got.table.R, one.table.R) and np.array_equal(got.table.constants, one.table.constants)
        assert got.table.signs == one.table.signs and got.table.r_tangent == one.table.r_tangent
    assert {"valid", "fitted_circles_overlap", "fitted_not_monotonic"} <= kinds, kinds


def test_the_conjugate_profiles_of_many_designs_are_those_of_each():
    """`conjugate_profiles` makes the profiles of many designs at once (the engine's path); each is the
    profile of its design alone (`ConjugateCS.from_contacts`, a batch of one), an undercut one included
    (its hidden points dropped) beside designs whose profile keeps every point."""
    from dataclasses import replace

    from hdopt.engine.analysis import analyse
    from hdopt.model.design import seed_base
    from hdopt.model.spline import ConjugateCS, conjugate_profiles

    base = seed_base()
    undercut = replace(base, rho_a=1.9598516905041874, rho_f=2.5726352315939045, gamma=math.radians(19.6470509052142),
                       w0=base.w0 * 0.7861071925109455)
    contacts = [cached_analysis("seed_base").contacts, analyse(undercut).contacts,
                cached_analysis("seed_variant").contacts]
    alone = [ConjugateCS.from_contacts(c) for c in contacts]
    assert [a.undercut for a in alone] == [False, True, False]
    assert len(alone[1].u) < int((contacts[1].branch == 1).sum())         # the undercut profile drops points
    parts = []
    for d, c in enumerate(contacts):
        m = c.branch == 1
        parts.append((np.full(int(m.sum()), d), c.u[m], np.searchsorted(np.unique(c.u), c.u[m]), c.x2[m], c.y2[m],
                      c.phi[m], c.segment[m], np.r_[np.diff(c.curve[m]) == 0, False]))
    g, u, k, x2, y2, phi, seg, same = (np.concatenate(v) for v in zip(*parts))
    many = conjugate_profiles(g, 3, u, k, x2, y2, phi, seg, same[:-1])
    for a, b in zip(alone, many):
        assert b.undercut == a.undercut
        for f in ("x2", "y2", "u", "phi", "segment", "joined"):
            assert np.array_equal(getattr(a, f), getattr(b, f), equal_nan=True), f
        assert np.array_equal(a.table.R, b.table.R) and np.array_equal(a.table.theta, b.table.theta)


def _dense_distance(f, x, y, n=4001):
    """Brute force: the distance of each point to a dense polyline of the double-arc flank f (its arcs, n
    points each, and the tangent segment between them): the segments' sagitta is below 3e-8 mm."""
    px, py = f.polyline(n_arc=n)
    (ax, ay), (bx, by) = f.tangent_points
    k = len(px) // 2
    px, py = np.r_[px[:k], ax, bx, px[k:]], np.r_[py[:k], ay, by, py[k:]]
    sx, sy, dx, dy = px[:-1], py[:-1], np.diff(px), np.diff(py)
    out = np.empty(len(x))
    for i, (xi, yi) in enumerate(zip(x, y)):
        t = np.clip(((xi - sx) * dx + (yi - sy) * dy) / np.maximum(dx * dx + dy * dy, 1e-300), 0.0, 1.0)
        out[i] = np.min(np.hypot(xi - sx - t * dx, yi - sy - t * dy))
    return out


def test_deviations_of_many_flanks_at_once_are_each_flanks_distances():
    """flank_distances of the conjugate points of several designs at once (each to its own fitted flank)
    against a brute-force distance to a dense polyline of that flank (within its chords' sagitta), and the
    deviations' summary of each."""
    from hdopt.model.spline import flank_distances, many_with_deviations

    names = list(DESIGNS)[:3]
    flanks = [cached_analysis(n).fitted_cs for n in names]
    conj = [cached_analysis(n).conjugate_cs for n in names]
    # the conjugate points, and points 5 um off them either way: every piece and both signs of the distance
    x = np.concatenate([np.r_[c.x2, c.x2 * (1 + 2e-4), c.x2 * (1 - 2e-4)] for c in conj])
    y = np.concatenate([np.r_[c.y2, c.y2, c.y2] for c in conj])
    owner = np.repeat(np.arange(3), [3 * len(c.x2) for c in conj])
    d = flank_distances(flanks, x, y, owner, signed=True)
    brute = np.concatenate([_dense_distance(f, x[owner == i], y[owner == i]) for i, f in enumerate(flanks)])
    assert np.max(np.abs(np.abs(d) - brute)) < 1e-7                      # mm
    assert (d > 1e-6).any() and (d < -1e-6).any()
    for i, (f, c) in enumerate(zip(flanks, conj)):
        own = d[owner == i][:len(c.x2)]
        assert np.array_equal(flank_distances([f], c.x2, c.y2, np.zeros(len(c.x2), int), signed=True), own)
        g = many_with_deviations(flanks, conj)[i]
        assert g.max_dev == np.abs(own).max() == f.max_dev
        assert g.max_dev_signed == (own.min(), own.max())
        assert g.rms_dev == pytest.approx(np.sqrt(np.mean(own ** 2)), rel=1e-14)


def _polyline_distance(conj, x, y):
    """Brute force: the distance of each point to every segment of every piece of the conjugate profile (and
    to its isolated points)."""
    cut = np.flatnonzero(~conj.joined) + 1
    out = np.full(len(x), np.inf)
    for piece in np.split(np.arange(len(conj.x2)), cut):
        vx, vy = conj.x2[piece], conj.y2[piece]
        if len(piece) == 1:
            out = np.minimum(out, np.hypot(x - vx[0], y - vy[0]))
            continue
        sx, sy, dx, dy = vx[:-1, None], vy[:-1, None], np.diff(vx)[:, None], np.diff(vy)[:, None]
        t = np.clip(((x - sx) * dx + (y - sy) * dy) / (dx * dx + dy * dy), 0.0, 1.0)
        out = np.minimum(out, np.hypot(x - sx - t * dx, y - sy - t * dy).min(axis=0))
    return out


def test_distances_to_many_conjugate_profiles_at_once_are_each_profiles():
    """profile_distances of the secondary contacts of several designs (each to its own conjugate CS, in
    pieces) and of points beside the profiles: the brute-force distance to every segment of the pieces."""
    from hdopt.model.spline import profile_distances

    import dataclasses

    names = [n for n in DESIGNS if (cached_analysis(n).contacts.branch == 2).any()][:3]
    conj = [cached_analysis(n).conjugate_cs for n in names]
    # the first in pieces: cut after points 10 and 20, and after 21 (point 21 alone)
    joined = conj[0].joined.copy()
    joined[[10, 20, 21]] = False
    conj[0] = dataclasses.replace(conj[0], joined=joined)
    xs, ys, owner = [], [], []
    for i, n in enumerate(names):
        c, a = conj[i], cached_analysis(n).contacts
        sec = a.branch == 2
        mid_x, mid_y = 0.5 * (c.x2[:-1] + c.x2[1:]), 0.5 * (c.y2[:-1] + c.y2[1:])
        xs += [a.x2[sec], mid_x + 3e-3, c.x2 - 2e-3]
        ys += [a.y2[sec], mid_y, c.y2 + 1e-3]
        owner.append(np.full(sum(len(v) for v in xs[-3:]), i))
    x, y, owner = np.concatenate(xs), np.concatenate(ys), np.concatenate(owner)
    d = profile_distances(conj, x, y, owner)
    brute = np.concatenate([_polyline_distance(c, x[owner == i], y[owner == i]) for i, c in enumerate(conj)])
    assert len(names) >= 2 and (~np.concatenate([c.joined for c in conj])).any()     # profiles in pieces
    assert np.max(np.abs(d - brute)) < 1e-12
    for i, c in enumerate(conj):                                     # one profile: the same numbers
        assert np.array_equal(c.distance(x[owner == i], y[owner == i]), d[owner == i])
