"""`hdopt export --dxf` with a face (MODEL.md §12): each section's flexspline tooth on its layer FS_Z<z>, moved
by its taper along -y1, and the one fixed CS once; read back with ezdxf."""
import subprocess
import sys

import ezdxf
import numpy as np
import pytest

from conftest import REPO
from hdopt.config import load_config
from hdopt.io.export import section_layer
from hdopt.model.profile import FlexsplineTooth

CONFIG = REPO / "configs" / "seed_face.yaml"
TAPER = 2.0                                            # um per mm: section z moved by 2e-3 z mm along -y1
LAYERS = ("FS_Z-4", "FS_Z-2", "FS_Z+0", "FS_Z+2", "FS_Z+4")


@pytest.fixture(scope="module")
def dxf(tmp_path_factory):
    path = tmp_path_factory.mktemp("dxf") / "face.dxf"
    r = subprocess.run([sys.executable, "-m", "hdopt.cli", "export", str(CONFIG), "--dxf", str(path),
                        "--set", f"face.taper_um_per_mm={TAPER}"], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    assert "FS_Z-4" in r.stdout and "CS_FITTED" in r.stdout
    return ezdxf.readfile(path)


def test_the_layer_names():
    assert [section_layer(z) for z in (-4.0, -0.0, 0.0, 2.5)] == ["FS_Z-4", "FS_Z+0", "FS_Z+0", "FS_Z+2.5"]


def test_a_layer_a_section_each_with_the_whole_tooth_and_one_cs(dxf):
    names = {layer.dxf.name for layer in dxf.layers}
    assert set(LAYERS) <= names
    msp = dxf.modelspace()
    assert not msp.query('*[layer=="CS_GIVEN"]')
    fs = msp.query('*[layer=="FS"]')
    for layer in LAYERS:
        sec = msp.query(f'*[layer=="{layer}"]')
        assert len(sec) == len(fs) == 9                   # 4 flank arcs, 2 tangents, the tip land, 2 root lands
        assert len(sec.query("ARC")) == 7 and len(sec.query("LINE")) == 2
    cs = msp.query('*[layer=="CS_FITTED"]')
    assert len(cs) == 9                                   # one CS tooth space, once


def test_the_shifted_tooth(dxf):
    cfg = load_config(CONFIG, [f"face.taper_um_per_mm={TAPER}"])
    t0 = FlexsplineTooth.from_design(cfg.design())
    msp = dxf.modelspace()
    for layer, z in zip(LAYERS, (-4.0, -2.0, 0.0, 2.0, 4.0)):
        arcs = [e for e in msp.query(f'ARC[layer=="{layer}"]') if abs(e.dxf.radius - t0.rho_a) < 1e-12]
        centres = [(e.dxf.center.x, e.dxf.center.y) for e in arcs]
        # the right flank's convex arc: O_a moved by -kappa z along y1, in the gear's frame (y1 + r_m)
        want = (t0.O_a[0], t0.O_a[1] + t0.r_m - TAPER * 1e-3 * z)
        assert any(np.allclose(c, want, atol=1e-12, rtol=0) for c in centres), (layer, centres)
        # its tip and root lands: about the gear centre moved with the tooth, the tip land through A
        lands = [e for e in msp.query(f'ARC[layer=="{layer}"]') if abs(e.dxf.center.x) < 1e-15]
        assert len(lands) == 3 and all(abs(e.dxf.center.y + TAPER * 1e-3 * z) < 1e-12 for e in lands), layer
        A = np.array([t0.A[0], t0.A[1] + t0.r_m - TAPER * 1e-3 * z])
        assert any(abs(np.hypot(*(A - (0.0, e.dxf.center.y))) - e.dxf.radius) < 1e-9 for e in lands), layer
