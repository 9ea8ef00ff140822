"""hdopt.optimise.diagnostics (MODEL.md §8): the front diagnostics on synthetic fronts whose correlations and
shares at the bounds are known by construction, and the cases where there is little or nothing to tell."""
import json
import math

import numpy as np
import pandas as pd
import pytest
from scipy.stats import spearmanr

from hdopt.optimise.diagnostics import front_diagnostics, from_run

BOX = {"rho_a": (0.45, 0.85), "rho_f": (0.45, 0.85), "gamma_deg": (7.0, 16.0)}


def inside(rng, n):
    """n designs well inside BOX (10 % from each bound)."""
    lo, hi = np.array([b for b in BOX.values()]).T
    return lo + (0.1 + 0.8 * rng.random((n, 3))) * (hi - lo)


def strict_json(d):
    """d as strict JSON (no NaN): what write_json and the page need; it must round-trip."""
    text = json.dumps(d, allow_nan=False)
    assert json.loads(text) == d
    return text


def test_monotone_functions_of_each_other_rank_alike_and_are_warned():
    rng = np.random.default_rng(1)
    a = rng.random(200)
    F = np.c_[a, np.exp(3 * a), rng.random(200)]                    # b a monotone function of a, c independent
    d = front_diagnostics(F, ["a", "b", "c"], inside(rng, 200), BOX, ["min", "min", "min"])
    assert d["spearman"]["a"]["b"] == pytest.approx(1.0, abs=1e-12) == d["spearman"]["b"]["a"]
    assert abs(d["spearman"]["a"]["c"]) < 0.2
    assert d["spearman"]["a"]["c"] == pytest.approx(spearmanr(a, F[:, 2]).statistic, abs=1e-12)
    assert d["effective_dimension"] == 2                            # a and b are one direction
    assert d["eigen_shares"] == sorted(d["eigen_shares"], reverse=True)
    assert sum(d["eigen_shares"]) == pytest.approx(1.0)
    assert d["eigen_shares"][0] == pytest.approx((2 + abs(d["spearman"]["a"]["c"])) / 3, abs=0.02)
    redundant = [w for w in d["warnings"] if "rank the front" in w]
    assert redundant == ["a and b rank the front alike (ρ = 1.0000): one of them adds nothing"]
    strict_json(d)


def test_a_monotone_pair_in_opposite_senses_is_one_trade_off_curve():
    rng = np.random.default_rng(2)
    a = rng.random(100)
    F = np.c_[a, 5 - a ** 2]                            # b falls as a rises: rho -1
    d = front_diagnostics(F, ["a", "b"], inside(rng, 100), BOX, ["min", "min"])
    assert d["spearman"]["a"]["b"] == pytest.approx(-1.0, abs=1e-12)
    assert d["effective_dimension"] == 1 and d["eigen_shares"] == pytest.approx([1.0, 0.0], abs=1e-12)
    (w,) = d["warnings"]
    assert w.startswith("a and b rank the front in reverse order (ρ = -1.0000; a is minimised, b minimised)")
    assert "one trade-off curve" not in w and "along one curve" in w
    # the same front with b maximised: both better together, one adds nothing
    d = front_diagnostics(F, ["a", "b"], inside(rng, 100), BOX, ["min", "max"])
    assert d["warnings"] == ["a and b rank the front in reverse order (ρ = -1.0000): one of them adds nothing"]


def test_independent_objectives_trade_and_are_not_warned():
    rng = np.random.default_rng(3)
    F = rng.random((400, 4))
    d = front_diagnostics(F, list("abcd"), inside(rng, 400), BOX)
    rho = np.array([[d["spearman"][a][b] for b in "abcd"] for a in "abcd"])
    off = rho[~np.eye(4, dtype=bool)]
    assert np.all(np.abs(off) < 0.15) and np.allclose(rho, rho.T) and np.all(np.diag(rho) == 1.0)
    assert np.allclose(rho, pd.DataFrame(F).corr(method="spearman").to_numpy(), atol=1e-12)
    assert d["effective_dimension"] == 4
    assert d["warnings"] == []
    assert d["summary"].startswith("effective dimension 4 of 4 objectives; largest |ρ| ")
    top = max(abs(v) for v in off)
    assert f"{top:.4f}" in d["summary"]


