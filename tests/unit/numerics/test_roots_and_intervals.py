"""The small numerical helpers: bracketed roots and interval measures."""
import numpy as np
import pytest

from hdopt.numerics.intervals import measure_covered, union_intervals
from hdopt.numerics.roots import bracketed_roots


def test_bracketed_roots_many_at_once():
    c = np.linspace(-0.99, 0.99, 101)
    x = bracketed_roots(lambda x: np.cos(x) - c, np.zeros_like(c), np.full_like(c, np.pi))
    assert np.max(np.abs(x - np.arccos(c))) < 1e-14


def test_bracketed_roots_keep_their_bracket():
    # sin has roots at 0, pi, 2 pi: each bracket must return its own
    a, b = np.array([-1.0, 2.0, 5.0]), np.array([1.0, 4.0, 7.0])
    assert np.allclose(bracketed_roots(np.sin, a, b), [0.0, np.pi, 2 * np.pi], atol=1e-14)


def test_measures_of_interval_unions():
    iv = [(0.0, 2.0), (1.0, 3.0), (2.5, 4.0), (5.0, 6.0)]
    assert measure_covered(iv, 1) == pytest.approx(5.0)
    assert measure_covered(iv, 2) == pytest.approx(1.5)
    assert measure_covered(iv, 3) == pytest.approx(0.0)
    assert union_intervals(iv) == [(0.0, 4.0), (5.0, 6.0)]
