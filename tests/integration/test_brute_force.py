"""Independent cross-check: the brute-force implementation (tests/brute.py) against the fast solver.

Agreement required by the foundation issue: contacts, conjugate profile and backlash within 0.5 µm,
on the seed's designs and on other gear sets.
"""
import math

import numpy as np
import pytest

from brute import BruteMesh
from conftest import DESIGNS, cached_analysis

TOL_MM = 0.5e-3


@pytest.fixture(scope="module", params=list(DESIGNS))
def pair(request):
    a = cached_analysis(request.param)
    return a, BruteMesh(a.design, a.tooth)


def test_minor_axis(pair):
    a, bm = pair
    assert bm.b == pytest.approx(a.wave.b, abs=1e-10)


def test_contacts(pair):
    a, bm = pair
    c = a.contacts
    u = np.unique(c.u)[::9]
    brute = bm.contacts(u)
    assert brute, "the brute force found no contact"
    bu = np.array([b[0] for b in brute])
    bxy = np.array([(b[2], b[3]) for b in brute])
    bphi = np.array([b[1] for b in brute])
    fast = np.isin(c.u, u)
    # every fast contact has a brute one at the same u within 0.5 um, and the other way round
    worst = 0.0
    for uu, x2, y2, ph in zip(c.u[fast], c.x2[fast], c.y2[fast], c.phi[fast]):
        m = bu == uu
        assert m.any(), f"brute force misses the contact at u={uu}"
        d = np.hypot(*(bxy[m] - (x2, y2)).T)
        i = np.argmin(d)
        worst = max(worst, d[i])
        assert abs(bphi[m][i] - ph) < math.radians(0.01)
    assert worst < TOL_MM
    n_fast = np.array([np.sum(c.u == uu) for uu in u])
    n_brute = np.array([np.sum(bu == uu) for uu in u])
    # a contact exactly at the band's edge may be seen by one side only
    assert np.mean(n_fast == n_brute) > 0.97


def test_conjugate_profile(pair):
    a, bm = pair
    cs = a.conjugate_cs
    us, _, bx, by = bm.primary(np.unique(cs.u)[::4])
    pos = np.searchsorted(cs.u, us)
    assert np.all(cs.u[pos] == us)
    d = np.hypot(bx - cs.x2[pos], by - cs.y2[pos])
    assert d.max() < TOL_MM


def test_backlash(pair):
    a, bm = pair
    us, _, bx, by = bm.primary(np.linspace(0.0, a.tooth.l3, 241))
    fitted = a.fitted_cs.polyline(1500)
    for name, (cx, cy) in (("conjugate", (bx, by)), ("fitted", fitted)):
        res = a.backlash[name]
        p = res.pairs
        g_r = bm.gap_right(p.phi, cx, cy)
        g_l = bm.gap_right(-p.phi, cx, cy)
        e = p.engaged & np.isfinite(g_r) & np.isfinite(g_l)
        assert e.sum() >= p.engaged.sum() - 1            # engagement may differ at the very edge
        assert np.max(np.abs(g_r[e] + g_l[e] - p.backlash[e])) < TOL_MM
        assert np.max(np.abs(g_r[e] - p.gap_right[e])) < TOL_MM
        # interference margin: a dense pose sweep of the brute gap
        phi = np.linspace(-math.pi / 2, math.pi / 2, 6001)
        g = bm.gap_right(phi, cx, cy, n_flank=801)
        assert np.nanmin(g) == pytest.approx(res.margin, abs=TOL_MM)
