"""`hdopt tolerance` (MODEL.md §11, OUTPUTS.md) and the robust objectives: the files, Monte Carlo against
the first order (exact sensitivities, checked against central differences), sigma -> 0, the same seed
the same files, and a percentile as an objective."""
from __future__ import annotations

import json
import math
from dataclasses import replace
from statistics import NormalDist

import numpy as np
import pandas as pd
import pytest

from commands import cli
from conftest import REPO
from oracles import evaluate_casadi, evaluate_each
from hdopt.config import load_config
from hdopt.engine.analysis import analyse
from hdopt.errors import ConfigError
from hdopt.problem.objectives import Objectives
from hdopt.workflows.tolerance import PERCENTILES, fixed_cs, run_tolerance, write_tolerance

CONFIG = REPO / "configs" / "seed_tolerance.yaml"
MODEL = {"rho_a": {"sd": 0.002}, "rho_f": {"sd": 0.002}, "gamma_deg": {"sd": 0.02},
         "gear.w0_coefficient": {"sd": 0.01}, "flexspline.flank_offset_um": {"sd": 1.0},
         "circular.flank_offset_um": {"sd": 1.0}}
FILES = ("samples.parquet", "tolerance.json", "backlash_band.csv", "tolerance_histograms.png", "backlash_band.png",
         "tornado.png")


def cfg_of(samples=300, model=MODEL, **sections):
    return load_config({"tolerance": {"samples": samples, "seed": 7, "parameters": model}, **sections})




@pytest.fixture(scope="module")
def folder(tmp_path_factory):
    out = tmp_path_factory.mktemp("tol")
    r = cli("tolerance", CONFIG, "--out", out, "--set", "tolerance.samples=300", "--no-report")
    assert r.returncode == 0, r.stderr + r.stdout
    return out, r.stdout


def test_the_files_of_outputs_md(folder):
    out, stdout = folder
    for f in FILES:
        assert (out / f).stat().st_size > 0, f
    s = pd.read_parquet(out / "samples.parquet")
    keys = [v["key"] for v in json.loads((out / "tolerance.json").read_text())["model"].values()]
    for col in ("sample", *keys, "backlash_mean_um", "backlash_max_um", "backlash_std_um", "least_gap_um",
                "interference_margin_um", "interference_at_phi_deg", "least_gap_at_phi_deg", "engaged_pairs",
                "valid", "rule"):
        assert col in s.columns, col
    assert len(s) == 300 and s["valid"].all()
    t = json.loads((out / "tolerance.json").read_text())
    assert t["samples"] == 300 and t["seed"] == 1 and set(t["model"]) == set(MODEL)
    for name in ("backlash_mean_um", "least_gap_um", "interference_margin_um"):
        st = t["metrics"][name]
        assert set(st) >= {"mean", "sd", *(f"p{p}" for p in PERCENTILES), "sd_linear"}
        v = s[name].to_numpy()
        assert st["mean"] == pytest.approx(v.mean(), rel=1e-12) and st["p5"] == pytest.approx(np.percentile(v, 5))
        assert st["p1"] <= st["p5"] <= st["p50"] <= st["p95"] <= st["p99"]
    assert set(t["sensitivities"]["least_gap_um"]) == set(keys)
    # MODEL.md §11's two probabilities, counted again from the samples' margin and least gap columns
    ok = s[s["valid"]]
    assert t["valid_samples"] == t["probability_samples"] == len(ok) == 300
    assert t["interference_threshold_um"] == 0.0
    interfering = int((ok["interference_margin_um"] < 0.0).sum())
    overlapping = int((ok["least_gap_um"] < t["overlap_threshold_um"]).sum())
    assert t["interfering_samples"] == interfering and t["interference_probability"] == interfering / len(ok)
    assert t["overlapping_samples"] == overlapping and t["overlap_probability"] == overlapping / len(ok)
    # the seed's two differ (its nominal margin is its least gap, at the exit, but the samples' least gap is often
    # in the designed contact): a swap of the two would not pass
    assert interfering != overlapping
    band = pd.read_csv(out / "backlash_band.csv")
    assert list(band.columns) == ["j", "phi_deg", "nominal_um", "p5_um", "p50_um", "p95_um"]
    assert len(band) == 160 // 4 + 1
    ok = band.dropna()
    assert (ok["p5_um"] <= ok["p50_um"]).all() and (ok["p50_um"] <= ok["p95_um"]).all()
    # the CLI's table: nominal, p5, p95; both probabilities with their thresholds, counts and meanings
    assert "backlash mean" in stdout and "p95" in stdout
    assert (f"interference probability P(margin < 0 µm): {interfering / 300:.1%} ({interfering} of 300 valid samples) "
            "— the tooth runs into the CS outside its designed contact") in stdout
    assert (f"overlap probability P(least gap < −the nominal fitted CS's max deviation = {t['overlap_threshold_um']:.4g} "
            f"µm): {overlapping / 300:.1%} ({overlapping} of 300 valid samples) — any overlap, the designed contact "
            "pushed deeper included") in stdout


