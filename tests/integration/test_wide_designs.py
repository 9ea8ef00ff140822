"""Property tests over wide ranges: every design is valid with finite metrics or invalid with a named rule.

Wide: rho_a, rho_f 0.02-5 mm, gamma -10-60 deg, and the basic dimensions (module, tooth numbers, w0*,
addenda and dedenda of both gears, thickness ratio, tangent above and below, rim, wave generator) varied
around and far from the seed's. Budgets are small (a few hundred designs in all, well under a minute).
"""
import math
import re
from dataclasses import replace

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from oracles import engine_errors, evaluate_each, jacobian_each

import hdopt
from hdopt.engine.analysis import analyse
from hdopt.config import load_config
from hdopt.model.design import seed_base
from hdopt.errors import InvalidDesign
from hdopt.metrics import flat_metrics
from hdopt.problem.objectives import Objectives

RULE = re.compile(r"^[a-z][a-z0-9_]*$")   # a rule is a short stable identifier (InvalidDesign.rule)
WAVES = [("ellipse", "exact"), ("cosine", "exact"), ("cosine", "small_deformation")]


FINITE = ("conjugate_length_mm", "secondary_length_mm", "double_contact_length_mm", "blank_zone_deg",
          "contact_poses_deg")

designs = st.builds(
    lambda m, zf, dz, w0s, ha, hf, ks, tb, tc, rim, ra, rf, g, hac, hfc, wave: replace(
        seed_base(), m=m, z_f=zf, z_c=zf + dz, w0=w0s * m * dz / 2, ha=ha, hf=hf, ks=ks, tb=tb, tc=tc, rim=rim,
        rho_a=ra, rho_f=rf, gamma=math.radians(g), ha_c=hac, hf_c=hfc, wave_generator=wave[0], kinematics=wave[1]),
    st.floats(0.1, 2.0), st.integers(30, 400), st.sampled_from([1, 2, 3, 4, 6]), st.floats(0.5, 2.0),
    st.floats(0.3, 1.2), st.floats(0.4, 1.4), st.floats(0.3, 0.7), st.floats(0.0, 0.5), st.floats(0.0, 0.5),
    st.floats(0.5, 4.0), st.floats(0.02, 5.0), st.floats(0.02, 5.0), st.floats(-10.0, 60.0),
    st.floats(0.3, 1.2), st.floats(0.4, 1.4), st.sampled_from(WAVES))


@settings(max_examples=120, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(designs)
def test_any_design_is_valid_with_finite_metrics_or_invalid_with_a_rule(d):
    try:
        a = analyse(d)
    except InvalidDesign as exc:
        assert RULE.match(exc.rule) and exc.detail, (exc.rule, exc.detail)
        return
    m = flat_metrics(a)
    for k in FINITE:
        assert math.isfinite(m[k]), k
    assert 0.0 <= m["conjugate_length_mm"] <= a.tooth.l3 + 1e-12
    for prof in ("conjugate", "fitted"):
        b = a.backlash[prof]
        if b is None:
            assert prof == "fitted" and a.fitted_error is not None and a.fitted_error.rule.startswith("fitted_")
            assert RULE.match(a.fitted_error.rule)
            continue
        assert b.engaged_pairs == int(b.pairs.engaged.sum())
        if b.engaged_pairs:
            assert all(math.isfinite(v) for v in (b.max, b.mean, b.std))
        assert np.all(np.isfinite(b.pairs.backlash[b.pairs.engaged]))
    if a.fitted_cs is not None:
        f = a.fitted_summary()
        assert all(math.isfinite(v) for v in (f["concave"]["radius"], f["convex"]["radius"], f["max_dev_um"],
                                              f["rms_dev_um"]))
        assert f["concave"]["radius"] > 0 and f["convex"]["radius"] > 0


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.floats(0.02, 5.0), st.floats(0.02, 5.0), st.floats(-10.0, 60.0))
def test_objectives_never_raise_and_never_pass_nan_as_valid(ra, rf, g):
    obj = _objectives()
    ev = obj.evaluate([[ra, rf, g]])
    assert not engine_errors(ev)
    if ev.valid[0]:
        assert np.all(np.isfinite(ev.F)) and np.all(np.isfinite(ev.G)) and ev.rule[0] is None
    else:
        assert isinstance(ev.rule[0], str) and RULE.match(ev.rule[0]) and np.all(np.isnan(ev.F))


