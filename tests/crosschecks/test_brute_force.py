"""Independent cross-check: the brute-force implementation (support/brute.py) against the fast solver.

Agreement required by the foundation issue: contacts, conjugate profile and backlash within 0.5 µm,
on the seed's designs and on other gear sets.
"""
import math

import numpy as np
import pytest
from brute import BruteMesh, margin_beyond_walls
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
    # not the ends of the contact pieces: a contact exactly at the band's edge may be seen by one side only
    ends = [v for p in a.pieces for v in p.u_range]
    u = np.setdiff1d(np.unique(c.u), ends)[::3]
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


def test_backlash_least_gap_and_margin(pair):
    """Per pair, and over the path the least gap and the margin of MODEL.md §7 (`_check_path`)."""
    a, bm = pair
    # the conjugate CS to the band's edges (see `_check_path`)
    us, bphi, bx, by = bm.primary(np.linspace(0.0, a.tooth.l3, 241), refine=80)
    fitted = a.fitted_cs.polyline(1500) + (None,)
    for name, (cx, cy, cphi) in (("conjugate", (bx, by, bphi)), ("fitted", fitted)):
        res = a.backlash[name]
        p = res.pairs
        g_r = bm.gap_right(p.phi, cx, cy, cs_phi=cphi)
        g_l = bm.gap_right(-p.phi, cx, cy, cs_phi=cphi)
        e = p.engaged & np.isfinite(g_r) & np.isfinite(g_l)
        assert e.sum() >= p.engaged.sum() - 1            # engagement may differ at the very edge
        assert np.max(np.abs(g_r[e] + g_l[e] - p.backlash[e])) < TOL_MM
        assert np.max(np.abs(g_r[e] - p.gap_right[e])) < TOL_MM
        _check_path(a, bm, res, (cx, cy, cphi), (bphi.min(), bphi.max()))


MARGIN_TOL_MM = 0.3e-3


def _check_path(a, bm, res, cs, basin):
    """The least gap and the margin against the brute force's own: its gap on a dense pose grid against
    the CS (x, y, phi), its primary contacts' poses as the basin, its walk to the walls
    (`brute.margin_beyond_walls`), within 0.3 um. The brute conjugate CS must reach the band's edges
    (primary(..., refine=)): an end of engagement the gap rises into is often the wall and the margin, and
    there a CS that stops one flank sample short engages ~0.03 deg less long."""
    phi = np.linspace(-math.pi / 2, math.pi / 2, 6001)
    g = bm.gap_right(phi, *cs[:2], n_flank=801, cs_phi=cs[2])
    assert np.nanmin(g) == pytest.approx(res.least_gap.value, abs=MARGIN_TOL_MM)
    margin, at = margin_beyond_walls(phi, g, basin, a.numerics.contact_tolerance)
    assert margin == pytest.approx(res.margin.value, abs=MARGIN_TOL_MM), (margin, at)
    if margin < -MARGIN_TOL_MM:                 # a clear interference: the same place (or its mirror)
        assert min(abs(at - res.margin.phi), abs(at + res.margin.phi)) < math.radians(0.5)


def _random_designs(n=6, seed=11):
    """Designs across the optimisation bounds (rho 0.45-0.85 mm at m 0.32, gamma 7-16 deg), other gear sets."""
    from dataclasses import replace

    from hdopt.model.design import seed_base
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(n):
        m = float(rng.choice([0.25, 0.32, 0.5]))
        z_f, dz = int(rng.choice([100, 160, 200])), int(rng.choice([2, 4]))
        out.append(replace(seed_base(), m=m, z_f=z_f, z_c=z_f + dz, w0=rng.uniform(0.9, 1.1) * m * dz / 2,
                           rho_a=rng.uniform(0.45, 0.85) * m / 0.32, rho_f=rng.uniform(0.45, 0.85) * m / 0.32,
                           gamma=math.radians(rng.uniform(7, 16))))
    return out


@pytest.mark.parametrize("design", _random_designs(), ids=lambda d: f"m{d.m}-z{d.z_f}+{d.z_c - d.z_f}")
def test_random_designs_agree_with_the_brute_force(design):
    from hdopt.engine.analysis import analyse
    a = analyse(design)
    bm = BruteMesh(design, a.tooth)
    c = a.contacts
    u = np.unique(c.u)[::8]
    brute = bm.contacts(u)
    bu = np.array([b[0] for b in brute])
    bxy = np.array([(b[2], b[3]) for b in brute]).reshape(-1, 2)
    # a contact exactly on the band's edge (a piece's end) may fall either side of it in the brute force
    R = np.hypot(c.x2, c.y2)
    sel = np.isin(c.u, u) & (np.min(np.abs(R[:, None] - np.array(design.band)[None, :]), axis=1) > 1e-6)
    found = [np.hypot(*(bxy[bu == uu] - (x, y)).T).min() for uu, x, y in zip(c.u[sel], c.x2[sel], c.y2[sel])
             if np.any(bu == uu)]
    assert len(found) >= 0.97 * sel.sum()
    assert max(found) < TOL_MM
    _, bphi, bx, by = bm.primary(np.linspace(0.0, a.tooth.l3, 481), refine=40)
    fitted = a.fitted_cs.polyline(1500) + (None,) if a.fitted_cs else (None, None, None)
    for name, (cx, cy, cphi) in (("conjugate", (bx, by, bphi)), ("fitted", fitted)):
        if cx is None:
            continue
        p = a.backlash[name].pairs
        g_r, g_l = bm.gap_right(p.phi, cx, cy, cs_phi=cphi), bm.gap_right(-p.phi, cx, cy, cs_phi=cphi)
        e = p.engaged & np.isfinite(g_r) & np.isfinite(g_l)
        assert e.sum() >= p.engaged.sum() - 1
        assert np.max(np.abs(g_r[e] + g_l[e] - p.backlash[e])) < TOL_MM
        _check_path(a, bm, a.backlash[name], (cx, cy, cphi), (bphi.min(), bphi.max()))


def test_zone_lengths_agree_with_the_brute_force(pair):
    """Conjugate and secondary lengths: the measure of flank points with >= 1, >= 2 brute contacts."""
    a, bm = pair
    u = np.linspace(0.0, a.tooth.l3, 401)
    counts = {}
    for uu, *_ in bm.contacts(u):
        counts[uu] = counts.get(uu, 0) + 1
    n = np.array([counts.get(uu, 0) for uu in u])
    du = u[1] - u[0]
    assert np.sum(n >= 1) * du == pytest.approx(a.zones.conjugate_length, abs=4 * du)
    assert np.sum(n >= 2) * du == pytest.approx(a.zones.secondary_length, abs=4 * du)


def test_the_brute_force_designs_have_clearances_and_interferences():
    """The margins the brute force checks above include both signs, clearly (hdopt's own numbers)."""
    from hdopt.engine.analysis import analyse

    margins = [cached_analysis(n).backlash[p].margin.value for n in DESIGNS for p in ("conjugate", "fitted")]
    margins += [analyse(d).backlash["fitted"].margin.value for d in _random_designs()]
    assert min(margins) < -1e-3 and max(margins) > 1e-3
