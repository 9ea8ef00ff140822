"""The flexspline tooth (MODEL.md §3): reference values, geometry properties, named validity rules."""
import math
from dataclasses import replace

import numpy as np
import pytest

from hdopt.errors import InvalidDesign
from hdopt.model.design import seed_base
from hdopt.model.profile import FlexsplineTooth, first_crossing


@pytest.fixture(scope="module")
def tooth():
    return FlexsplineTooth.from_design(seed_base())




def test_construction(tooth):
    d = seed_base()
    c0 = (0.0, -d.r_m)
    assert math.hypot(tooth.A[0] - c0[0], tooth.A[1] - c0[1]) == pytest.approx(d.r_tip, abs=1e-12)
    assert math.hypot(tooth.D[0] - c0[0], tooth.D[1] - c0[1]) == pytest.approx(d.r_root, abs=1e-12)
    assert math.hypot(tooth.P[0], tooth.P[1] - c0[1]) == pytest.approx(d.r_f, abs=1e-12)
    assert tooth.l2 - tooth.l1 == pytest.approx((d.tb + d.tc) * d.m, abs=1e-15)
    # pitch-circle arc thickness = ks * pi * m
    assert 2 * d.r_f * math.atan2(tooth.P[0], tooth.P[1] + d.r_m) == pytest.approx(d.ks * math.pi * d.m, abs=1e-12)


def test_arc_length_parameter_and_normals(tooth):
    u = np.linspace(1e-6, tooth.l3 - 1e-6, 400)
    h = 1e-7
    x, y, nx, ny = tooth.point_normal(u)
    xp, yp = tooth.point(u + h)
    xm, ym = tooth.point(u - h)
    tx, ty = (xp - xm) / (2 * h), (yp - ym) / (2 * h)
    assert np.allclose(np.hypot(tx, ty), 1.0, atol=1e-6)          # u is arc length
    assert np.allclose(tx * nx + ty * ny, 0.0, atol=1e-6)         # n is normal
    assert np.all(tx * ny - ty * nx > 0)                          # and outward (to the right of descent)
    assert np.allclose(np.hypot(nx, ny), 1.0, atol=1e-14)


def test_segments_join_smoothly(tooth):
    for u0 in (tooth.l1, tooth.l2):
        a = tooth.point_normal(np.array([u0 - 1e-12, u0 + 1e-12]))
        assert np.allclose([v[0] for v in a], [v[1] for v in a], atol=1e-10)


def test_first_crossing_on_a_unit_circle():
    # circle of radius 1 about (0, 2): reaches |p| = 2.5 first at the angle where 2 sin(psi) = 1.25
    psi = first_crossing((0.0, 2.0), 1.0, +1.0, 2.5, 0.0)
    assert 2.0 * math.sin(psi) == pytest.approx((2.5 ** 2 - 4 - 1) / 2, abs=1e-14)
    assert first_crossing((0.0, 2.0), 1.0, +1.0, 3.5, 0.0) is None


@pytest.mark.parametrize("changes, rule", [
    ({"rho_a": 0.02}, "tip_not_reached"),
    ({"rho_f": 0.02}, "root_not_reached"),
    ({"ks": 0.1}, "tip_land_vanishes"),
    ({"gamma": math.radians(-60.0)}, "flanks_cross"),
    ({"tb": 0.7}, "tangent_beyond_tip"),
    ({"tc": 0.9}, "tangent_beyond_root"),
    ({"ks": 0.8}, "space_closed"),
    ({"rho_a": -0.1}, "radius_not_positive"),
    ({"gamma": math.radians(95.0)}, "gamma_out_of_range"),
])
def test_invalid_designs_name_their_rule(changes, rule):
    with pytest.raises(InvalidDesign) as info:
        FlexsplineTooth.from_design(replace(seed_base(), **changes))
    assert info.value.rule == rule
    assert rule in str(info.value)


def test_the_flank_check_of_many_teeth_gives_each_its_own_rule():
    """`flank_rules` checks all teeth at once (the engine's path); each tooth gets the rule, message and all,
    that its own check gives (`from_design`, a batch of one), valid and invalid teeth mixed."""
    from hdopt.model.profile import flank_rules

    rng = np.random.default_rng(0)
    designs, expected = [], []
    for _ in range(400):
        d = replace(seed_base(), rho_a=rng.uniform(0.05, 3.0), rho_f=rng.uniform(0.05, 3.0),
                    gamma=math.radians(rng.uniform(-30.0, 60.0)))
        try:
            FlexsplineTooth.from_design(d, check=False)
        except InvalidDesign:
            continue                                   # no tooth to check: its construction's rule
        designs.append(d)
        try:
            FlexsplineTooth.from_design(d)
            expected.append(None)
        except InvalidDesign as exc:
            expected.append((exc.rule, str(exc)))
    got = flank_rules([FlexsplineTooth.from_design(d, check=False) for d in designs], designs)
    assert [None if e is None else (e.rule, str(e)) for e in got] == expected
    rules = {e[0] for e in expected if e is not None}
    assert {"tip_land_vanishes", "space_closed"} <= rules and None in expected
