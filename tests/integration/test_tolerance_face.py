"""`hdopt tolerance` with a face section (MODEL.md §11, §12): every sample meshed at every section against the
one fixed CS; the `@face` columns and the face block of tolerance.json, each sample's sections equal to
`analyse_face` of that sample with the CS given, and the planar part the same as without a face."""
from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest

from commands import cli
from conftest import REPO
from hdopt.config import given_arcs, load_config
from hdopt.workflows.face import WORST_METRICS, analyse_face
from hdopt.workflows.tolerance import fixed_cs, run_tolerance

CONFIG = REPO / "configs" / "seed_face_tolerance.yaml"




@pytest.fixture(scope="module")
def folder(tmp_path_factory):
    out = tmp_path_factory.mktemp("tolface")
    r = cli("tolerance", CONFIG, "--out", out, "--set", "tolerance.samples=24", "--no-report")
    assert r.returncode == 0, r.stderr + r.stdout
    return out, r.stdout


def test_the_face_columns_and_block(folder):
    out, stdout = folder
    s = pd.read_parquet(out / "samples.parquet")
    t = json.loads((out / "tolerance.json").read_text())
    for name in WORST_METRICS:
        assert f"{name}@face" in s.columns and f"{name}@face_z_mm" in s.columns
        assert f"{name}@face" in t["metrics"] and f"{name}@face" in t["nominal"]
    f = t["face"]
    assert f["z_mm"] == [-4.0, -2.0, 0.0, 2.0, 4.0] and f["sections"] == 5
    ok = s[s["face_valid"]]
    assert f["valid_samples"] == len(ok) == f["probability_samples"] == 24
    margin, least = ok["interference_margin_um@face"], ok["least_gap_um@face"]
    assert f["interfering_samples"] == int((margin < 0).sum())
    assert f["overlapping_samples"] == int((least < f["overlap_threshold_um"]).sum())
    assert f["interference_probability"] == f["interfering_samples"] / 24
    assert sum(f["worst_section"]["interference_margin_um"].values()) == 24
    # the worst section is no better than the design section's planar value
    assert (margin <= s.loc[ok.index, "interference_margin_um"] + 1e-9).all()
    assert t["metrics"]["interference_margin_um@face"]["p5"] == pytest.approx(np.percentile(margin, 5))
    assert t["nominal"]["interference_margin_um@face"] == pytest.approx(-26.10, abs=0.01)   # README's seed base
    assert "on the face (5 sections" in stdout and "worst section of the margin" in stdout


def test_a_sample_at_every_section_is_analyse_face_with_the_cs_given(folder):
    out, _ = folder
    s = pd.read_parquet(out / "samples.parquet")
    cfg = load_config(CONFIG, ["tolerance.samples=24"])
    circles, _ = fixed_cs(cfg)
    keys = [m["key"] for m in json.loads((out / "tolerance.json").read_text())["model"].values()]
    for i in (0, 13):
        data = cfg.as_dict()
        for key in keys:
            sec, field = key.split(".", 1)
            data[sec][field] = float(s.loc[i, key])
        data["circular"].update(profile="given", given=given_arcs(circles), given_from=None)
        data["analysis"]["cs_profile"] = "given"
        worst = analyse_face(load_config(data)).worst()
        for name in ("interference_margin_um", "least_gap_um", "backlash_working_mean_um", "root_stress_index"):
            value, z, _ = worst[name]
            assert s.loc[i, f"{name}@face"] == pytest.approx(value, rel=1e-9, abs=1e-9), (i, name)
            assert s.loc[i, f"{name}@face_z_mm"] == z


def test_the_planar_part_is_the_same_without_the_face():
    with_face = load_config(CONFIG, ["tolerance.samples=12"])
    data = with_face.as_dict()
    data.pop("face")
    planar = run_tolerance(load_config(data))
    face = run_tolerance(with_face)
    cols = list(planar.samples.columns)
    pd.testing.assert_frame_equal(face.samples[cols], planar.samples)
    for key in ("nominal", "metrics"):
        assert {k: v for k, v in face.summary[key].items() if "@face" not in k} == planar.summary[key]
    for key in ("interference_probability", "overlap_probability", "sensitivities", "invalid_rules"):
        assert face.summary[key] == planar.summary[key]
    assert "face" not in planar.summary and not any("@face" in c for c in cols)
