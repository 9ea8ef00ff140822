"""The engine run on many designs at once (Objectives.evaluate's default path) gives each design the F, G,
valid, rule of its own batch of one (`analyse`: `oracles.evaluate_each`): no design's numbers depend on the
others in its batch.

Strict: 1e-9 relative per element (no absolute floor), on 240 random designs across the optimisation bounds
plus designs outside them (invalid ones included), for the old and the new default objectives (MODEL.md §8),
the least gap, the backlash maximum and the working zone's maximum besides. The least gap of a design touching its CS (~ -0.0003 um, a difference of nearly
equal angles) shows any difference of arithmetic, so this holds only because every stage, the circle fit
included, is elementwise the per-design arithmetic.
"""
import numpy as np
import pytest
from conftest import REPO
from oracles import engine_errors, evaluate_each, jacobian_each

import hdopt

RTOL = 1e-9


@pytest.fixture(scope="module")
def obj():
    return hdopt.Objectives(hdopt.load_config(REPO / "configs" / "seed_base.yaml", [
        "optimise.objectives=[backlash_mean_um, backlash_std_um, interference_margin_um, conjugate_length_mm, "
        "least_gap_um, backlash_max_um, backlash_working_mean_um, backlash_working_max_um, backlash_cv, "
        "teeth_in_contact, root_stress_index, conjugate_backlash_working_mean_um, conjugate_backlash_cv]"]))


def designs():
    rng = np.random.default_rng(11)
    n = 240
    X = np.c_[rng.uniform(0.45, 0.85, n), rng.uniform(0.45, 0.85, n), rng.uniform(7.0, 16.0, n)]
    outside = [[0.3, 0.6, 11.8], [1.1, 0.62, 11.8], [0.62, 1.2, 11.8], [0.62, 0.3, 11.8], [0.62, 0.62, 4.0],
               [0.62, 0.62, 20.0], [0.62, 0.62, 30.0], [-0.1, 0.62, 11.8], [0.62, 0.62, 95.0],
               [np.nan, 0.62, 11.8], [0.4, 0.9, 6.0], [0.9, 0.4, 17.0]]
    return np.r_[X, outside]


@pytest.fixture(scope="module")
def reference(obj):
    X = designs()
    return X, evaluate_each(obj, X)


def rel_diff(a, b):
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where((np.isnan(a) & np.isnan(b)) | (a == b), 0.0, np.abs(a - b) / np.abs(b))


def test_batch_equals_per_design_evaluate(obj, reference):
    X, ev = reference
    e = obj.evaluate(X)                                 # the default path: batched
    F, G, valid, rule = e.F, e.G, e.valid, e.rule
    assert not engine_errors(e)
    assert list(valid) == list(ev.valid) and rule == ev.rule
    assert ev.valid.sum() >= 200
    assert np.all(rel_diff(F, ev.F) <= RTOL), np.nanmax(rel_diff(F, ev.F), axis=0)
    assert np.all(rel_diff(G, ev.G) <= RTOL)


def test_small_chunks_give_the_same_numbers(obj, reference):
    X, ev = reference
    e = obj.evaluate(X[:30], chunk=7)
    F1, v1, r1 = e.F, e.valid, e.rule
    assert list(v1) == list(ev.valid[:30]) and r1 == ev.rule[:30]
    assert np.all(rel_diff(F1, ev.F[:30]) <= RTOL)


def test_every_metric_and_the_smooth_variant_in_the_batch_equal_the_per_design_ones():
    """The metrics of the engine's full mode (double contact, the fit's deviation), the conjugate profile's
    and the smooth maximum and margin: from the batch as from each design's own analysis."""
    cfg = hdopt.load_config(REPO / "configs" / "seed_base.yaml", [
        "optimise.objectives=[double_contact_length_mm, fitted_cs_max_dev_um, conjugate_backlash_max_um, "
        "conjugate_interference_margin_um, fitted_interference_margin_um, blank_zone_deg]"])
    X = designs()[:40]
    for tau in (0.0, 0.05):
        obj = hdopt.Objectives(cfg, smoothing_um=tau)
        e = obj.evaluate(X)
        F = e.F
        assert not engine_errors(e)
        ev = evaluate_each(obj, X)
        assert np.all(rel_diff(F, ev.F) <= 1e-12), np.nanmax(rel_diff(F, ev.F), axis=0)
        assert np.isfinite(F[ev.valid]).all() and ev.valid.sum() >= 30


def test_batched_jacobian_equals_the_per_design_derivatives(obj):
    """Objectives.jacobian of all designs at once against each design's batch of one (`jacobian_each`):
    no design's derivatives depend on the others in its batch - 1e-6 relative (1e-3 of the
    objective's largest derivative as the floor: a vanishing entry is a difference of large terms)."""

    X = designs()[::4]
    J, J_each = obj.jacobian(X), jacobian_each(obj, X)
    assert np.array_equal(np.isnan(J), np.isnan(J_each))          # an engine error fails its whole batch's rows
    ok = np.isfinite(J_each).all(axis=(1, 2))
    assert ok.sum() >= 50
    scale = np.abs(J_each[ok]).max(axis=(0, 2))[None, :, None]
    err = np.abs(J[ok] - J_each[ok]) / np.maximum(np.abs(J_each[ok]), 1e-3 * scale)
    assert err.max() <= 1e-6, err.max(axis=(0, 2))


def test_any_design_parameter_may_vary_within_a_batch():
    """Designs of one batch that differ in module, w0, the heights, the tangent, the thickness and the CS
    band (each its own wave generator) get each its own analysis' numbers, bit for bit."""
    import math
    from dataclasses import replace

    from hdopt.engine.analysis import analyse
    from hdopt.engine.batch import Batch
    from hdopt.engine.grid import Shared
    from hdopt.metrics import PROFILES, flat_metrics
    from hdopt.model.profile import FlexsplineTooth

    base = hdopt.load_config(REPO / "configs" / "seed_base.yaml").design()
    rng = np.random.default_rng(2)
    designs = []
    for _ in range(12):
        m = base.m * rng.uniform(0.9, 1.1)
        designs.append(replace(base, m=m, w0=rng.uniform(0.8, 1.2) * m, ha=rng.uniform(0.5, 0.7),
                               hf=rng.uniform(0.7, 0.9), tb=rng.uniform(0.1, 0.2), ks=rng.uniform(0.45, 0.55),
                               ha_c=rng.uniform(0.5, 0.7), hf_c=rng.uniform(0.7, 0.9),
                               rho_a=rng.uniform(0.45, 0.85) * m / 0.32, rho_f=rng.uniform(0.45, 0.85) * m / 0.32,
                               gamma=math.radians(rng.uniform(7, 16))))
    sh = Shared(hdopt.Numerics(), base.z_f)
    res = Batch(sh, [FlexsplineTooth.from_design(d) for d in designs], designs, profiles=PROFILES, full=True).run()
    assert len(sh.waves) == len(designs)
    checked = 0
    for j, d in enumerate(designs):
        try:
            want = flat_metrics(analyse(d))
        except hdopt.InvalidDesign as exc:
            assert res.invalid[j] == exc.rule
            continue
        got = flat_metrics(hdopt.Analysis(d, hdopt.Numerics(), wave=sh.waves[sh.wave_index(d)], **res.parts[j]))
        assert all(got[k] == want[k] or (np.isnan(got[k]) and np.isnan(want[k])) for k in want), d
        checked += 1
    assert checked >= 8
