"""A given circular spline and flank offsets (MODEL.md §10): exact values, first-order properties and the
brute force (support/brute.py) on the offset flanks against the given CS."""
import math
from dataclasses import replace

import numpy as np
import pytest
from brute import assert_brute_backlash
from conftest import DESIGNS, cached_analysis

from hdopt.engine.analysis import analyse
from hdopt.metrics import SUMMARY_METRICS
from hdopt.model.profile import FlexsplineTooth
from hdopt.model.spline import offset_circles
from hdopt.model.wave import to_s2

GAP_NAMES = ("max", "mean", "std", "margin", "least_gap")


def own_given(name, **kw):
    """The design meshing with its own fitted CS as a given CS (with flank offsets kw)."""
    a = cached_analysis(name)
    return analyse(replace(a.design, given_cs=a.fitted_cs.circles, **kw))


@pytest.mark.parametrize("name", list(DESIGNS))
def test_a_given_cs_equal_to_the_fitted_one_reproduces_its_numbers(name):
    a, g = cached_analysis(name), own_given(name)
    for short in GAP_NAMES:
        fit, giv = getattr(a.backlash["fitted"], short), getattr(g.backlash["given"], short)
        fit, giv = (fit.value, giv.value) if hasattr(fit, "value") else (fit, giv)
        assert giv == pytest.approx(fit, abs=1e-9 * max(1.0, abs(fit))), short
    assert np.allclose(g.backlash["given"].pairs.backlash, a.backlash["fitted"].pairs.backlash, atol=1e-12,
                       equal_nan=True)
    assert g.given_cs.max_dev == pytest.approx(a.fitted_cs.max_dev, abs=1e-12)
    m = g.metrics()
    assert set(m["given"]) == set(m["fitted"])


def _least_gap_points(a, prof, phi):
    """At each pose phi: the FS flank point of least theta_CS(R) - theta_FS against profile prof (dense
    samples), its radius R2, the cosine of the pressure angle there (between the CS flank's normal and the
    circumferential direction in S2) and whether it lies at an end of the CS span."""
    t = a.tooth
    u = np.linspace(0.0, t.l3, 20001)
    x1, y1 = t.point(u)
    table = (a.given_cs if prof == "given" else a.fitted_cs).table
    out = []
    for ph in phi:
        phi1 = a.wave.phi1_of_phi(np.array([ph]))
        kin = a.wave.kinematics(phi1)
        X, Y = to_s2(kin, x1, y1)
        R = np.hypot(X, Y)
        inside = (R >= table.span[0]) & (R <= table.span[1])
        d = np.where(inside, table.theta_at(R) - np.arctan2(X, Y), np.inf)
        i = int(np.argmin(d))
        # the CS flank's normal there (where the flanks touch, the FS one too; at an end of the FS flank,
        # only the CS one is the normal that the offset moves along)
        h = 1e-6
        Rs = np.array([R[i] - h, R[i] + h])
        ths = table.theta_at(Rs)
        tang = np.array([np.diff(Rs * np.sin(ths))[0], np.diff(Rs * np.cos(ths))[0]])
        n = np.array([tang[1], -tang[0]])
        e_theta = np.array([Y[i], -X[i]]) / R[i]                # theta grows clockwise from +y2
        at_end = min(abs(R[i] - table.span[0]), abs(R[i] - table.span[1])) < 1e-5
        out.append((R[i], abs(float(n @ e_theta)) / float(np.hypot(*n)), at_end))
    return out


@pytest.mark.parametrize("name", ["seed_base", "other_gear_set"])
def test_a_cs_flank_offset_raises_each_gap_by_delta_over_cos_alpha(name):
    """+delta of CS flank offset raises gap_R at a pose by r_c/R * delta / cos(alpha) to first order, alpha
    the pressure angle at the point of least gap (the gap is an arc on the pitch circle: r_c/R = 1 +- 1 %,
    so MODEL.md's delta / cos(alpha) within 1 %)."""
    delta = 1e-5                    # 0.01 um; pairs with a gap of 0.2 um or more (near a contact, the gap
                                    # curve bends within a few delta)
    g0, g1 = own_given(name), own_given(name, cs_offset=delta)
    p0, p1 = g0.backlash["given"].pairs, g1.backlash["given"].pairs
    e = np.nonzero(p0.engaged & p1.engaged)[0][1:9]          # a few pairs off the major axis
    checked = 0
    for phi, g, rise in ((p0.phi[e], p0.gap_right[e], p1.gap_right[e] - p0.gap_right[e]),
                         (-p0.phi[e], p0.gap_left[e], p1.gap_left[e] - p0.gap_left[e])):
        assert np.all(rise > 0.0)
        phi, rise = phi[g > 2e-4], rise[g > 2e-4]
        # where the least gap is at an end of the CS span (the band's edge) the point moves along the edge:
        # not the pressure-angle rule
        pts = _least_gap_points(g0, "given", phi)
        inner = np.array([not end for _, _, end in pts])
        predicted = np.array([g0.design.r_c / R * delta / c for R, c, _ in pts])
        np.testing.assert_allclose(rise[inner], predicted[inner], rtol=2e-3)
        checked += inner.sum()
    assert checked >= 6


