"""`hdopt study` with a face section (MODEL.md §12): study.csv's `<metric>@face` and `@face_z_mm` columns, each
design's equal to `analyse_face` of that design (its own fitted CS held), the planar columns those of the
study without a face."""
from __future__ import annotations

import pandas as pd
import pytest

from commands import cli
from conftest import REPO
from hdopt.config import load_config
from hdopt.workflows.face import WORST_METRICS, analyse_face

CONFIG = REPO / "configs" / "seed_face.yaml"
SWEEPS = ["--set", "study.sweeps={rho_a: [0.5, 0.62], gamma_deg: [10.0, 14.0]}"]




@pytest.fixture(scope="module")
def studies(tmp_path_factory):
    out = tmp_path_factory.mktemp("studyface")
    face = cli("study", CONFIG, "--out", out / "face", *SWEEPS, "--no-report")
    assert face.returncode == 0, face.stderr + face.stdout
    planar = cli("study", REPO / "configs" / "seed_base.yaml", "--out", out / "planar", *SWEEPS, "--no-report")
    assert planar.returncode == 0, planar.stderr + planar.stdout
    return pd.read_csv(out / "face" / "study.csv"), pd.read_csv(out / "planar" / "study.csv")


def test_the_face_columns_are_analyse_face_of_each_design(studies):
    face, _ = studies
    for name in WORST_METRICS:
        assert f"{name}@face" in face.columns and f"{name}@face_z_mm" in face.columns
    assert face["face_rule"].isna().all()                     # every section of every design meshes
    for i in (0, 3):
        row = face.loc[i]
        cfg = load_config(CONFIG, [f"flexspline.rho_a={float(row['rho_a'])!r}",
                                   f"flexspline.gamma_deg={float(row['gamma_deg'])!r}"])
        worst = analyse_face(cfg).worst()
        for name in ("interference_margin_um", "least_gap_um", "backlash_working_mean_um"):
            value, z, _ = worst[name]
            assert row[f"{name}@face"] == pytest.approx(value, rel=1e-9, abs=1e-9), (i, name)
            assert row[f"{name}@face_z_mm"] == z


def test_the_planar_columns_are_unchanged(studies):
    face, planar = studies
    pd.testing.assert_frame_equal(face[list(planar.columns)], planar)


def test_a_conjugate_cs_with_a_face_is_refused(tmp_path):
    r = cli("study", CONFIG, "--out", tmp_path / "x", *SWEEPS, "--set", "analysis.cs_profile=conjugate")
    assert r.returncode == 2 and "analysis.cs_profile" in r.stderr and "Traceback" not in r.stderr
