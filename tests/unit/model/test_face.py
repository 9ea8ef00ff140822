"""The face's geometry (`model.face.Face`) and the taper's rigid shift of the flexspline tooth (MODEL.md §12)."""
from dataclasses import replace
from types import SimpleNamespace

import numpy as np
import pytest

from hdopt.model.design import seed_base
from hdopt.model.face import Face
from hdopt.model.profile import SHIFTED, FlexsplineTooth
from hdopt.model.strength import root_strengths


def test_sections_evenly_spaced_edges_included_design_section_at_zero():
    f = Face(8.0, 5, 4.0, 35.0)
    assert f.z.tolist() == [-4.0, -2.0, 0.0, 2.0, 4.0]
    assert Face(8.0, 3, 2.0).z.tolist() == [-2.0, 2.0, 6.0]
    w0 = f.w0(0.32)
    assert w0 == pytest.approx(0.32 * (35.0 + f.z) / 35.0, rel=1e-15)
    assert w0[2] == 0.32                                   # the design section's w0, bit for bit
    assert Face(8.0, 5, 4.0, None).w0(0.32).tolist() == [0.32] * 5   # no coning


def test_sections_designs_carry_the_deflection_and_the_tapers_shift():
    d = seed_base()
    f = Face(8.0, 5, 4.0, 35.0, taper=0.5e-3)              # 0.5 um/mm
    s = f.sections(d)
    assert [x.fs_shift for x in s] == pytest.approx([-2e-3, -1e-3, 0.0, 1e-3, 2e-3], abs=1e-18)
    assert s[2] == replace(d, taper=0.5e-3)                # the design section is the design
    assert [x.deflection for x in s] == pytest.approx(f.w0(d.w0).tolist(), rel=1e-15)
    assert all(x.w0 == d.w0 for x in s)                     # each keeps the design section's w0, scaled
    assert [x.w0_scale for x in s] == pytest.approx((1.0 + f.z / 35.0).tolist(), rel=1e-15)


@pytest.mark.parametrize("kappa_z_um", [-2.0, 0.7, 3.0])
def test_taper_moves_the_flank_along_minus_y1_exactly(kappa_z_um):
    d = replace(seed_base(), rho_a=0.45, rho_f=0.45, fs_offset=0.5e-3)
    s = kappa_z_um * 1e-3
    t0, t = FlexsplineTooth.from_design(d), FlexsplineTooth.from_design(replace(d, fs_shift=s))
    for f in ("rho_a", "rho_f", "gamma", "psi_a", "psi_d", "l1", "l2", "l3", "r_m", "turns"):
        assert getattr(t, f) == getattr(t0, f), f
    for f in SHIFTED:
        assert getattr(t, f) == (getattr(t0, f)[0], getattr(t0, f)[1] - s), f
    u = np.linspace(0.0, t0.l3, 301)
    x0, y0, nx0, ny0 = t0.point_normal(u)
    x, y, nx, ny = t.point_normal(u)
    np.testing.assert_array_equal(x, x0)
    np.testing.assert_allclose(y, y0 - s, rtol=0, atol=1e-14)
    np.testing.assert_array_equal(nx, nx0)
    np.testing.assert_array_equal(ny, ny0)


def test_a_rigid_shift_keeps_the_root_index():
    d = seed_base()
    teeth = [FlexsplineTooth.from_design(replace(d, fs_shift=s)) for s in (0.0, 2e-3, -3e-3)]
    fields = {f: np.array([getattr(t, f) for t in teeth]) for f in ("rho_a", "rho_f", "gamma", "psi_a", "psi_d")}
    fields.update({f: tuple(np.array([getattr(t, f)[i] for t in teeth]) for i in (0, 1)) for f in ("O_a", "O_f")})
    r = root_strengths(SimpleNamespace(**fields), np.full(3, d.m))
    assert [x.index for x in r] == pytest.approx([r[0].index] * 3, rel=1e-12)
    assert [x.rule for x in r] == [r[0].rule] * 3