def test_a_flexspline_flank_offset_is_a_normal_offset_that_keeps_the_centres():
    d = DESIGNS["seed_base"]()
    t0, t1 = FlexsplineTooth.from_design(d), FlexsplineTooth.from_design(replace(d, fs_offset=2e-3))
    assert t1.O_a == pytest.approx(t0.O_a, abs=1e-14) and t1.O_f == pytest.approx(t0.O_f, abs=1e-14)
    assert (t1.rho_a, t1.rho_f) == pytest.approx((t0.rho_a + 2e-3, t0.rho_f - 2e-3), abs=1e-15)
    # every point of the offset flank lies 2 um outside the nominal flank (along its normal), and its ends
    # on the tip and root circles
    u0 = np.linspace(0.0, t0.l3, 20001)
    x0, y0, nx, ny = t0.point_normal(u0)
    x1, y1 = t1.point(np.linspace(0.0, t1.l3, 801)[5:-5])
    d2 = np.hypot(x1[:, None] - x0[None, :], y1[:, None] - y0[None, :])
    k = np.argmin(d2, axis=1)
    side = (x1 - x0[k]) * nx[k] + (y1 - y0[k]) * ny[k]
    np.testing.assert_allclose(d2[np.arange(len(k)), k], 2e-3, atol=2e-6)
    assert np.all(side > 0.0)
    assert math.hypot(t1.A[0], t1.A[1] + t1.r_m) == pytest.approx(d.r_tip, abs=1e-12)
    assert math.hypot(t1.D[0], t1.D[1] + t1.r_m) == pytest.approx(d.r_root, abs=1e-12)


@pytest.mark.parametrize("name", ["seed_base", "seed_variant"])
def test_offset_flanks_against_a_given_cs_agree_with_the_brute_force(name):
    """The offset FS flank (brute force: its points from hdopt's offset tooth) against the given CS offset
    by its flank offset (brute force: the CS polyline moved along its own normal, worked out here): per
    pair, least gap and margin within 0.3 um."""
    base = cached_analysis(name)
    c = base.fitted_cs.circles
    fs_off, cs_off = 1.5e-3, -2.0e-3
    g = analyse(replace(base.design, given_cs=c, fs_offset=fs_off, cs_offset=cs_off))
    # the given CS without its offset, densely, moved by cs_off along the normal into the tooth space
    x, y = base.fitted_cs.polyline(3000)
    tx, ty = np.gradient(x), np.gradient(y)
    L = np.hypot(tx, ty)
    nx, ny = ty / L, -tx / L                        # the normal on the flank's space side (theta grows there)
    if np.mean(np.arctan2(x + 1e-3 * nx, y + 1e-3 * ny) - np.arctan2(x, y)) < 0.0:
        nx, ny = -nx, -ny
    cx, cy = x + cs_off * nx, y + cs_off * ny
    res = g.backlash["given"]
    assert_brute_backlash(g, res, cx, cy)
    # the offsets moved the numbers by micrometres, not nothing
    assert abs(res.least_gap.value - base.backlash["fitted"].least_gap.value) > 1e-3


def test_the_offset_circles_keep_the_tangent_direction():
    c = cached_analysis("seed_base").fitted_cs.circles
    o = offset_circles(c, 3e-3)
    assert o[2] + o[5] == pytest.approx(c[2] + c[5], abs=1e-15) and o[2] > c[2] and o[5] < c[5]


def test_scaling_all_lengths_scales_the_given_cs_results():
    g = own_given("seed_base", fs_offset=1e-3, cs_offset=5e-4)
    k = 1.7
    s = analyse(g.design.scaled(k))
    for short in ("mean", "max", "least_gap", "margin"):
        a, b = getattr(g.backlash["given"], short), getattr(s.backlash["given"], short)
        a, b = (a.value, b.value) if hasattr(a, "value") else (a, b)
        assert b == pytest.approx(k * a, rel=1e-6, abs=1e-9), short
    assert SUMMARY_METRICS["least_gap"] == "least_gap_um"
