"""Whole-model properties: scaling every length by k, and the mirrored left flank's contacts."""
from dataclasses import replace

import numpy as np
import pytest

from conftest import DESIGNS, cached_analysis
from hdopt.engine.analysis import analyse

LENGTHS = ("conjugate_length_mm", "secondary_length_mm", "double_contact_length_mm")
PER_PROFILE_LENGTHS = ("backlash_max_um", "backlash_mean_um", "backlash_std_um", "interference_margin_um")


@pytest.mark.parametrize("name", ["seed_base", "other_gear_set"])
@pytest.mark.parametrize("k", [0.5, 3.0])
def test_scaling_all_lengths_scales_every_length_result(name, k):
    a = cached_analysis(name)
    # every length of the config, the contact tolerance included
    b = analyse(a.design.scaled(k), replace(a.numerics, contact_tolerance=k * a.numerics.contact_tolerance))
    ma, mb = a.metrics(), b.metrics()
    for key in LENGTHS:
        assert mb[key] == pytest.approx(k * ma[key], rel=1e-9, abs=1e-12)
    for seg in ("convex", "tangent", "concave"):
        assert mb["conjugate_length_by_segment_mm"][seg] == pytest.approx(
            k * ma["conjugate_length_by_segment_mm"][seg], rel=1e-9, abs=1e-12)
    for key in ("blank_zone_deg", "contact_poses_deg"):
        assert mb[key] == pytest.approx(ma[key], rel=1e-9, abs=1e-9)
    for prof in ("conjugate", "fitted"):
        for key in PER_PROFILE_LENGTHS:
            assert mb[prof][key] == pytest.approx(k * ma[prof][key], rel=1e-7, abs=1e-9)
        assert mb[prof]["interference_at_phi_deg"] == pytest.approx(ma[prof]["interference_at_phi_deg"], abs=1e-6)
        assert mb[prof]["engaged_pairs"] == ma[prof]["engaged_pairs"]
    fa, fb = a.fitted_summary(), b.fitted_summary()
    for arc in ("concave", "convex"):
        assert fb[arc]["radius"] == pytest.approx(k * fa[arc]["radius"], rel=1e-9)
        assert np.allclose(fb[arc]["centre"], np.multiply(k, fa[arc]["centre"]), rtol=1e-10, atol=1e-12)
    assert np.allclose(b.contacts.x2, k * a.contacts.x2, rtol=1e-10, atol=1e-12)
    assert np.allclose(b.contacts.phi, a.contacts.phi, atol=1e-12)


@pytest.mark.parametrize("name", DESIGNS)
def test_left_flank_contacts_mirror_the_right_flank(name):
    """The mirrored flank (x1 -> -x1, nx -> -nx) satisfies the conjugate condition at -phi1."""
    a = cached_analysis(name)
    c = a.contacts
    x, y, nx, ny = a.tooth.point_normal(c.u)
    k = a.wave.kinematics(-c.phi1)
    from hdopt.model.wave import to_s2, velocity_s1
    vx, vy = velocity_s1(k)
    f_left = (-nx) * (k.dbeta * y + vx) + ny * (vy - k.dbeta * (-x))
    assert np.max(np.abs(f_left)) < 1e-10
    X, Y = to_s2(k, -x, y)
    assert np.allclose(X, -c.x2, atol=1e-12) and np.allclose(Y, c.y2, atol=1e-12)
