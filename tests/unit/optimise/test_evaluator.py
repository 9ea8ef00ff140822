"""hdopt.evaluator: batches, the per-design failure record, the fault-injection hook (serial, in-process)."""
import numpy as np
import pytest
from conftest import REPO

import hdopt
from hdopt.optimise.evaluator import (
    FAILED,
    INVALID,
    OK,
    Evaluator,
    evaluate_batch,
    partition,
)

FAST = ["analysis.pose_samples=361", "analysis.flank_samples=121", "analysis.gap_flank_samples=81",
        "analysis.gap_pose_samples=91"]
X = np.array([[0.62, 0.62, 11.8], [0.5, 0.7, 9.0], [0.2, 0.2, 80.0], [0.7, 0.5, 14.0]])


@pytest.fixture(scope="module")
def config():
    return hdopt.load_config(REPO / "configs" / "seed_base.yaml", FAST).as_dict()


@pytest.mark.parametrize("n,size,slots", [(0, None, 1), (1, None, 1), (7, None, 2), (8, None, 2), (100, None, 1),
                                          (100, None, 3), (10, 3, 1), (10, 20, 2)])
def test_partition_covers_every_design_once(n, size, slots):
    parts = partition(n, size, slots)
    covered = [i for s in parts for i in range(s.start, s.stop)]
    assert covered == list(range(n))
    if size is None and n:
        assert len(parts) == min(n, slots)            # by default one batch a worker
    elif n:
        assert max(s.stop - s.start for s in parts) == min(size, n)


def test_batch_equals_objectives_and_flags_invalid(config):
    r = evaluate_batch(config, X, 40)
    ev = hdopt.Objectives(hdopt.load_config(config)).evaluate(X)
    assert list(r.ids) == [40, 41, 42, 43]
    assert r.status == [OK, OK, INVALID, OK]
    assert r.rule[2] == ev.rule[2] and r.rule[2] is not None
    np.testing.assert_array_equal(r.F[ev.valid], ev.F[ev.valid])
    assert np.isnan(r.F[2]).all() and r.error == [None] * 4


def test_injected_failure_is_recorded_and_the_rest_evaluated(config, monkeypatch):
    clean = evaluate_batch(config, X, 0)
    monkeypatch.setenv("HDOPT_FAULT_INJECT", "raise:11")
    r = evaluate_batch(config, X, 10)
    assert r.status == [OK, FAILED, INVALID, OK]
    assert "RuntimeError: injected fault" in r.error[1] and "11" in r.error[1]
    assert np.isnan(r.F[1]).all() and np.isnan(r.G[1]).all()
    np.testing.assert_array_equal(r.F[[0, 3]], clean.F[[0, 3]])


def test_serial_evaluator_is_the_batches_in_order(config):
    ev = Evaluator(config, 4, 1, batch_size=3)
    r = ev.evaluate(X, 5)
    one = evaluate_batch(config, X, 5)
    assert list(r.ids) == [5, 6, 7, 8] and r.status == one.status
    np.testing.assert_array_equal(np.nan_to_num(r.F, nan=-1.0), np.nan_to_num(one.F, nan=-1.0))


@pytest.mark.parametrize("spec", ["explode:3", "raise:", "raise:three", "kill"])
def test_bad_fault_spec_is_a_config_error(config, monkeypatch, spec):
    monkeypatch.setenv("HDOPT_FAULT_INJECT", spec)
    with pytest.raises(hdopt.ConfigError) as e:
        evaluate_batch(config, X[:1], 3)
    assert e.value.key == "HDOPT_FAULT_INJECT"


def test_kill_needs_a_state_folder(config, monkeypatch):
    monkeypatch.setenv("HDOPT_FAULT_INJECT", "kill:0")
    monkeypatch.delenv("HDOPT_FAULT_STATE", raising=False)
    with pytest.raises(hdopt.ConfigError) as e:
        evaluate_batch(config, X[:1], 0)
    assert e.value.key == "HDOPT_FAULT_STATE"


def test_kill_marker_makes_it_once_only(config, monkeypatch, tmp_path):
    (tmp_path / "kill-0").touch()               # already killed once: the retry evaluates
    monkeypatch.setenv("HDOPT_FAULT_INJECT", "kill:0")
    monkeypatch.setenv("HDOPT_FAULT_STATE", str(tmp_path))
    assert evaluate_batch(config, X[:1], 0).status == [OK]