def test_shares_at_the_bounds_are_counted_within_two_percent_of_the_box_width():
    rng = np.random.default_rng(4)
    n = 200
    X = inside(rng, n)
    X[:150, 0] = 0.45 + 0.019 * 0.40 * rng.random(150)        # 150 of 200 within 2 % of rho_a's lower bound
    X[:10, 2] = 16.0 - 0.5 * 0.02 * 9.0                        # 10 within 2 % of gamma's upper bound
    X[10:20, 2] = 16.0 - 1.01 * 0.02 * 9.0                     # 10 just outside the band: not counted
    X[:60, 1] = 0.85                                           # 60 (30 %) exactly at rho_f's upper bound
    d = front_diagnostics(rng.random((n, 2)), ["a", "b"], X, BOX)
    assert d["at_bounds"]["rho_a"] == {"lower": 0.75, "upper": 0.0}
    assert d["at_bounds"]["gamma_deg"] == {"lower": 0.0, "upper": 0.05}
    assert d["at_bounds"]["rho_f"] == {"lower": 0.0, "upper": 0.3}
    bounds = [w for w in d["warnings"] if "bound" in w]
    assert bounds == ["rho_a sits at its lower bound on 75 % of the front: the box, not the physics, decides it",
                      "rho_f sits at its upper bound on 30 % of the front: the box, not the physics, decides it"]


def test_a_quarter_exactly_is_not_more_than_a_quarter():
    rng = np.random.default_rng(5)
    X = inside(rng, 100)
    X[:25, 0] = 0.45
    d = front_diagnostics(rng.random((100, 2)), ["a", "b"], X, BOX)
    assert d["at_bounds"]["rho_a"]["lower"] == 0.25 and d["warnings"] == []


def test_a_constant_objective_is_undefined_not_nan():
    rng = np.random.default_rng(6)
    F = np.c_[rng.random(50), np.full(50, 2.5), rng.random(50)]
    d = front_diagnostics(F, ["a", "flat", "c"], inside(rng, 50), BOX)
    assert all(v is None for v in d["spearman"]["flat"].values())
    assert d["spearman"]["a"]["flat"] is None and d["spearman"]["a"]["a"] == 1.0
    assert d["effective_dimension"] == 2 and len(d["eigen_shares"]) == 2    # of the two that vary
    assert any(w.startswith("flat is the same on every front design (2.5): its rank correlation is undefined")
               for w in d["warnings"])
    assert "NaN" not in strict_json(d)


def test_every_objective_constant():
    rng = np.random.default_rng(7)
    d = front_diagnostics(np.ones((5, 2)), ["a", "b"], inside(rng, 5), BOX)
    assert d["effective_dimension"] == 0 and d["eigen_shares"] == []
    assert sum("the same on every front design" in w for w in d["warnings"]) == 2
    strict_json(d)


@pytest.mark.parametrize("n", [0, 1, 2])
def test_a_front_of_fewer_than_three_designs_says_so(n):
    rng = np.random.default_rng(8)
    d = front_diagnostics(rng.random((n, 3)), ["a", "b", "c"], inside(rng, n), BOX)
    assert d["designs"] == n and d["effective_dimension"] is None and d["eigen_shares"] == []
    assert all(v is None for row in d["spearman"].values() for v in row.values())
    assert ("empty" if n == 0 else "too small") in d["warnings"][0]
    if n == 0:
        assert d["at_bounds"]["rho_a"] == {"lower": None, "upper": None}
    else:
        assert d["at_bounds"]["rho_a"]["lower"] == 0.0
    strict_json(d)


