"""A given circular spline through the commands (MODEL.md §10): `given_from` an earlier analysis, the
`given` profile in summary.json, backlash.csv, study.csv and the DXF, and the answers to bad given CS."""
from __future__ import annotations

import json

import ezdxf
import pandas as pd
import pytest

from commands import cli
from conftest import REPO

BASE = REPO / "configs" / "seed_base.yaml"




@pytest.fixture(scope="module")
def base(tmp_path_factory):
    out = tmp_path_factory.mktemp("base")
    r = cli("analyse", BASE, "--out", out)
    assert r.returncode == 0, r.stderr
    return out


def given(base, *more):
    return ["--set", "circular.profile=given", "--set", f"circular.given_from={base / 'summary.json'}",
            "--set", "analysis.cs_profile=given", *more]


def test_analyse_against_the_cs_of_an_earlier_analysis(base, tmp_path):
    r = cli("analyse", BASE, "--out", tmp_path, *given(base))
    assert r.returncode == 0, r.stderr
    assert "given CS: backlash mean" in r.stdout
    s = json.loads((tmp_path / "summary.json").read_text())
    m = s["metrics"]
    for k in ("backlash_mean_um", "backlash_max_um", "backlash_std_um", "least_gap_um", "interference_margin_um"):
        assert m["given"][k] == pytest.approx(m["fitted"][k], abs=1e-9), k
    b = json.loads((base / "summary.json").read_text())["fitted_cs"]
    assert s["given_cs"]["concave"] == b["concave"] and s["given_cs"]["max_dev_um"] == pytest.approx(b["max_dev_um"])
    assert s["config"]["circular"]["given_source"] == str(base / "summary.json")
    bl = pd.read_csv(tmp_path / "backlash.csv")
    assert set(bl["cs_profile"]) == {"conjugate", "fitted", "given"}
    r = cli("report", tmp_path)                              # the page draws the given CS and its backlash
    assert r.returncode == 0, r.stderr
    page = (tmp_path / "report.html").read_text(encoding="utf-8")
    assert '"name":"given CS"' in page and "given: backlash mean" in page
    # a folder works as well as its summary.json
    r = cli("analyse", BASE, "--out", tmp_path / "dir", "--set", "circular.profile=given",
            "--set", f"circular.given_from={base}")
    assert r.returncode == 0, r.stderr
    assert json.loads((tmp_path / "dir" / "summary.json").read_text())["config"]["analysis"]["cs_profile"] == "fitted"


def test_offsets_against_the_given_cs(base, tmp_path):
    r = cli("analyse", BASE, "--out", tmp_path, *given(base, "--set", "circular.flank_offset_um=2",
                                                       "--set", "flexspline.flank_offset_um=0.5"))
    assert r.returncode == 0, r.stderr
    s = json.loads((tmp_path / "summary.json").read_text())
    b = json.loads((base / "summary.json").read_text())
    # 2 um off the CS and 0.5 um onto the FS: ~1.5 / cos(alpha) more on each flank of every pair
    rise = s["metrics"]["given"]["backlash_mean_um"] - b["metrics"]["fitted"]["backlash_mean_um"]
    assert 2 * 1.5 < rise < 2 * 1.5 / 0.85
    assert s["given_cs"]["concave"]["radius"] == pytest.approx(b["fitted_cs"]["concave"]["radius"] + 2e-3, abs=1e-12)
    assert s["given_cs"]["convex"]["radius"] == pytest.approx(b["fitted_cs"]["convex"]["radius"] - 2e-3, abs=1e-12)
    assert s["flank_offsets_um"] == {"flexspline": 0.5, "circular": 2.0}
    assert s["design"]["rho_a"] == 0.62                       # the design as given, not the offset radius


def test_study_and_export_take_the_given_cs(base, tmp_path):
    r = cli("study", REPO / "configs" / "seed_study.yaml", "--out", tmp_path / "study", *given(base),
            "--set", "study.sweeps={rho_f: [0.55, 0.62, 0.7]}", "--no-report")
    assert r.returncode == 0, r.stderr
    df = pd.read_csv(tmp_path / "study" / "study.csv")
    assert df["given_interference_margin_um"].notna().all()
    row = df[df["rho_f"] == 0.62].iloc[0]                     # the base design: its own fitted CS
    assert row["given_least_gap_um"] == pytest.approx(row["fitted_least_gap_um"], abs=1e-9)
    assert "(given CS)" in (tmp_path / "study" / "trends.md").read_text()
    r = cli("export", BASE, "--dxf", tmp_path / "g.dxf", *given(base))
    assert r.returncode == 0 and "CS_GIVEN" in r.stdout, r.stderr
    arcs = [e for e in ezdxf.readfile(tmp_path / "g.dxf").modelspace() if e.dxf.layer == "CS_GIVEN" and e.dxftype() == "ARC"]
    radii = {round(e.dxf.radius, 9) for e in arcs}
    b = json.loads((base / "summary.json").read_text())["fitted_cs"]
    assert round(b["concave"]["radius"], 9) in radii and round(b["convex"]["radius"], 9) in radii


def test_a_summary_without_a_fitted_cs_is_refused(tmp_path):
    (tmp_path / "summary.json").write_text(json.dumps({"fitted_cs": None,
                                                       "fitted_cs_error": {"rule": "fitted_too_few_points"}}))
    r = cli("analyse", BASE, "--out", tmp_path / "out", "--set", "circular.profile=given",
            "--set", f"circular.given_from={tmp_path / 'summary.json'}")
    assert r.returncode == 2 and "has no fitted CS" in r.stderr and "fitted_too_few_points" in r.stderr
    (tmp_path / "bad.json").write_text("{not json")
    r = cli("analyse", BASE, "--out", tmp_path / "out", "--set", "circular.profile=given",
            "--set", f"circular.given_from={tmp_path / 'bad.json'}")
    assert r.returncode == 2 and "circular.given_from" in r.stderr and "Traceback" not in r.stderr
    assert not (tmp_path / "out").exists()
