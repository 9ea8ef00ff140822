"""hdopt.batch.evaluate_batch: the design-batched evaluate gives Objectives.evaluate's F, G, valid, rule.

Strict: 1e-9 relative per element (no absolute floor), on 240 random designs across the optimisation bounds
plus designs outside them (invalid ones included). With exact_fit (the circles by spline.fit_circle, MINPACK)
every stage is the per-design arithmetic; with the batched Gauss-Newton circles the optimum agrees only to
roundoff (centres within a few ulp), which the interference margin of designs without interference
(~ -0.0007 um, a difference of nearly equal angles) amplifies to ~1e-7 relative: that case is an xfail.
"""
import numpy as np
import pytest

import hdopt
from conftest import REPO
from hdopt import batch

RTOL = 1e-9


@pytest.fixture(scope="module")
def obj():
    return hdopt.Objectives(hdopt.load_config(REPO / "configs" / "seed_base.yaml"))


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
    obj._cache.clear()
    return X, obj.evaluate(X)


def rel_diff(a, b):
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(np.isnan(a) & np.isnan(b), 0.0, np.abs(a - b) / np.abs(b))


def test_exact_fit_equals_per_design_evaluate(obj, reference):
    X, ev = reference
    F, G, valid, rule = batch.evaluate_batch(obj, X, exact_fit=True)
    assert list(valid) == list(ev.valid) and rule == ev.rule
    assert ev.valid.sum() >= 200
    assert np.all(rel_diff(F, ev.F) <= RTOL), np.nanmax(rel_diff(F, ev.F), axis=0)
    assert np.all(rel_diff(G, ev.G) <= RTOL)


def test_gauss_newton_fit_equals_except_the_margin(obj, reference):
    X, ev = reference
    F, G, valid, rule = batch.evaluate_batch(obj, X)
    assert list(valid) == list(ev.valid) and rule == ev.rule
    margin = obj.names.index("interference_margin_um")
    others = [j for j in range(F.shape[1]) if j != margin]
    assert np.all(rel_diff(F[:, others], ev.F[:, others]) <= RTOL), np.nanmax(rel_diff(F, ev.F), axis=0)
    # to roundoff of the fit: ~1e-13 mm on every margin
    assert np.nanmax(np.abs(F[:, margin] - ev.F[:, margin])) < 1e-9


@pytest.mark.xfail(strict=True, reason="the batched Gauss-Newton circles equal MINPACK's only to roundoff; "
                   "a margin of ~-0.0007 um then differs by up to ~1e-7 relative")
def test_gauss_newton_fit_margin_to_1e9(obj, reference):
    X, ev = reference
    F, _, _, _ = batch.evaluate_batch(obj, X)
    margin = obj.names.index("interference_margin_um")
    assert np.all(rel_diff(F[:, margin], ev.F[:, margin]) <= RTOL)


def test_small_chunks_give_the_same_numbers(obj, reference):
    X, ev = reference
    F1, _, v1, r1 = batch.evaluate_batch(obj, X[:30], exact_fit=True, chunk=7)
    assert list(v1) == list(ev.valid[:30]) and r1 == ev.rule[:30]
    assert np.all(rel_diff(F1, ev.F[:30]) <= RTOL)


def test_unsupported_objectives_fall_back_to_the_per_design_path():
    cfg = hdopt.load_config(REPO / "configs" / "seed_base.yaml")
    obj = hdopt.Objectives(cfg, smoothing_um=0.01)
    X = designs()[:3]
    F, G, valid, rule = batch.evaluate_batch(obj, X)
    ev = obj.evaluate(X)
    assert np.array_equal(F, ev.F, equal_nan=True) and batch.last_stats["fallback"] == {i: "unsupported_objectives" for i in range(3)}
