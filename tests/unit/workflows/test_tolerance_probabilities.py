"""MODEL.md §11's two probabilities of a tolerance run (`workflows.tolerance.probabilities`) and the rule
of a sample that does not mesh (`mesh_rule`), on values made up for the purpose."""
from __future__ import annotations

import math

import numpy as np
import pytest

from hdopt.workflows.tolerance import INTERFERENCE_THRESHOLD_UM, mesh_rule, probabilities


def test_interference_counts_the_margin_below_zero_and_overlap_the_least_gap_below_its_threshold():
    # a value on a threshold does not count (strictly below); -0.0 is not below 0
    margin = [-1.0, 0.0, -0.0, 0.5, -1e-9, 3.0]
    least = [-0.02, -0.01, 0.0, -5.0, 2.0, -0.010000001]
    p = probabilities(margin, least, -0.01)
    assert INTERFERENCE_THRESHOLD_UM == 0.0 and p["interference_threshold_um"] == 0.0
    assert p["overlap_threshold_um"] == -0.01
    assert (p["interfering_samples"], p["overlapping_samples"], p["probability_samples"]) == (2, 3, 6)
    assert p["interference_probability"] == 2 / 6 and p["overlap_probability"] == 3 / 6


def test_the_two_are_not_the_same_count():
    """A design in contact at the major axis: every sample's least gap is its designed contact pushed a
    little (overlap), but only one sample's margin is negative (interference)."""
    p = probabilities([4.0, 2.5, -0.3, 1.0], [-0.5, -0.2, -0.3, -0.1], -0.001)
    assert p["overlap_probability"] == 1.0 and p["interference_probability"] == 0.25


def test_no_sample_gives_nan_probabilities_and_zero_counts():
    p = probabilities([], [], -0.01)
    assert math.isnan(p["interference_probability"]) and math.isnan(p["overlap_probability"])
    assert (p["interfering_samples"], p["overlapping_samples"], p["probability_samples"]) == (0, 0, 0)


@pytest.mark.parametrize("margin, least", [([1.0, np.nan], [0.0, 0.0]), ([1.0, 2.0], [np.nan, 0.0]),
                                           ([1.0, -np.inf], [0.0, 0.0]), ([1.0], [0.0, 0.0])])
def test_a_value_that_is_not_finite_is_refused_not_counted_as_clear(margin, least):
    with pytest.raises(ValueError, match="finite"):
        probabilities(margin, least, -0.01)


def test_the_rule_of_a_sample_that_does_not_mesh():
    assert mesh_rule(-3.1, -3.1) is None and mesh_rule(0.0, 2.0) is None
    assert mesh_rule(math.nan, math.nan) == "flank_not_engaged"
    assert mesh_rule(math.nan, 1.0) == "flank_not_engaged"
    assert mesh_rule(-0.001, math.nan) == "margin_undefined"
