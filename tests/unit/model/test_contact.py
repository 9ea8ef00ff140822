"""Contacts and zones (MODEL.md §5): the closed forms, the conjugate condition, branches, the band."""
import math

import numpy as np
import pytest
from conftest import DESIGNS, cached_analysis

from hdopt.model.contact import conjugate_residual, segment_contact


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




def test_closed_form_root_per_segment(seed_analysis):
    a = seed_analysis
    phi1 = np.linspace(-0.05, 0.8, 300)
    t = a.tooth
    kin = a.wave.kinematics(phi1, pose=False)
    for seg, (lo, hi) in enumerate(((0, t.l1), (t.l1, t.l2), (t.l2, t.l3))):
        mid = (0.5 * (t.gamma + t.psi_a), None, 0.5 * (t.gamma + t.psi_d))[seg]     # the arc's middle angle
        with np.errstate(divide="ignore", invalid="ignore"):
            u, _, _ = segment_contact(seg, t, kin, mid)
        on = (u > lo) & (u < hi)
        assert on.any()
        assert np.max(np.abs(conjugate_residual(a.tooth, a.wave, u[on], phi1[on]))) < 1e-12


def test_branches_are_ordered_by_pose(seed_analysis):
    c = seed_analysis.contacts
    for uu in np.unique(c.u)[::7]:
        m = c.u == uu
        assert list(c.branch[m]) == list(range(1, m.sum() + 1))
        assert np.all(np.diff(c.phi[m]) > 0)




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


