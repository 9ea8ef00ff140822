"""Against the independent implementation's results for the seed's base design (../shared/reference): a
second opinion, not the truth; its own error is about 0.02 um."""
import math

import pytest

from hdopt.model.design import seed_base
from hdopt.model.profile import FlexsplineTooth


def test_pairs_against_reference(seed_analysis, reference):
    ref = {(r["cs_profile"], r["j"]): r for r in reference["backlash"]}
    for name in ("conjugate", "fitted"):
        p = seed_analysis.backlash[name].pairs
        assert len(p.phi) == 41
        for j in range(41):
            r = ref[(name, j)]
            assert bool(p.engaged[j]) == r["engaged"]
            if r["engaged"]:
                # reference's own error <= 0.02 um; the profiles are sampled a little differently
                assert p.backlash[j] * 1e3 == pytest.approx(r["backlash_um"], abs=0.05)
                assert p.gap_right[j] * 1e3 == pytest.approx(r["gap_right_um"], abs=0.05)


def test_summary_against_reference(seed_analysis, reference):
    m = seed_analysis.metrics()
    for name in ("conjugate", "fitted"):
        for key in ("backlash_max_um", "backlash_mean_um", "backlash_std_um", "interference_margin_um",
                    "least_gap_um"):
            assert m[name][key] == pytest.approx(reference["metrics"][name][key], abs=0.01)
        for key in ("interference_at_phi_deg", "least_gap_at_phi_deg"):
            assert m[name][key] == pytest.approx(reference["metrics"][name][key], abs=0.01)
        assert m[name]["engaged_pairs"] == reference["metrics"][name]["engaged_pairs"]


@pytest.fixture(scope="module")
def tooth():
    return FlexsplineTooth.from_design(seed_base())


def test_reference_points(tooth, reference):
    # the reference prints 9 decimals: agreement to 1e-9 mm
    f = reference["flank"]
    for name in ("A", "B", "C", "D"):
        assert getattr(tooth, name) == pytest.approx(tuple(f[name]), abs=1e-9)
    for name in ("l1", "l2", "l3"):
        assert getattr(tooth, name) == pytest.approx(f[name], abs=1e-9)


def test_base_design_zones_against_reference(seed_analysis, reference):
    # reference: dense grids, its own error <= 0.3 um in lengths; the contract allows 1 % of the flank
    m, r = seed_analysis.metrics(), reference["metrics"]
    flank = reference["flank"]["length_mm"]
    for key in ("conjugate_length_mm", "secondary_length_mm", "double_contact_length_mm"):
        assert m[key] == pytest.approx(r[key], abs=0.001 * flank)
    for seg in ("convex", "tangent", "concave"):
        assert m["conjugate_length_by_segment_mm"][seg] == pytest.approx(
            r["conjugate_length_by_segment_mm"][seg], abs=0.001 * flank)
    assert m["blank_zone_deg"] == pytest.approx(r["blank_zone_deg"], abs=0.02)
    assert m["contact_poses_deg"] == pytest.approx(r["contact_poses_deg"], abs=0.02)


def test_secondary_contacts_carry_no_load_on_the_base_design(seed_analysis, reference):
    # the seed's secondary roots lie 4..27 um off the conjugate CS (reference: 4.28..26.85 um)
    d = seed_analysis.secondary_distance * 1e3
    lo, hi = reference["numerics"]["secondary_dist_um"]
    assert d.min() == pytest.approx(lo, abs=0.05)
    assert d.max() == pytest.approx(hi, abs=0.1)
    assert seed_analysis.double_contact_length == 0.0


def test_fitted_profile_against_reference(seed_analysis, reference):
    f, r = seed_analysis.fitted_cs, reference["fitted_cs"]
    for arc, rad, centre in (("concave", f.concave_radius, f.concave_centre),
                             ("convex", f.convex_radius, f.convex_centre)):
        assert rad == pytest.approx(r[arc]["radius"], rel=1e-4)
        assert math.dist(centre, r[arc]["centre"]) < 0.2e-3
    assert f.max_dev * 1e3 == pytest.approx(r["max_dev_um"], abs=0.002)