def test_the_nominal_against_its_own_fitted_cs_is_the_analysis():
    cfg = cfg_of(samples=20)
    r = run_tolerance(cfg)
    a = analyse(cfg.design())
    m = a.metrics()["fitted"]
    for name in ("backlash_mean_um", "backlash_max_um", "backlash_std_um", "least_gap_um", "interference_margin_um",
                 "backlash_cv", "backlash_working_mean_um", "backlash_working_max_um"):
        assert r.summary["nominal"][name] == pytest.approx(m[name], abs=1e-9), name
    for name in ("teeth_in_contact", "root_stress_index"):
        assert r.summary["nominal"][name] == pytest.approx(a.metrics()[name], rel=1e-12), name
    assert r.summary["overlap_threshold_um"] == pytest.approx(-a.fitted_cs.max_dev * 1e3, abs=1e-12)
    assert r.summary["interference_threshold_um"] == 0.0


def test_a_sample_that_does_not_mesh_is_invalid_and_counted_in_no_probability(monkeypatch):
    """A sample without a least gap (its flank never engages the fixed CS) or without a margin is no mesh:
    invalid with its rule, in none of the statistics, never counted as free of interference; the
    probabilities count the other samples. The engine's results for two samples are blanked to get them."""
    import hdopt.workflows.tolerance as tol

    real = tol.drive
    blank = {3: ("least_gap_um", "interference_margin_um"), 5: ("interference_margin_um",)}

    def drive(numerics, designs, chunk, rule, prepare, put, **kw):
        def put_blanked(i, j, res):
            if i in blank:                       # the engine's BatchResult, its metrics blanked there
                metrics = dict(res.metrics)
                for name in blank[i]:
                    v = np.array(metrics[(name, "given")], dtype=float)
                    v[j] = np.nan
                    metrics[(name, "given")] = v
                res = replace(res, metrics=metrics)
            put(i, j, res)

        return real(numerics, designs, chunk, rule, prepare, put_blanked, **kw)

    monkeypatch.setattr(tol, "drive", drive)
    r = tol.run_tolerance(cfg_of(samples=20))
    S, s = r.samples, r.summary
    assert (S.loc[3, "rule"], S.loc[5, "rule"]) == ("flank_not_engaged", "margin_undefined")
    assert not S.loc[[3, 5], "valid"].any() and S.drop(index=[3, 5])["valid"].all()
    assert s["valid_samples"] == s["probability_samples"] == 18
    assert s["invalid_rules"] == {"flank_not_engaged": 1, "margin_undefined": 1}
    ok = S[S["valid"]]
    assert s["interfering_samples"] == int((ok["interference_margin_um"] < 0).sum())
    assert s["interference_probability"] == s["interfering_samples"] / 18
    assert s["overlapping_samples"] == int((ok["least_gap_um"] < s["overlap_threshold_um"]).sum())
    assert s["metrics"]["backlash_mean_um"]["mean"] == pytest.approx(ok["backlash_mean_um"].mean(), rel=1e-12)


