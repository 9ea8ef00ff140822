"""`hdopt export --dxf`: read back with ezdxf; the flexspline arcs have the exact radii and end points."""
import math
import subprocess
import sys

import ezdxf
import numpy as np
import pytest

from conftest import REPO, cached_analysis


def _arc_ends(e):
    c, r = e.dxf.center, e.dxf.radius
    a0, a1 = math.radians(e.dxf.start_angle), math.radians(e.dxf.end_angle)
    return [(c.x + r * math.cos(a), c.y + r * math.sin(a)) for a in (a0, a1)]


@pytest.fixture(scope="module")
def dxf(tmp_path_factory):
    path = tmp_path_factory.mktemp("dxf") / "seed.dxf"
    r = subprocess.run([sys.executable, "-m", "hdopt.cli", "export", str(REPO / "configs" / "seed_base.yaml"),
                        "--dxf", str(path)], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    return ezdxf.readfile(path)


def test_layers_and_units(dxf):
    names = {layer.dxf.name for layer in dxf.layers}
    assert {"FS", "CS_CONJUGATE", "CS_FITTED"} <= names
    assert dxf.units == ezdxf.units.MM
    msp = dxf.modelspace()
    for layer in ("FS", "CS_CONJUGATE", "CS_FITTED"):
        assert len(msp.query(f'*[layer=="{layer}"]')) > 0


def test_fs_arcs_have_the_exact_radii_and_end_points(dxf):
    a = cached_analysis("seed_base")
    t = a.tooth
    sh = lambda p: np.array([p[0], p[1] + t.r_m])          # noqa: E731
    arcs = dxf.modelspace().query('ARC[layer=="FS"]')
    by_radius = {}
    for e in arcs:
        by_radius.setdefault(round(e.dxf.radius, 9), []).append(e)
    convex = [e for e in arcs if abs(e.dxf.radius - t.rho_a) < 1e-9 and abs(e.dxf.center.x - t.O_a[0]) < 1e-9]
    concave = [e for e in arcs if abs(e.dxf.radius - t.rho_f) < 1e-9 and abs(e.dxf.center.x - t.O_f[0]) < 1e-9]
    assert len(convex) == 1 and len(concave) == 1           # the right flank's arcs (the left ones mirrored)
    B, A = _arc_ends(convex[0])
    assert np.allclose(A, sh(t.A), atol=1e-9) and np.allclose(B, sh(t.B), atol=1e-9)
    C, D = _arc_ends(concave[0])
    assert np.allclose(C, sh(t.C), atol=1e-9) and np.allclose(D, sh(t.D), atol=1e-9)
    lines = dxf.modelspace().query('LINE[layer=="FS"]')
    assert any(np.allclose((l.dxf.start.x, l.dxf.start.y), sh(t.B), atol=1e-9)
               and np.allclose((l.dxf.end.x, l.dxf.end.y), sh(t.C), atol=1e-9) for l in lines)
    mirrored = [e for e in arcs if abs(e.dxf.radius - t.rho_a) < 1e-9 and abs(e.dxf.center.x + t.O_a[0]) < 1e-9]
    assert len(mirrored) == 1
    assert sorted(map(tuple, np.round(_arc_ends(mirrored[0]), 9))) == sorted(
        [tuple(np.round((-sh(t.A)[0], sh(t.A)[1]), 9)), tuple(np.round((-sh(t.B)[0], sh(t.B)[1]), 9))])


def test_fitted_arcs_are_the_fit(dxf):
    f = cached_analysis("seed_base").fitted_cs
    arcs = dxf.modelspace().query('ARC[layer=="CS_FITTED"]')
    for centre, radius in ((f.concave_centre, f.concave_radius), (f.convex_centre, f.convex_radius)):
        assert any(abs(e.dxf.radius - radius) < 1e-12 and abs(e.dxf.center.x - centre[0]) < 1e-12
                   and abs(e.dxf.center.y - centre[1]) < 1e-12 for e in arcs)


def test_conjugate_polyline_is_the_conjugate_profile(dxf):
    cs = cached_analysis("seed_base").conjugate_cs
    polys = dxf.modelspace().query('LWPOLYLINE[layer=="CS_CONJUGATE"]')
    right = [p for p in polys if p.get_points()[0][0] > 0]
    pts = np.array([(x, y) for x, y, *_ in right[0].get_points()])
    assert np.allclose(pts, np.c_[cs.x2, cs.y2], atol=1e-12)


def test_whole_gears(tmp_path):
    path = tmp_path / "all.dxf"
    r = subprocess.run([sys.executable, "-m", "hdopt.cli", "export", str(REPO / "configs" / "seed_base.yaml"),
                        "--dxf", str(path), "--teeth", "all"], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    msp = ezdxf.readfile(path).modelspace()
    assert len(msp.query('ARC[layer=="FS"]')) == 160 * 7
    assert len(msp.query('LWPOLYLINE[layer=="CS_CONJUGATE"]')) == 162 * 2