@st.composite
def wide_configs(draw) -> dict:
    """A config dict with every basic dimension drawn wide (the tooth's rho_a, rho_f, gamma come as X)."""
    zf = draw(st.integers(30, 400))
    wave, kinematics = draw(st.sampled_from(WAVES))
    f = st.floats
    return {"gear": {"module": draw(f(0.1, 2.0)), "z_flexspline": zf,
                     "z_circular": zf + draw(st.sampled_from([1, 2, 3, 4, 6])),
                     "w0_coefficient": draw(f(0.5, 2.0)), "wave_generator": wave, "kinematics": kinematics},
            "flexspline": {"addendum": draw(f(0.3, 1.2)), "dedendum": draw(f(0.4, 1.4)),
                           "thickness_ratio": draw(f(0.3, 0.7)), "tangent_above": draw(f(0.0, 0.5)),
                           "tangent_below": draw(f(0.0, 0.5)), "rim": draw(f(0.5, 4.0))},
            "circular": {"addendum": draw(f(0.3, 1.2)), "dedendum": draw(f(0.4, 1.4))},
            "analysis": {"cs_profile": draw(st.sampled_from(["fitted", "conjugate"]))}}


teeth = st.tuples(st.floats(0.02, 5.0), st.floats(0.02, 5.0), st.floats(-10.0, 60.0))


