"""The contact basin's walls and the margin beyond them (MODEL.md §7) on synthetic gap curves.

Each curve is a function of the pose phi (deg here, radians to the code), in um, engaged on an interval
of poses; the contact basin is given. `least_gaps` runs as the engine runs it: a 121-pose grid over
[-90, 90] deg, the exact ends of engagement, zoomed local minima.
"""
import math

import numpy as np
import pytest

from hdopt.engine.backlash import GAP_KINDS, contact_walls, least_gaps

TOL_UM = 1.0                                   # the default contact_tolerance_um
GRID = np.radians(np.linspace(-90.0, 90.0, 121))


def bump(p, at, width):
    return np.exp(-(((p - at) / width) ** 2))


# name: (gap in um of the pose in deg, engaged from, to (deg), basin (deg), margin (um), its pose (deg), walls)
CURVES = {
    # the highest hump first, then a dip beyond it
    "dip_after_highest_hump": (lambda p: np.where(p >= 0, 10 * bump(p, 25, 8) - 4 * bump(p, 42, 3), 0.005 * p * p),
                               -60, 55, (-1, 1)),
    # a lower hump, a dip, then the highest hump: the dip lies beyond the first wall and must be found
    "dip_before_highest_hump": (lambda p: np.where(p >= 0, 3 * bump(p, 12, 4) - 2 * bump(p, 20, 2)
                                                   + 10 * bump(p, 35, 6), 0.005 * p * p), -60, 50, (-1, 1)),
    # rising all the way to the end of engagement on both sides: the ends are the walls, and count
    "rising_to_the_ends": (lambda p: 0.004 * p * p, -44.2, 50.3, (-1, 1)),
    # the exit side never rises 1 um above the basin: it is all basin, and its dip counts
    "side_never_rises": (lambda p: np.where(p >= 0, 0.5 * (1 - np.exp(-p / 10)) - 0.7 * bump(p, 30, 3),
                                            0.005 * p * p), -50, 50, (-1, 1)),
    # wiggles of 0.3 um in and beside the basin are no walls; the wall is the hump at 22 deg
    "wiggles_in_the_basin": (lambda p: np.where(np.abs(p) < 6, 0.3 * np.sin(2.5 * p) ** 2, 0.0)
                             + np.where(p >= 0, 8 * bump(p, 22, 9) - 3 * bump(p, 50, 5), 0.005 * p * p),
                             -50, 48.7, (-1, 1)),
}


def _functions(names):
    """gap(rows, x), overlap(rows, x) in mm and radians for the curves `names`, a row each."""
    fns = [CURVES[n][0] for n in names]
    lo = np.radians([CURVES[n][1] for n in names])
    hi = np.radians([CURVES[n][2] for n in names])

    def overlap(rows, x):
        return np.minimum(x - lo[rows], hi[rows] - x)

    def gap(rows, x):
        p = np.degrees(x)
        v = np.array([fns[r](pp) for r, pp in zip(np.atleast_1d(rows), np.atleast_1d(p))], dtype=float) * 1e-3
        return np.where(overlap(rows, x) >= 0.0, v, np.nan)

    return gap, overlap


def _run(names):
    gap, overlap = _functions(names)
    rows = np.repeat(np.arange(len(names)), len(GRID))
    curve = gap(rows, np.tile(GRID, len(names))).reshape(len(names), len(GRID))
    basin = np.radians([CURVES[n][3] for n in names])
    return least_gaps(GRID, curve, basin, TOL_UM * 1e-3, gap, overlap, gap)


def _dense_min(name, lo_deg, hi_deg):
    """The least of a curve over [lo, hi] deg (within its engagement), by a dense sweep: (um, deg)."""
    f, a, b, _ = CURVES[name]
    p = np.linspace(max(lo_deg, a), min(hi_deg, b), 2_000_001)
    v = f(p)
    i = int(np.argmin(v))
    return float(v[i]), float(p[i])


NAMES = list(CURVES)


@pytest.fixture(scope="module")
def result():
    return _run(NAMES)           # every curve in one batch: each row must come out as on its own


def _row(result, name):
    i = NAMES.index(name)
    return {"margin": result.margin[i] * 1e3, "at": math.degrees(result.margin_phi1[i]),
            "kind": GAP_KINDS[result.margin_kind[i]], "walls": np.degrees(result.walls[i]),
            "least": result.least[i] * 1e3}


def test_a_dip_after_the_highest_hump(result):
    r = _row(result, "dip_after_highest_hump")
    want, at = _dense_min("dip_after_highest_hump", 25, 55)
    assert r["margin"] == pytest.approx(want, abs=1e-6) and r["at"] == pytest.approx(at, abs=1e-3)
    assert r["kind"] == "zoom" and want < -3.8
    assert r["walls"][1] == pytest.approx(25.5, abs=1.6)          # the grid pose at the hump
    assert r["walls"][0] == pytest.approx(-60.0, abs=1e-6)        # the entry side rises into its end