def test_sigma_to_zero_collapses_onto_the_nominal():
    r = run_tolerance(cfg_of(samples=50, model={k: {"sd": 1e-12} for k in MODEL}))
    for name in ("backlash_mean_um", "backlash_max_um", "least_gap_um", "interference_margin_um"):
        v = r.samples[name].to_numpy()
        assert np.max(np.abs(v - r.summary["nominal"][name])) < 1e-6, name
        assert r.summary["metrics"][name]["sd_linear"] < 1e-9
    np.testing.assert_allclose(r.band["p95_um"], r.band["nominal_um"], atol=1e-6)


def test_a_fixed_seed_gives_identical_files(tmp_path):
    cfg = cfg_of(samples=60)
    for k in (1, 2):
        write_tolerance(run_tolerance(cfg), tmp_path / f"run{k}")
    for f in ("tolerance.json", "backlash_band.csv", "samples.parquet"):
        assert (tmp_path / "run1" / f).read_bytes() == (tmp_path / "run2" / f).read_bytes(), f
    other = run_tolerance(load_config({**cfg.as_dict(), "tolerance": {**cfg.as_dict()["tolerance"], "seed": 8}}))
    assert not np.allclose(other.samples["backlash_mean_um"], pd.read_parquet(tmp_path / "run1" / "samples.parquet")["backlash_mean_um"])


def test_a_uniform_spread_stays_inside_its_bounds():
    r = run_tolerance(cfg_of(samples=200, model={"gamma_deg": {"plus_minus": 0.05}}))
    g = r.samples["flexspline.gamma_deg"]
    assert g.min() >= 11.75 and g.max() <= 11.85 and g.std() == pytest.approx(0.05 / math.sqrt(3), rel=0.15)
    assert r.summary["model"]["gamma_deg"]["sigma"] == pytest.approx(0.05 / math.sqrt(3))


def test_the_sensitivities_are_the_derivatives_with_the_cs_fixed():
    """tolerance.json's sensitivities against central differences of `analyse` with the fixed CS given."""
    cfg = cfg_of(samples=10)
    r = run_tolerance(cfg)
    circles, _ = fixed_cs(cfg)
    steps = {"flexspline.rho_a": 1e-6, "flexspline.rho_f": 1e-6, "flexspline.gamma_deg": 1e-5,
             "gear.w0_coefficient": 1e-6, "flexspline.flank_offset_um": 1e-3, "circular.flank_offset_um": 1e-3}
    from hdopt.config import design_from

    sections = cfg.sections()
    for key, h in steps.items():
        sec, field = key.split(".", 1)
        v0 = sections[sec][field]
        m = [analyse(replace(design_from(sections, {key: v0 + s * h}), given_cs=circles)).metrics()["given"]
             for s in (1, -1)]
        for name in ("backlash_mean_um", "backlash_max_um", "least_gap_um", "interference_margin_um"):
            fd = (m[0][name] - m[1][name]) / (2 * h)
            exact = r.summary["sensitivities"][name][key]
            assert exact == pytest.approx(fd, rel=1e-4, abs=1e-4), (key, name, exact, fd)


DESIGNS = [{}, {"rho_a": 0.5}, {"rho_f": 0.75, "gamma_deg": 9.0}, {"gamma_deg": 14.0}, {"rho_a": 0.7, "rho_f": 0.55}]


