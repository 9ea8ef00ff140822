"""Contacts and zones (MODEL.md §5): the closed forms, the conjugate condition, branches, the band."""
import math

import numpy as np
import pytest

from conftest import DESIGNS, cached_analysis
from hdopt.model.contact import contact_on_segment, conjugate_residual
from hdopt.model.wave import to_s2


@pytest.mark.parametrize("name", DESIGNS)
def test_every_contact_satisfies_the_condition_and_lies_in_the_band(name):
    a = cached_analysis(name)
    c = a.contacts
    assert len(c.u) > 50
    assert np.max(np.abs(conjugate_residual(a.tooth, a.wave, c.u, c.phi1))) < 1e-10
    R = np.hypot(c.x2, c.y2)
    lo, hi = a.design.band
    assert np.all((R >= lo - 1e-10) & (R <= hi + 1e-10))
    assert np.all((c.phi >= -math.pi / 2 - 1e-12) & (c.phi <= math.pi / 2 + 1e-12))


def test_closed_form_condition_equals_finite_difference_of_the_motion(seed_analysis):
    a = seed_analysis
    rng = np.random.default_rng(3)
    u = rng.uniform(0, a.tooth.l3, 200)
    phi1 = rng.uniform(-1.5, 1.5, 200)
    x, y, nx, ny = a.tooth.point_normal(u)
    h = 1e-6
    kp, km, k = a.wave.kinematics(phi1 + h), a.wave.kinematics(phi1 - h), a.wave.kinematics(phi1)
    (xp, yp), (xm, ym) = to_s2(kp, x, y), to_s2(km, x, y)
    vx, vy = (xp - xm) / (2 * h), (yp - ym) / (2 * h)
    # the normal turned into S2, then back: f = n1 . W21^T dr2/dphi1
    cb, sb = np.cos(k.beta), np.sin(k.beta)
    n2x, n2y = cb * nx + sb * ny, -sb * nx + cb * ny
    assert np.allclose(conjugate_residual(a.tooth, a.wave, u, phi1), n2x * vx + n2y * vy, atol=1e-8)


def test_closed_form_root_per_segment(seed_analysis):
    a = seed_analysis
    phi1 = np.linspace(-0.05, 0.8, 300)
    for seg, (lo, hi) in enumerate(((0, a.tooth.l1), (a.tooth.l1, a.tooth.l2), (a.tooth.l2, a.tooth.l3))):
        u, _, _ = contact_on_segment(a.tooth, a.wave, seg, phi1)
        on = (u > lo) & (u < hi)
        assert on.any()
        assert np.max(np.abs(conjugate_residual(a.tooth, a.wave, u[on], phi1[on]))) < 1e-12


def test_branches_are_ordered_by_pose(seed_analysis):
    c = seed_analysis.contacts
    for uu in np.unique(c.u)[::7]:
        m = c.u == uu
        assert list(c.branch[m]) == list(range(1, m.sum() + 1))
        assert np.all(np.diff(c.phi[m]) > 0)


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


@pytest.mark.parametrize("name", DESIGNS)
def test_zone_lengths_are_consistent(name):
    a = cached_analysis(name)
    z, t = a.zones, a.tooth
    seg_len = (t.l1, t.l2 - t.l1, t.l3 - t.l2)
    for got, full in zip(z.by_segment, seg_len):
        assert -1e-15 <= got <= full + 1e-12
    assert z.secondary_length <= z.conjugate_length + 1e-15
    assert 0.0 <= a.double_contact_length <= z.secondary_length + 1e-12
    # the reported contacts cover the conjugate zone: the measure of flank points with a contact
    u = np.unique(a.contacts.u)
    grid = np.unique(np.r_[np.linspace(0, t.l3, a.numerics.n_flank), t.l1, t.l2])
    covered = np.isin(grid, u)
    approx = covered.mean() * t.l3
    assert approx == pytest.approx(z.conjugate_length, abs=3 * t.l3 / a.numerics.n_flank)


def test_secondary_contacts_carry_no_load_on_the_base_design(seed_analysis, reference):
    # the seed's secondary roots lie 4..27 um off the conjugate CS (reference: 4.28..26.85 um)
    d = seed_analysis.secondary_distance * 1e3
    lo, hi = reference["numerics"]["secondary_dist_um"]
    assert d.min() == pytest.approx(lo, abs=0.05)
    assert d.max() == pytest.approx(hi, abs=0.1)
    assert seed_analysis.double_contact_length == 0.0