@settings(max_examples=50, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(wide_configs(), st.lists(teeth, min_size=1, max_size=3))
def test_objectives_over_wide_basic_dimensions_flag_every_invalid_design_with_its_rule(data, X):
    """Through the config edge and hdopt.Objectives: a batch never raises; a valid row is finite; an invalid
    row is NaN with a rule, and that rule is the one analyse raises for the same design."""
    cfg = load_config(data)
    obj = hdopt.Objectives(cfg)
    ev = obj.evaluate(X)
    assert not engine_errors(ev)
    assert ev.F.shape == (len(X), len(cfg.optimise.objectives)) and len(ev.rule) == len(X)
    # the batched evaluate gives the numbers of analyse design by design, on these wide gears too
    each = evaluate_each(obj, X)
    assert ev.rule == each.rule and np.array_equal(ev.valid, each.valid)
    assert np.allclose(ev.F, each.F, rtol=1e-9, atol=0.0, equal_nan=True), (ev.F, each.F)
    # and the batched Jacobian the derivatives of each design's batch of one
    J, J_each = obj.jacobian(X), jacobian_each(obj, X)
    assert np.array_equal(np.isnan(J), np.isnan(J_each))
    fin = np.isfinite(J_each)
    # floor: 1e-3 of the objective's largest derivative, and 1e-4 (um or mm per mm or deg): a design whose
    # margin is its basin's (a side that never rises to a wall: the contact's gap, ~ -1e-7 um, the fit's
    # noise) has derivatives of 1e-8..1e-5, differences of large
    # terms that the two paths round differently (by ~1e-11)
    floor = np.maximum(1e-3 * np.max(np.abs(np.where(fin, J_each, 0.0)), axis=(0, 2), keepdims=True), 1e-4)
    err = np.abs(np.where(fin, J - J_each, 0.0)) / np.maximum(np.abs(np.where(fin, J_each, 1.0)), floor)
    assert err.max(initial=0.0) <= 1e-6, (J, J_each)
    for i, (ra, rf, g) in enumerate(X):
        try:
            analyse(replace(cfg.design(), rho_a=ra, rho_f=rf, gamma=math.radians(g)), cfg.numerics())
            raised = None
        except InvalidDesign as exc:
            raised = exc.rule
        if ev.valid[i]:
            assert raised is None and ev.rule[i] is None
            assert np.all(np.isfinite(ev.F[i])) and np.all(np.isfinite(ev.G[i]))
        else:
            assert isinstance(ev.rule[i], str) and RULE.match(ev.rule[i]), ev.rule[i]
            assert np.all(np.isnan(ev.F[i])) and np.all(np.isnan(ev.G[i]))
            # a design analyse accepts is invalid for the objectives only when its fitted CS or a metric is missing
            assert ev.rule[i] == raised if raised else (ev.rule[i].startswith("fitted_") or
                                                        ev.rule[i] == "metric_undefined"), (ev.rule[i], raised)


@pytest.mark.parametrize("x", [[math.nan, 0.6, 10.0], [0.6, math.inf, 10.0], [0.6, 0.6, -math.inf]])
def test_objectives_flag_non_finite_variables(x):
    ev = _objectives().evaluate([x, [0.62, 0.62, 11.8]])
    assert ev.valid.tolist() == [False, True] and ev.rule[0] == "not_finite" and np.all(np.isnan(ev.F[0]))


LARGE_COSINE = {"gear": {"module": 1.0, "z_flexspline": 30, "z_circular": 33, "w0_coefficient": 2.0,
                          "wave_generator": "cosine", "kinematics": "exact"},
                 "flexspline": {"addendum": 0.5, "dedendum": 0.5, "thickness_ratio": 0.5, "tangent_above": 0.0,
                                "tangent_below": 0.0, "rim": 1.0, "rho_a": 1.0, "rho_f": 1.0, "gamma_deg": 0.0},
                 "circular": {"addendum": 1.0, "dedendum": 1.0}}


def test_cosine_wave_with_a_large_deformation_is_analysed():
    """w0 / r_m = 0.2: the perimeter is no longer monotone in e up to 3 w0 (the ripples lengthen it again),
    so the old bracket [0, 3 w0] had no sign change and raised ValueError (found by these property tests).
    The curve is the first e of perimeter 2 pi r_m, with rho > 0."""
    from hdopt.model.wave import build_wave

    d = load_config(LARGE_COSINE).design()
    assert 0.19 < d.w0 / d.r_m < 0.21
    w = build_wave(d)
    assert 0 < w.e < 3 * d.w0 and w.r0 - w.e > 0
    t = np.linspace(0.0, 2 * math.pi, 8193)[:-1]
    perimeter = 2 * math.pi * np.mean(np.hypot(w.r0 + w.e * np.cos(2 * t), 2 * w.e * np.sin(2 * t)))
    assert perimeter == pytest.approx(2 * math.pi * d.r_m, rel=1e-12)
    try:
        analyse(d)
    except InvalidDesign as exc:
        assert RULE.match(exc.rule)


def test_no_inextensible_cosine_is_an_invalid_design():
    """From w0 / r_m ~ 0.225 no cosine curve of the right perimeter exists: a named rule, never a crash."""
    data = {**LARGE_COSINE, "gear": {**LARGE_COSINE["gear"], "w0_coefficient": 2.5}}      # w0 / r_m 0.26
    with pytest.raises(InvalidDesign) as exc:
        analyse(load_config(data).design())
    assert exc.value.rule == "cosine_not_inextensible"
    ev = hdopt.Objectives(load_config(data)).evaluate([[1.0, 1.0, 0.0]])
    assert not ev.valid[0] and ev.rule[0] == "cosine_not_inextensible"


_OBJ = []


def _objectives():
    if not _OBJ:
        _OBJ.append(Objectives(hdopt.load_config({})))
    return _OBJ[0]


def test_an_optimisation_over_wide_bounds_records_the_invalid_designs_as_infeasible(tmp_path):
    """`hdopt optimise` over the wide box (small budget, coarse numerics): it completes, every design is in
    evaluations.parquet, the invalid ones (most of this box) valid False, infeasible, status invalid, with
    their rule and NaN objectives; none failed; none on the front."""
    import subprocess
    import sys

    import pandas as pd

    from conftest import REPO

    sets = ["optimise.variables.rho_a=[0.02, 5.0]", "optimise.variables.rho_f=[0.02, 5.0]",
            "optimise.variables.gamma_deg=[-10, 60]", "optimise.pop_size=12", "optimise.generations=2",
            "optimise.seed=3", "analysis.pose_samples=361", "analysis.flank_samples=121",
            "analysis.gap_flank_samples=81", "analysis.gap_pose_samples=91"]
    args = [a for s in sets for a in ("--set", s)]
    r = subprocess.run([sys.executable, "-m", "hdopt.cli", "optimise", str(REPO / "configs" / "seed_pareto.yaml"),
                        "--out", str(tmp_path), *args], capture_output=True, text=True, timeout=600, cwd=tmp_path)
    assert r.returncode == 0, r.stderr + r.stdout
    ev = pd.read_parquet(tmp_path / "evaluations.parquet")
    names = ["backlash_working_mean_um", "backlash_cv", "interference_margin_um", "teeth_in_contact",
             "root_stress_index"]
    assert len(ev) == 24 and set(ev.status) <= {"ok", "invalid"}
    bad = ev[~ev.valid]
    assert len(bad) >= 3                                   # the wide box is mostly impossible teeth
    assert (bad.status == "invalid").all() and not bad.feasible.any()
    assert all(isinstance(rule, str) and RULE.match(rule) for rule in bad.rule), bad.rule.tolist()
    assert bad[names].isna().all().all()
    good = ev[ev.valid]
    assert np.isfinite(good[names].to_numpy()).all() and good.rule.isna().all()
    front = pd.read_csv(tmp_path / "pareto.csv")
    assert front.merge(bad[["rho_a", "rho_f", "gamma_deg"]], on=["rho_a", "rho_f", "gamma_deg"]).empty
