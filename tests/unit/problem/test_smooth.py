"""The smooth variant of the objectives (optimise.smoothing_um): bounded, conservative, differentiable."""
import math

import numpy as np
import pytest
from cases import SMOOTH_DESIGNS, TAU, smooth_objectives
from oracles import smooth_elements

import hdopt
from hdopt.engine.analysis import analyse

def test_smooth_values_lie_within_tau_log_n_on_the_conservative_side(smooth, exact):
    S, E = smooth.evaluate(SMOOTH_DESIGNS), exact.evaluate(SMOOTH_DESIGNS)
    assert S.valid.all() and E.valid.all()
    for x, s, e in zip(SMOOTH_DESIGNS, S.F, E.F):
        b = analyse(smooth.design(x), smooth.numerics, profiles=("fitted",)).backlash["fitted"]
        n_pairs = int(b.pairs.engaged.sum())
        n_poses = len(smooth_elements(b))
        assert e[0] <= s[0] <= e[0] + TAU * math.log(n_pairs) + 1e-12          # soft maximum: above
        assert e[1] - TAU * math.log(n_poses) - 1e-12 <= s[1] <= e[1]         # soft minimum: below
        assert s[2] == e[2]                                                    # the mean is not smoothed


def test_a_small_temperature_tends_to_the_exact_metric(exact):
    E = exact.evaluate(SMOOTH_DESIGNS).F
    for tau in (0.05, 0.005):
        S = smooth_objectives(tau).evaluate(SMOOTH_DESIGNS).F
        assert np.all(np.abs(S[:, :2] - E[:, :2]) <= tau * math.log(400) + 1e-12)






def test_negative_temperature_is_a_config_error():
    with pytest.raises(hdopt.ConfigError, match="smoothing_um"):
        smooth_objectives(-1.0)