def test_one_objective_only():
    rng = np.random.default_rng(9)
    d = front_diagnostics(rng.random(20), ["a"], inside(rng, 20), BOX)
    assert d["spearman"] == {"a": {"a": 1.0}}
    assert d["effective_dimension"] == 1 and d["eigen_shares"] == [1.0]
    assert d["warnings"] == ["one objective only (a): there is no trade-off between objectives to diagnose"]
    assert "largest" not in d["summary"]


def test_bad_input_is_a_clear_error():
    rng = np.random.default_rng(10)
    X = inside(rng, 10)
    with pytest.raises(ValueError, match=r"do not fit the 3 objective names"):
        front_diagnostics(rng.random((10, 2)), ["a", "b", "c"], X, BOX)
    with pytest.raises(ValueError, match="10 rows of objectives but 9 rows of variables"):
        front_diagnostics(rng.random((10, 2)), ["a", "b"], X[:9], BOX)
    F = rng.random((10, 2))
    F[3, 1] = math.nan
    with pytest.raises(ValueError, match="objective b: non-finite"):
        front_diagnostics(F, ["a", "b"], X, BOX)
    with pytest.raises(ValueError, match=r"variable gamma_deg: bounds \[16.0, 7.0\] are not a box"):
        front_diagnostics(rng.random((10, 2)), ["a", "b"], X, {**BOX, "gamma_deg": (16.0, 7.0)})
    with pytest.raises(ValueError, match="senses"):
        front_diagnostics(rng.random((10, 2)), ["a", "b"], X, BOX, ["min", "up"])
    with pytest.raises(ValueError, match="repeat"):
        front_diagnostics(rng.random((10, 2)), ["a", "a"], X, BOX)


def test_from_run_reads_the_box_of_run_json_or_of_its_config():
    rng = np.random.default_rng(11)
    X = inside(rng, 30)
    X[:20, 2] = 7.0
    front = pd.DataFrame({"rho_a": X[:, 0], "rho_f": X[:, 1], "gamma_deg": X[:, 2],
                          "backlash_mean_um": rng.random(30), "interference_margin_um": rng.random(30)})
    run = {"objectives": ["backlash_mean_um", "interference_margin_um"], "senses": ["min", "max"],
           "variables": {k: list(v) for k, v in BOX.items()}}
    want = front_diagnostics(front[run["objectives"]].to_numpy(), run["objectives"], X, BOX, run["senses"])
    assert from_run(run, front) == want and want["at_bounds"]["gamma_deg"]["lower"] == pytest.approx(20 / 30)
    old = {"objectives": run["objectives"], "senses": run["senses"],      # a run.json without "variables"
           "config": {"optimise": {"variables": {k: list(v) for k, v in BOX.items()}}}}
    assert from_run(old, front) == want
    with pytest.raises(KeyError, match="pareto.csv has no column interference_margin_um"):
        from_run(run, front.drop(columns="interference_margin_um"))


def test_the_cli_says_the_warnings_or_that_the_objectives_trade():
    from hdopt.cli import diagnostics_lines

    rng = np.random.default_rng(12)
    trade = front_diagnostics(rng.random((300, 3)), ["a", "b", "c"], inside(rng, 300), BOX)
    (line,) = diagnostics_lines(trade)
    assert line.startswith("front diagnostics: the objectives trade (effective dimension 3 of 3 objectives; "
                           "largest |ρ| ")
    a = rng.random(300)
    X = inside(rng, 300)
    X[:, 1] = 0.85
    warned = front_diagnostics(np.c_[a, a ** 2], ["a", "b"], X, BOX)
    lines = diagnostics_lines(warned)
    assert len(lines) == 1 + len(warned["warnings"]) == 3
    assert "effective dimension 1 of 2 objectives" in lines[0]
    assert all(w in line for w, line in zip(warned["warnings"], lines[1:]))
    assert diagnostics_lines(None) == []
