"""Backlash (MODEL.md §7): reference values, the zero gap of the contacting flank, mirror symmetry."""
import math

import numpy as np
import pytest
from conftest import DESIGNS, cached_analysis
from gapmodel import GapModel

from hdopt.model.wave import to_s2


def _model(a, profile="conjugate"):
    table = a.conjugate_cs.table if profile == "conjugate" else a.fitted_cs.table
    return GapModel(a.tooth, a.wave, table, a.design.r_c, a.numerics.n_gap_flank)






@pytest.mark.parametrize("name", DESIGNS)
def test_contacting_flank_has_zero_gap_at_primary_contact_poses(name):
    a = cached_analysis(name, n_flank=481)       # the conjugate CS a polyline through its points: a fine one
    model = _model(a)
    prim = a.contacts.branch == 1
    phi1 = a.contacts.phi1[prim][::5]
    gap = model.gap(phi1) * 1e3
    # the contact point itself is on both flanks: the gap can never be positive there
    assert np.all(gap <= 1e-3)
    # and where nothing else of the tooth overlaps the CS, it is zero
    assert np.median(np.abs(gap)) < 1e-3
    assert np.mean(np.abs(gap) < 1e-3) > 0.8


@pytest.mark.parametrize("name", DESIGNS)
def test_left_flank_is_the_mirrored_right_flank(name):
    """gap_L(phi), computed on the mirrored left flank against the mirrored CS, equals gap_R(-phi)."""
    a = cached_analysis(name)
    model = _model(a, "fitted")
    phi1 = np.linspace(-1.0, 1.0, 41)
    k = a.wave.kinematics(phi1[:, None])
    x1, y1 = a.tooth.point(np.linspace(0.0, a.tooth.l3, 6001))
    X, Y = to_s2(k, -x1[None, :], y1[None, :])                   # left flank: x1 -> -x1, densely
    R, th = np.hypot(X, Y), np.arctan2(X, Y)
    cs = model.cs
    inside = (R >= cs.R[0]) & (R <= cs.R[-1])
    # the left CS flank is at -theta_CS(R); the left gap is the rotation the other way
    d = np.where(inside, th - (-cs.theta_at(R)), np.inf)
    gap_l = np.where(np.isfinite(d.min(axis=1)), d.min(axis=1) * a.design.r_c, np.nan)
    gap_r_mirror = model.gap(-phi1)
    both = np.isfinite(gap_l) & np.isfinite(gap_r_mirror)
    assert both.sum() > 10
    # the explicit left flank uses dense samples only (no edge or parabola refinement): within 0.02 um
    assert np.max(np.abs(gap_l[both] - gap_r_mirror[both])) * 1e3 < 0.02
    assert np.array_equal(np.isfinite(gap_l), np.isfinite(gap_r_mirror))