def test_a_dip_before_the_highest_hump_is_found(result):
    r = _row(result, "dip_before_highest_hump")
    want, at = _dense_min("dip_before_highest_hump", 15, 30)
    assert want < -1.8 and at == pytest.approx(20.0, abs=0.5)
    assert r["margin"] == pytest.approx(want, abs=1e-6) and r["at"] == pytest.approx(at, abs=1e-3)
    assert r["walls"][1] < 15.0                                   # the first hump, not the highest
    # beyond the highest hump the gap falls to ~0 at the end of engagement: not the margin's answer
    assert _dense_min("dip_before_highest_hump", 40, 50)[0] > want + 1.5


def test_a_gap_rising_to_the_end_of_engagement_counts_the_end(result):
    r = _row(result, "rising_to_the_ends")
    assert r["kind"] == "edge"
    assert r["margin"] == pytest.approx(0.004 * 44.2 ** 2, abs=1e-6) and r["at"] == pytest.approx(-44.2, abs=1e-6)
    assert r["walls"] == pytest.approx([-44.2, 50.3], abs=1e-6)
    assert r["least"] == pytest.approx(0.0, abs=1e-9)             # the basin itself


def test_a_side_that_never_rises_by_the_tolerance_counts_whole(result):
    r = _row(result, "side_never_rises")
    want, at = _dense_min("side_never_rises", 0, 50)
    assert -0.3 < want < -0.1                                     # a dip that never left the tolerance band
    assert np.isnan(r["walls"][1]) and r["walls"][0] == pytest.approx(-50.0, abs=1e-6)
    assert r["margin"] == pytest.approx(want, abs=1e-6) and r["at"] == pytest.approx(at, abs=1e-3)


def test_wiggles_inside_the_basin_are_ignored(result):
    r = _row(result, "wiggles_in_the_basin")
    assert r["walls"][1] == pytest.approx(22.0, abs=1.6)          # the hump, not a wiggle of 0.3 um
    want = float(CURVES["wiggles_in_the_basin"][0](np.array(48.7)))
    assert r["kind"] == "edge" and r["at"] == pytest.approx(48.7, abs=1e-6)
    assert r["margin"] == pytest.approx(want, abs=1e-6) and want < -2.0
    assert r["least"] == pytest.approx(want, abs=1e-6)


@pytest.mark.parametrize("name", NAMES)
def test_each_curve_alone_gives_its_row_of_the_batch(result, name):
    alone = _run([name])
    i = NAMES.index(name)
    for f in ("margin", "margin_phi1", "least", "least_phi1", "g0"):
        assert getattr(alone, f)[0] == getattr(result, f)[i]
    assert np.array_equal(alone.walls[0], result.walls[i], equal_nan=True)


def test_margin_is_never_below_the_least_gap(result):
    assert np.all(result.margin >= result.least)


def test_an_end_of_engagement_is_a_wall_only_where_the_gap_rises_into_it():
    """contact_walls alone: a curve falling into its end has its wall at the hump before, one rising into
    it at the end itself; a break in engagement ends a run (no local maximum across it)."""
    grid = np.radians(np.linspace(-10.0, 10.0, 11))              # 2 deg steps
    basin = np.radians([[-0.5, 0.5]] * 3)
    g0 = np.zeros(3)
    nan = np.nan
    curve = np.array([[5, 4, 3, 2, 1, 0, 2, 4, 3, nan, nan],     # exit: hump at 4 deg, falls to the end
                      [5, 4, 3, 2, 1, 0, 1, 2, 3, nan, nan],     # exit: rises into the end
                      [nan, 2, 1, 0.5, 0.2, 0, 0.5, nan, 3, 2, 1]]) * 1e-3   # exit: a break, then a run falling
    ex, ei = np.array([0, 1, 2, 2, 2]), np.array([8, 8, 0, 6, 7])
    x = np.radians([7.0, 7.0, -9.0, 3.0, 5.0])
    ge = np.array([2.5, 3.5, 2.5, 0.6, 3.5]) * 1e-3
    walls = np.degrees(contact_walls(grid, curve, ex, ei, x, ge, basin, g0, 1e-3))
    assert walls[0] == pytest.approx([-10.0, 4.0])
    assert walls[1] == pytest.approx([-10.0, 7.0])
    # the first run never rises 1 um (0.6 at its end); the next run starts at 3.5 um and falls: its start is
    # a local maximum (nothing before it in that run), so the wall
    assert walls[2] == pytest.approx([-9.0, 5.0])