@pytest.mark.parametrize("flex", DESIGNS, ids=lambda f: ",".join(f"{k}={v}" for k, v in f.items()) or "base")
def test_first_order_against_monte_carlo(flex):
    """sigma_lin within 10 % of the Monte Carlo sigma where the metric is smooth: the backlash mean and max
    (the least gap and the margin are minima of competing contacts: first order overstates their spread
    where the active contact switches, so they are only checked to be of its size)."""
    cfg = cfg_of(samples=1000, flexspline=flex)
    r = run_tolerance(cfg)
    for name in ("backlash_mean_um", "backlash_max_um"):
        st = r.summary["metrics"][name]
        assert st["sd_linear"] == pytest.approx(st["sd"], rel=0.10), (name, st)
    st = r.summary["metrics"]["least_gap_um"]
    assert 0.3 * st["sd_linear"] < st["sd"] < 1.3 * st["sd_linear"]


def test_a_percentile_objective_is_the_metric_plus_z_sigma_lin():
    """least_gap_um@p1 in an optimisation is the base design's least gap + z(0.01) sigma_lin, the same
    sigma_lin `hdopt tolerance` gives for its fitted CS held fixed."""
    r = run_tolerance(cfg_of(samples=10))
    cfg = cfg_of(samples=10, optimise={"objectives": ["backlash_mean_um", "least_gap_um@p1", "interference_margin_um@p95"],
                                       "constraints": {"least_gap_um@p5": -50.0}})
    obj = Objectives(cfg)
    ev = obj.evaluate(np.array([[0.62, 0.62, 11.8]]))
    z = NormalDist().inv_cdf
    s = r.summary
    assert ev.F[0, 0] == pytest.approx(s["nominal"]["backlash_mean_um"], abs=1e-9)
    assert ev.F[0, 1] == pytest.approx(s["nominal"]["least_gap_um"] + z(0.01) * s["metrics"]["least_gap_um"]["sd_linear"], abs=1e-8)
    assert ev.F[0, 2] == pytest.approx(s["nominal"]["interference_margin_um"]
                                       + z(0.95) * s["metrics"]["interference_margin_um"]["sd_linear"], abs=1e-8)
    lg5 = s["nominal"]["least_gap_um"] + z(0.05) * s["metrics"]["least_gap_um"]["sd_linear"]
    assert ev.G[0, 0] == pytest.approx(-50.0 - lg5, abs=1e-8)      # max metric: bound - value <= 0
    # the backends agree; the percentile has no gradient, and says so
    for oracle in (evaluate_each, evaluate_casadi):
        np.testing.assert_allclose(oracle(obj, np.array([[0.62, 0.62, 11.8]])).F, ev.F, atol=1e-7)
    with pytest.raises(ConfigError, match="second"):
        obj.jacobian(np.array([[0.62, 0.62, 11.8]]))
    assert not obj.differentiable_variables()


def test_an_optimisation_with_a_robust_objective_runs_and_refinement_refuses_it(tmp_path):
    sets = ["--set", "optimise.pop_size=8", "--set", "optimise.generations=2", "--set", "analysis.gap_pose_samples=61",
            "--set", "optimise.objectives=[backlash_mean_um, backlash_std_um, interference_margin_um@p5]"]
    r = cli("optimise", CONFIG, "--out", tmp_path / "run", *sets, "--no-report", "--no-figures")
    assert r.returncode == 0, r.stderr + r.stdout
    front = pd.read_csv(tmp_path / "run" / "pareto.csv")
    assert "interference_margin_um@p5" in front.columns and len(front) >= 1
    r = cli("optimise", CONFIG, "--out", tmp_path / "refined", *sets, "--set", "optimise.refine.points=2", "--no-report", "--no-figures")
    assert r.returncode == 2 and "second derivatives" in r.stderr and "Traceback" not in r.stderr
    assert not (tmp_path / "refined" / "evaluations.parquet").exists()


def test_plot_redraws_a_tolerance_folder(folder):
    out, _ = folder
    before = (out / "tornado.png").stat().st_mtime_ns
    (out / "backlash_band.png").unlink()
    r = cli("plot", out)
    assert r.returncode == 0, r.stderr
    assert (out / "backlash_band.png").stat().st_size > 0 and (out / "tornado.png").stat().st_mtime_ns >= before