def test_pairs_are_the_poses_of_teeth(seed_analysis):
    p = seed_analysis.backlash["fitted"].pairs
    d = seed_analysis.design
    assert np.allclose(p.phi, np.arange(d.z_f // 4 + 1) * 2 * math.pi / d.z_f)
    e = p.engaged
    assert np.allclose(p.backlash[e], p.gap_left[e] + p.gap_right[e])
    assert np.all(np.isnan(p.backlash[~e]))




@pytest.mark.parametrize("name", DESIGNS)
def test_margin_is_the_least_gap_beyond_the_walls(name):
    """On a dense sweep of the exact gap: the basin is the primary contacts' poses, each wall a pose at or
    beyond the basin where the gap stands >= 1 um above the basin's least gap, and nothing beyond the walls
    lies below the margin (to 0.002 um)."""
    a = cached_analysis(name)
    b = a.backlash["fitted"]
    prim = a.contacts.phi[a.contacts.branch == 1]
    assert b.basin == pytest.approx((prim.min(), prim.max()), abs=1e-12)
    assert b.least_gap.value <= b.margin.value
    model = _model(a, "fitted")
    phi = np.linspace(-math.pi / 2, math.pi / 2, 20001)
    g = model.gap(a.wave.phi1_of_phi(phi))
    lo, hi = b.walls
    assert np.isnan(lo) or lo < b.basin[0]
    assert np.isnan(hi) or hi > b.basin[1]
    walls = np.array([w for w in b.walls if np.isfinite(w)])
    g_walls = model.gap(a.wave.phi1_of_phi(walls))
    assert np.all(g_walls >= b.g0 + a.numerics.contact_tolerance - 1e-12)
    beyond = ((phi <= (b.basin[1] if np.isnan(lo) else lo)) | (phi >= (b.basin[0] if np.isnan(hi) else hi)))
    # the sweep beyond the walls, and the walls themselves (an end of engagement may be one)
    least_beyond = np.nanmin(np.r_[g[beyond], g_walls])
    assert least_beyond >= b.margin.value - 2e-6
    assert least_beyond <= b.margin.value + 2e-4           # and the sweep comes within its spacing


# -- the exact gap against the fitted CS (backlash.fitted_gap) ----------------------------------------------------
def _fitted(name):
    a = cached_analysis(name)
    return a, a.fitted_cs.table




@pytest.mark.parametrize("name", DESIGNS)
def test_exact_gap_active_point_is_on_the_flank_and_gives_the_gap(name):
    """The reported flank point u (segment seg) of the least gap, put through the model's own formulas,
    gives the gap; a crossing of the span's end lies on that end."""
    from hdopt.model.gap import fitted_gap

    a, table = _fitted(name)
    phi1 = np.linspace(-1.5, 1.5, 301)
    kin = a.wave.kinematics(phi1)
    ex = fitted_gap(a.tooth, kin, table.constants, table.r_tangent, *table.span)
    e = ex["engaged"]
    assert e.sum() > 100
    assert np.all((ex["u"][e] >= 0.0) & (ex["u"][e] <= a.tooth.l3))
    assert np.array_equal(a.tooth.segment_index(ex["u"][e]), ex["seg"][e]) or np.all(
        np.isin(ex["u"][e][a.tooth.segment_index(ex["u"][e]) != ex["seg"][e]], (a.tooth.l1, a.tooth.l2)))
    x1, y1 = a.tooth.point(ex["u"][e])
    x2, y2 = to_s2(a.wave.kinematics(phi1[e]), x1, y1)
    R = np.hypot(x2, y2)
    g = table.theta_at(R) - np.arctan2(x2, y2)
    assert np.max(np.abs(g - ex["gap"][e])) < 1e-12
    lo, hi = table.span
    for kind, edge in ((1, lo), (2, hi)):
        m = ex["kind"][e] == kind
        assert np.all(np.abs(R[m] - edge) < 1e-9)


@pytest.mark.parametrize("name", DESIGNS)
def test_exact_gap_slope_and_overlap(name):
    """d gap/d phi1 of the active point against central differences, where the active point does not jump
    within the step; backlash.fitted_overlap, the cheap span, equals the gap's."""
    from hdopt.model.gap import fitted_gap, fitted_overlap

    a, table = _fitted(name)

    def f(p):
        return fitted_gap(a.tooth, a.wave.kinematics(p), table.constants, table.r_tangent, *table.span)

    phi1, h = np.linspace(-1.5, 1.5, 401), 1e-6
    r0, rp, rm = f(phi1), f(phi1 + h), f(phi1 - h)
    fd = (rp["gap"] - rm["gap"]) / (2.0 * h)
    steady = (rp["seg"] == rm["seg"]) & (rp["kind"] == rm["kind"]) & (np.abs(rp["u"] - rm["u"]) < 1e-4) & np.isfinite(fd)
    assert steady.sum() > 100
    err = np.abs(r0["slope"][steady] - fd[steady]) / np.maximum(np.abs(fd[steady]), 1e-3)
    assert err.max() < 2e-5
    ov = fitted_overlap(a.tooth, a.wave.kinematics(phi1), *table.span)
    assert np.max(np.abs(ov - r0["overlap"])) < 1e-12


@pytest.mark.parametrize("name", DESIGNS)
def test_exact_gap_of_a_few_poses_is_that_of_the_screened_many(name):
    """A root finder's round - fewer than EXACT_SCREEN poses, the gap and its slope only - works out every
    pose without the screen; each pose's gap and slope are bit for bit those of the same pose among many
    (screened), NaN at the same poses (not engaged)."""
    from hdopt.model.gap import EXACT_SCREEN, fitted_gap

    a, table = _fitted(name)

    def f(p):
        return fitted_gap(a.tooth, a.wave.kinematics(p), table.constants, table.r_tangent, *table.span,
                          keys=("gap", "slope"))

    phi1 = np.linspace(-1.5, 1.5, 4 * EXACT_SCREEN + 1)
    many = f(phi1)
    engaged = np.isfinite(many["gap"])
    assert 0 < engaged.sum() < len(phi1)                  # both kinds of pose among them
    for part in np.array_split(np.arange(len(phi1)), 4 * EXACT_SCREEN // 7):
        few = f(phi1[part])
        for k in ("gap", "slope"):
            np.testing.assert_array_equal(few[k], many[k][part])


def test_pair_statistics_are_those_of_the_engaged_pairs():
    """`backlash.pair_stats`: each row's max, mean, (population) std and cv over its engaged pairs only, and the
    mean and max of its engaged pairs in the working zone, as numpy gives them for those pairs; NaN for a
    row with none (a row with engaged pairs but none in the working zone: NaN for those two only)."""
    from hdopt.engine.backlash import PAIR_STATS, pair_stats

    rng = np.random.default_rng(2)
    B = rng.normal(70.0, 3.0, (50, 41)) * 1e-3
    engaged = rng.random((50, 41)) < 0.6
    engaged[3] = False
    engaged[4] = False
    engaged[4, 7] = True
    engaged[5, :9] = False
    B = np.where(engaged, B, np.nan)
    working = np.arange(41) <= 8
    got = pair_stats(B, engaged, working)
    assert got.shape == (50, len(PAIR_STATS))
    for r in range(50):
        e = B[r][engaged[r]]
        if e.size == 0:
            assert np.all(np.isnan(got[r]))
            continue
        w = B[r][engaged[r] & working]
        assert got[r, :4] == pytest.approx([e.max(), e.mean(), e.std(), e.std() / e.mean()], rel=1e-13, abs=1e-18)
        if w.size:
            assert got[r, 4:] == pytest.approx([w.mean(), w.max()], rel=1e-13)
        else:
            assert np.all(np.isnan(got[r, 4:]))
    assert got[4, 2] == 0.0 and got[4, 3] == 0.0 and got[4, 4] == got[4, 5] == got[4, 1]   # one pair, pair 7
    assert np.all(np.isnan(got[5, 4:])) and np.all(np.isfinite(got[5, :4]))
