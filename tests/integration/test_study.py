"""`hdopt study`: study.csv rows and columns, and every trends.md cell recomputed here from study.csv."""
import math
import re
import subprocess
import sys

import numpy as np
import pandas as pd
import pytest

from conftest import REPO

SWEEPS = {"rho_a": [0.45, 0.62, 0.8], "rho_f": [0.45, 0.62, 0.8], "gamma_deg": [8.0, 11.8, 15.0]}


@pytest.fixture(scope="module")
def study_out(tmp_path_factory):
    out = tmp_path_factory.mktemp("study")
    cfg = out / "study.yaml"
    cfg.write_text("study:\n  base: {rho_a: 0.62, rho_f: 0.62, gamma_deg: 11.8}\n  sweeps:\n"
                   + "".join(f"    {k}: {v}\n" for k, v in SWEEPS.items()))
    r = subprocess.run([sys.executable, "-m", "hdopt.cli", "study", str(cfg), "--out", str(out)],
                       capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr
    return out, pd.read_csv(out / "study.csv"), (out / "trends.md").read_text()


def test_study_csv(study_out):
    _, df, _ = study_out
    assert len(df) == sum(len(v) for v in SWEEPS.values())
    for col in ("sweep", "rho_a", "rho_f", "gamma_deg", "valid", "conjugate_length_mm", "conjugate_length_convex_mm",
                "conjugate_length_tangent_mm", "conjugate_length_concave_mm", "secondary_length_mm",
                "double_contact_length_mm", "blank_zone_deg", "contact_poses_deg", "fitted_backlash_std_um",
                "fitted_interference_margin_um", "conjugate_backlash_mean_um", "fitted_cs_concave_radius",
                "fitted_cs_convex_radius", "fitted_cs_max_dev_um"):
        assert col in df.columns, col
    for var, values in SWEEPS.items():
        s = df[df.sweep == var]
        assert list(s[var]) == values
        for other in set(SWEEPS) - {var}:
            assert np.allclose(s[other], {"rho_a": 0.62, "rho_f": 0.62, "gamma_deg": 11.8}[other])


def test_a_row_equals_analyse(study_out):
    from dataclasses import replace

    from hdopt.engine.analysis import analyse
    from hdopt.model.design import seed_base
    _, df, _ = study_out
    row = df[(df.sweep == "gamma_deg") & (df.gamma_deg == 15.0)].iloc[0]
    m = analyse(replace(seed_base(), gamma=math.radians(15.0))).metrics()
    assert row.conjugate_length_mm == pytest.approx(m["conjugate_length_mm"], rel=1e-10)
    assert row.fitted_backlash_mean_um == pytest.approx(m["fitted"]["backlash_mean_um"], rel=1e-10)


def _expected(df, var, increase, metric):
    """The change over the sweep, computed here independently of hdopt.study."""
    s = df[(df.sweep == var) & df.valid].sort_values(var)
    a, b = s[metric].iloc[0], s[metric].iloc[-1]
    start, end = (a, b) if increase else (b, a)
    scale = max(abs(start), abs(end)) if abs(start) < 0.1 * abs(end) else abs(start)
    rel = (end - start) / scale
    size = "negligible" if abs(rel) < 0.02 else "minor" if abs(rel) < 0.10 else "significant"
    return start, end, rel, size


TABLE1 = [  # row label, variable, increase?, [(metric, claimed direction, claimed size)]
    ("Decrease ρa", "rho_a", False, [("conjugate_length_convex_mm", "+", "significant"),
                                      ("conjugate_length_concave_mm", None, "minor"),
                                      ("blank_zone_deg", None, "negligible")]),
    ("Increase ρf", "rho_f", True, [("conjugate_length_convex_mm", None, "negligible"),
                                     ("conjugate_length_concave_mm", "-", "minor"),
                                     ("blank_zone_deg", None, "negligible")]),
    ("Increase γ", "gamma_deg", True, [("conjugate_length_convex_mm", "-", None),
                                        ("conjugate_length_concave_mm", "+", None),
                                        ("blank_zone_deg", "+", "significant")]),
]


def test_table_1_cells_recomputed_from_study_csv(study_out):
    _, df, md = study_out
    for label, var, up, cells in TABLE1:
        line = next(l for l in md.splitlines() if l.startswith(f"| {label} |"))
        texts = line.strip("|").split("|")[1:]
        assert len(texts) == 3
        for text, (metric, direction, size) in zip(texts, cells):
            start, end, rel, got = _expected(df, var, up, metric)
            assert f"({start:.4g} → {end:.4g}" in text, (label, metric, text)
            ok = ((direction != "+" or rel > 0) and (direction != "-" or rel < 0)
                  and (got == size if size else got != "negligible"))
            assert ("— agrees" in text) == ok and ("**disagrees**" in text) == (not ok), (label, metric, text)


def test_table_3_backlash_cells(study_out):
    _, df, md = study_out
    line = next(l for l in md.splitlines() if l.startswith("| Reduce backlash magnitude"))
    adjust = line.split("|")[2]
    for var, up, name in (("rho_a", True, "increase ρa"), ("rho_f", True, "increase ρf"),
                          ("gamma_deg", False, "decrease γ")):
        start, end, rel, size = _expected(df, var, up, "fitted_backlash_mean_um")
        part = re.search(rf"{name}: ([^<]*)", adjust).group(1)
        assert f"({start:.4g} → {end:.4g}" in part
        assert ("agrees" in part and "disagrees" not in part) == (rel < 0 and size != "negligible")


def test_study_figures(study_out):
    out, _, _ = study_out
    from matplotlib.image import imread
    for var in SWEEPS:
        img = imread(out / f"study_{var}.png")
        assert img.shape[0] > 500 and img.shape[1] > 900 and img[..., :3].std() > 0.05


def test_study_needs_sweeps(tmp_path):
    cfg = tmp_path / "c.yaml"
    cfg.write_text("gear: {module: 0.32}\n")
    r = subprocess.run([sys.executable, "-m", "hdopt.cli", "study", str(cfg), "--out", str(tmp_path / "o")],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 2 and "study.sweeps" in r.stderr and "Traceback" not in r.stderr


def test_seed_study_config_reproduces_the_seeds_ranges():
    import hdopt
    s = hdopt.load_config(REPO / "configs" / "seed_study.yaml").study.sweeps
    assert min(s["rho_a"]) == 0.40 and max(s["rho_a"]) == 0.90 and len(s["rho_a"]) >= 6
    assert min(s["rho_f"]) == 0.40 and max(s["rho_f"]) == 0.90 and len(s["rho_f"]) >= 6
    assert min(s["gamma_deg"]) == 6 and max(s["gamma_deg"]) == 18 and len(s["gamma_deg"]) >= 6


def test_plot_redraws_the_figures(study_out, tmp_path):
    out, _, _ = study_out
    for png in out.glob("study_*.png"):
        png.unlink()
    r = subprocess.run([sys.executable, "-m", "hdopt.cli", "plot", str(out)], capture_output=True, text=True,
                       timeout=300)
    assert r.returncode == 0, r.stderr
    assert sorted(p.name for p in out.glob("study_*.png")) == [f"study_{v}.png" for v in sorted(SWEEPS)]
    r = subprocess.run([sys.executable, "-m", "hdopt.cli", "plot", str(tmp_path)], capture_output=True, text=True)
    assert r.returncode == 2 and "holds no summary.json, study.csv, pareto.csv or tolerance.json" in r.stderr
