"""The face width (MODEL.md §12): each section against the one fixed CS equals `analyse` of that section
as a planar design with the CS given; MODEL.md §12's values; `hdopt analyse` with a face writes OUTPUTS.md's
files."""
import json
import math
import os
import subprocess
import sys

import numpy as np
import pandas as pd
import pytest

from hdopt.config import given_arcs, load_config
from hdopt.engine.analysis import analyse
from hdopt.workflows.face import SECTION_METRICS, analyse_face

from conftest import REPO

LIU = {"rho_a": 0.45, "rho_f": 0.45, "gamma_deg": 12.2}       # MODEL.md §12's design
FACE = {"width": 8.0, "sections": 5, "diaphragm_distance": 35.0, "design_section": 4.0}


def _config(face=FACE, flexspline=LIU, **sections):
    data = load_config(REPO / "configs" / "seed_base.yaml").as_dict()
    data["flexspline"].update(flexspline)
    data["face"] = dict(face)
    for k, v in sections.items():
        data[k] = {**data.get(k, {}), **v}
    return load_config(data)


def _planar(cfg, w0_coefficient, circles):
    """`analyse` of the config's design at w0* with circular.given = circles (no face)."""
    data = cfg.as_dict()
    data.pop("face")
    data["gear"]["w0_coefficient"] = w0_coefficient
    data["circular"].update(profile="given", given=given_arcs(circles), given_from=None)
    c = load_config(data)
    return analyse(c.design(), c.numerics()).values


def _close(a, b):
    return (math.isnan(a) and math.isnan(b)) or a == pytest.approx(b, rel=1e-9, abs=1e-12)


@pytest.fixture(scope="module")
def liu():
    return analyse_face(_config())


def test_each_section_is_analyse_at_its_w0_with_the_cs_given(liu):
    cfg = _config()
    for k, z in enumerate(liu.z):
        v = _planar(cfg, 1.0 * (35.0 + z) / 35.0, liu.circles)
        for m in SECTION_METRICS:
            prof = "given" if (m, "given") in v else None
            assert _close(liu.metrics[m][k], v[(m, prof)]), (k, m)


def test_without_coning_every_section_is_the_design_section():
    res = analyse_face(_config({**FACE, "diaphragm_distance": None}))
    v = _planar(_config(), 1.0, res.circles)
    for m in SECTION_METRICS:
        prof = "given" if (m, "given") in v else None
        for k in range(5):
            assert _close(res.metrics[m][k], v[(m, prof)]), (k, m)


def test_model_md_section_12_values(liu):
    assert liu.z.tolist() == [-4.0, -2.0, 0.0, 2.0, 4.0]
    np.testing.assert_allclose(liu.metrics["least_gap_um"][1:], [3.29, 0.00, -13.08, -27.82], atol=0.005)
    # the margins: hdopt's planar margin of this design is +17.129 um (MODEL.md says +17.11): each section's
    # margin is 0.02 um above MODEL.md's, the offset of the design section's itself
    np.testing.assert_allclose(liu.metrics["interference_margin_um"], [-5.88, 4.74, 17.11, 28.22, 39.14], atol=0.03)
    w = liu.worst()
    assert w["least_gap_um"][:2] == (pytest.approx(-27.82, abs=0.005), 4.0)
    assert w["interference_margin_um"][1] == -4.0


def test_the_taper_moves_the_sections_and_not_the_design_section(liu):
    res = analyse_face(_config({**FACE, "taper_um_per_mm": 2.0}))
    assert res.circles == liu.circles
    assert [a.design.fs_shift for a in res.analyses] == pytest.approx([-8e-3, -4e-3, 0.0, 4e-3, 8e-3])
    for m in SECTION_METRICS:
        assert _close(res.metrics[m][2], liu.metrics[m][2]), m
    # the open end's tooth moved toward the gear centre: less overlap there
    assert res.metrics["least_gap_um"][4] > liu.metrics["least_gap_um"][4] + 1.0


def test_analyse_with_a_face_writes_the_files(tmp_path):
    out = tmp_path / "face"
    env = {**os.environ, "COLUMNS": "120"}
    r = subprocess.run([sys.executable, "-m", "hdopt.cli", "analyse", REPO / "configs" / "seed_face.yaml", "--out",
                        out], capture_output=True, text=True, cwd=REPO, env=env, timeout=300)
    assert r.returncode == 0, r.stderr
    assert "@face" in r.stdout
    sec = pd.read_csv(out / "sections.csv")
    assert list(sec.columns[:4]) == ["k", "z_mm", "w0_mm", "cs_profile"]
    assert set(SECTION_METRICS) <= set(sec.columns)
    assert sec["z_mm"].tolist() == [-4.0, -2.0, 0.0, 2.0, 4.0] and set(sec["cs_profile"]) == {"fitted"}
    bl = pd.read_csv(out / "sections_backlash.csv")
    assert list(bl.columns) == ["k", "z_mm", "j", "phi_deg", "gap_left_um", "gap_right_um", "backlash_um", "engaged"]
    assert len(bl) == 5 * (160 // 4 + 1)
    s = json.loads((out / "summary.json").read_text(encoding="utf-8"))
    face = s["face"]
    assert [x["k"] for x in face["sections"]] == list(range(5))
    assert {"z_mm", "w0_mm", "interference_margin_um", "least_gap_um"} <= set(face["sections"][0])
    m = face["interference_margin_um@face"]
    assert m["value"] == pytest.approx(sec["interference_margin_um"].min()) and m["z_mm"] == -4.0
    assert face["backlash_working_mean_um@face"]["value"] == pytest.approx(sec["backlash_working_mean_um"].max())
    for name in ("face_metrics.png", "face_backlash.png", "face_tooth_pair.png"):
        assert (out / name).stat().st_size > 10_000
    # the planar files are those of the design section, as without a face
    assert s["metrics"]["fitted"]["interference_margin_um"] == pytest.approx(sec["interference_margin_um"][2],
                                                                            rel=1e-9)


def test_no_face_section_no_face_output(tmp_path):
    cfg = load_config(REPO / "configs" / "seed_base.yaml")
    assert cfg.face is None and cfg.face_geometry() is None
    assert "face" not in cfg.sections()
