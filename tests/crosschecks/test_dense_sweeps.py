"""The closed forms and refined minima against dense sweeps: the exact gap over the flank, the least gap
over the path."""
import math

import numpy as np
import pytest
from conftest import DESIGNS, cached_analysis
from gapmodel import GapModel

from hdopt.model.wave import to_s2


def _model(a, profile="conjugate"):
    table = a.conjugate_cs.table if profile == "conjugate" else a.fitted_cs.table
    return GapModel(a.tooth, a.wave, table, a.design.r_c, a.numerics.n_gap_flank)


def test_least_gap_is_the_least_over_the_path(seed_analysis):
    for name in ("conjugate", "fitted"):
        b = seed_analysis.backlash[name]
        least = b.least_gap.value
        assert least <= np.nanmin(b.curve_gap) + 1e-15
        assert least <= np.nanmin(b.pairs.gap_right) + 1e-15
        model = _model(seed_analysis, name)
        fine = np.linspace(-math.pi / 2, math.pi / 2, 20001)
        assert np.nanmin(model.gap(fine)) >= least - 2e-6         # nothing below it, to 0.002 um


def _fitted(name):
    a = cached_analysis(name)
    return a, a.fitted_cs.table


@pytest.mark.parametrize("name", DESIGNS)
def test_exact_gap_is_the_least_over_a_dense_sweep_of_the_flank(name):
    """A brute-force check: the least theta_CS(R) - theta_FS over 20,001 flank samples (with the span's ends
    interpolated) is never below the exact gap, and above it by the samples' spacing squared only."""
    from hdopt.model.gap import gap_candidates

    a, table = _fitted(name)
    phi1 = np.linspace(-1.5, 1.5, 151)
    exact = _model(a, "fitted").gap(phi1)
    u = np.linspace(0.0, a.tooth.l3, 20001)
    x1, y1 = a.tooth.point(u)
    x2, y2 = to_s2(a.wave.kinematics(phi1[:, None]), x1[None, :], y1[None, :])
    cands, engaged = gap_candidates(x2, y2, *table.span, lambda R, rows: table.theta_at(R))
    dense = np.full(len(phi1), np.nan)                      # the candidates are the engaged poses'
    dense[engaged] = a.design.r_c * np.min(np.concatenate([v for _, v, _ in cands], axis=1), axis=1)
    assert np.array_equal(np.isfinite(exact), np.isfinite(dense))
    both = np.isfinite(exact)
    assert both.sum() > 50
    d = (dense[both] - exact[both]) * 1e3                    # um
    assert d.min() >= -1e-6 and d.max() <= 1e-4, (d.min(), d.max())
