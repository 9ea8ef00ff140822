"""`hdopt analyse` as a user runs it: files of OUTPUTS.md, figures, exit codes, the reference check."""
import json
import os
import subprocess
import sys

import numpy as np
import pandas as pd
import pytest

from conftest import REPO, SHARED

HDOPT = [sys.executable, "-m", "hdopt.cli"]
COLUMNS = {
    "fs_profile.csv": ["u", "x1", "y1", "nx", "ny", "segment"],
    "conjugate.csv": ["u", "segment", "branch", "phi_deg", "phi1_deg", "x2", "y2"],
    "cs_conjugate.csv": ["x2", "y2", "u", "phi_deg", "segment"],
    "backlash.csv": ["cs_profile", "j", "phi_deg", "gap_left_um", "gap_right_um", "backlash_um", "engaged"],
}


def run(*args, cwd=REPO):
    env = {**os.environ, "COLUMNS": "100"}
    env.pop("HDOPT_DEBUG", None)
    return subprocess.run([*HDOPT, *map(str, args)], capture_output=True, text=True, cwd=cwd, env=env, timeout=300)


@pytest.fixture(scope="module")
def seed_out(tmp_path_factory):
    out = tmp_path_factory.mktemp("seed_base")
    r = run("analyse", REPO / "configs" / "seed_base.yaml", "--out", out)
    assert r.returncode == 0, r.stderr
    return out, r


def test_files_and_columns(seed_out):
    out, r = seed_out
    for name, cols in COLUMNS.items():
        df = pd.read_csv(out / name)
        assert list(df.columns[: len(cols)]) == cols, name
        assert len(df) > 0
    s = json.loads((out / "summary.json").read_text())
    assert set(s["design"]) == {"rho_a", "rho_f", "gamma_deg"}
    assert set(s["derived"]) >= {"r_f", "r_c", "r_m", "w0", "a", "b", "eps"}
    for key in ("conjugate_length_mm", "conjugate_length_by_segment_mm", "secondary_length_mm",
                "double_contact_length_mm", "blank_zone_deg", "contact_poses_deg", "cs_undercut"):
        assert key in s["metrics"]
    for prof in ("conjugate", "fitted"):
        assert set(s["metrics"][prof]) >= {"backlash_max_um", "backlash_mean_um", "backlash_std_um",
                                           "interference_margin_um", "interference_at_phi_deg", "least_gap_um",
                                           "least_gap_at_phi_deg", "engaged_pairs"}
        m = s["metrics"][prof]
        assert m["least_gap_um"] <= m["interference_margin_um"]
        lo, hi = m["contact_basin_deg"]
        assert lo < hi and len(m["walls_deg"]) == 2
    gc = pd.read_csv(out / "gap_curve.csv")
    assert list(gc.columns) == ["cs_profile", "phi_deg", "gap_right_um"] and set(gc.cs_profile) == {"conjugate", "fitted"}
    f = gc[gc.cs_profile == "fitted"]
    assert np.nanmin(f.gap_right_um) >= s["metrics"]["fitted"]["least_gap_um"] - 1e-9
    assert {"concave", "convex", "max_dev_um", "rms_dev_um"} <= set(s["fitted_cs"])
    bl = pd.read_csv(out / "backlash.csv")
    assert len(bl) == 2 * 41
    assert "conjugate length" in r.stdout and "[mm]" in r.stdout


def test_figures_are_real_pngs(seed_out):
    out, _ = seed_out
    from matplotlib.image import imread
    for name in ("tooth_pair.png", "conjugate_zones.png", "backlash.png"):
        img = imread(out / name)
        assert img.shape[0] > 300 and img.shape[1] > 500
        assert img[..., :3].std() > 0.05          # not a blank canvas


@pytest.mark.skipif(not (SHARED / "reference" / "compare.py").exists(), reason="shared/reference not beside the repo")
def test_reference_compare_passes(seed_out):
    out, _ = seed_out
    r = subprocess.run([sys.executable, str(SHARED / "reference" / "compare.py"), str(out),
                        str(SHARED / "reference" / "seed_base.json"), "--only-fail"],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stdout + r.stderr
    assert r.stdout.strip().endswith("checks pass")
    full = subprocess.run([sys.executable, str(SHARED / "reference" / "compare.py"), str(out),
                           str(SHARED / "reference" / "seed_base.json")], capture_output=True, text=True, timeout=120)
    least = [line for line in full.stdout.splitlines() if "least_gap_um" in line]
    assert len(least) == 2 and all("PASS" in line and "not compared" not in line for line in least), least


def test_set_override_changes_the_design(tmp_path):
    r = run("analyse", REPO / "configs" / "seed_base.yaml", "--out", tmp_path, "--set", "flexspline.rho_a=0.7",
            "--set", "flexspline.gamma_deg=10")
    assert r.returncode == 0, r.stderr
    s = json.loads((tmp_path / "summary.json").read_text())
    assert s["design"]["rho_a"] == 0.7 and s["design"]["gamma_deg"] == pytest.approx(10.0)
    assert s["config"]["flexspline"]["rho_a"] == 0.7


@pytest.mark.parametrize("args, words", [
    (["--set", "flexspline.rho_a=-1"], "flexspline.rho_a"),
    (["--set", "gear.teeth=3"], "gear.teeth"),
    (["--set", "flexspline.rho_a"], "KEY=VALUE"),
    (["--set", "flexspline.rho_a=0.03"], "tip_not_reached"),
])
def test_bad_input_exits_2_with_one_line(tmp_path, args, words):
    r = run("analyse", REPO / "configs" / "seed_base.yaml", "--out", tmp_path / "o", *args)
    assert r.returncode == 2
    assert words in r.stderr
    assert "Traceback" not in r.stderr and len(r.stderr.strip().splitlines()) <= 3


def test_missing_config_and_unwritable_out(tmp_path):
    r = run("analyse", tmp_path / "missing.yaml", "--out", tmp_path / "o")
    assert r.returncode == 2 and "does not exist" in r.stderr and "Traceback" not in r.stderr
    blocker = tmp_path / "file"
    blocker.write_text("x")
    r = run("analyse", REPO / "configs" / "seed_base.yaml", "--out", blocker / "sub")
    assert r.returncode == 2 and "--out" in r.stderr and "Traceback" not in r.stderr


def test_plot_redraws_an_analysis(seed_out):
    out, _ = seed_out
    (out / "backlash.png").unlink()
    r = run("plot", out)
    assert r.returncode == 0, r.stderr
    assert (out / "backlash.png").stat().st_size > 10_000
