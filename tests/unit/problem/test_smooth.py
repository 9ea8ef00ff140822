"""The smooth variant of the objectives (optimise.smoothing_um): bounded, conservative, differentiable."""
import math

import numpy as np
import pytest
from conftest import REPO

import hdopt
from hdopt.engine.analysis import analyse
from hdopt.engine.backlash import smooth_elements

TAU = 0.5     # um

DESIGNS = np.array([[0.62, 0.62, 11.8],      # runs into the CS by 3 um: an end of engagement
                    [0.5, 0.8, 14.0],        # 14.8 um of clearance at a dip beyond the exit wall
                    [0.7, 0.55, 9.5]])


def objectives(tau):
    cfg = hdopt.load_config(REPO / "configs" / "seed_base.yaml",
                            ["optimise.objectives=[backlash_max_um, interference_margin_um, backlash_mean_um]",
                             f"optimise.smoothing_um={tau}"])
    return hdopt.Objectives(cfg)


@pytest.fixture(scope="module")
def smooth():
    return objectives(TAU)


@pytest.fixture(scope="module")
def exact():
    return objectives(0.0)


def test_smooth_values_lie_within_tau_log_n_on_the_conservative_side(smooth, exact):
    S, E = smooth.evaluate(DESIGNS), exact.evaluate(DESIGNS)
    assert S.valid.all() and E.valid.all()
    for x, s, e in zip(DESIGNS, S.F, E.F):
        b = analyse(smooth._design(x), smooth.numerics, profiles=("fitted",)).backlash["fitted"]
        n_pairs = int(b.pairs.engaged.sum())
        n_poses = len(smooth_elements(b))
        assert e[0] <= s[0] <= e[0] + TAU * math.log(n_pairs) + 1e-12          # soft maximum: above
        assert e[1] - TAU * math.log(n_poses) - 1e-12 <= s[1] <= e[1]         # soft minimum: below
        assert s[2] == e[2]                                                    # the mean is not smoothed


def test_a_small_temperature_tends_to_the_exact_metric(exact):
    E = exact.evaluate(DESIGNS).F
    for tau in (0.05, 0.005):
        S = objectives(tau).evaluate(DESIGNS).F
        assert np.all(np.abs(S[:, :2] - E[:, :2]) <= tau * math.log(400) + 1e-12)






def test_negative_temperature_is_a_config_error():
    with pytest.raises(hdopt.ConfigError, match="smoothing_um"):
        objectives(-1.0)
