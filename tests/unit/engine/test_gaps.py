"""The gap sources of the engine (engine.gaps): the exact and the sampled gap behind one interface, built in
their constructors and frozen, recorded for the derivatives; their numbers those of the model's formulas."""
import numpy as np
import pytest
from conftest import cached_analysis

from hdopt.engine.batch import Batch
from hdopt.engine.grid import Shared
from hdopt.engine.gaps import ExactGap, SampledGap
from hdopt.model.gap import fitted_overlap

INTERFACE = ("at", "overlap", "zoom", "pairs", "curve", "pair_rows", "lo", "hi")


@pytest.fixture(scope="module")
def recorded():
    a = cached_analysis("seed_base")
    rec = Batch(Shared(a.numerics, a.design.z_f), [a.tooth], [a.design], record=True,
                profiles=("fitted", "conjugate")).run().record
    return a, rec


def test_the_record_holds_each_profiles_source(recorded):
    _, rec = recorded
    assert isinstance(rec.backlash["fitted"].source, ExactGap)
    assert isinstance(rec.backlash["conjugate"].source, SampledGap)
    for prof in ("fitted", "conjugate"):
        src = rec.backlash[prof].source
        assert all(hasattr(src, name) for name in INTERFACE)
        assert src.batch is rec.designs


def test_the_sources_are_frozen(recorded):
    _, rec = recorded
    for src in (rec.backlash[p].source for p in ("fitted", "conjugate")):
        with pytest.raises(AttributeError):
            src.lo = np.zeros(1)
        with pytest.raises(AttributeError):
            src.extra = 1
        with pytest.raises(ValueError):
            src.lo[0] = 0.0
    assert not hasattr(rec.designs, "exact") and not hasattr(rec.designs, "su")      # nothing set on the designs


def test_both_sources_give_the_analysis_numbers(recorded):
    a, rec = recorded
    rd = np.zeros(len(rec.designs.sh.gap_grid), dtype=int)
    for prof in ("fitted", "conjugate"):
        src = rec.backlash[prof].source
        curve = src.curve(np.array([0]))[0]
        assert np.array_equal(curve, a.backlash[prof].curve_gap, equal_nan=True)
        g = src.at(rd, rec.designs.sh.gap_grid)
        assert np.allclose(g, curve, rtol=0.0, atol=1e-12, equal_nan=True)
        x = rec.designs.sh.gap_grid
        zoom = src.zoom(rd, x)
        assert np.array_equal(zoom[0] if isinstance(zoom, tuple) else zoom, g, equal_nan=True)
        rows, pose = src.pair_rows(np.array([0]))
        gp, fields = src.pairs(rows, pose)
        nj = len(rec.designs.sh.phi_j)
        assert np.array_equal(gp[:nj] + gp[nj:], a.backlash[prof].pairs.backlash, equal_nan=True)
        assert set(fields) == ({"u", "kind"} if prof == "fitted" else set())


def test_the_exact_overlap_is_the_models(recorded):
    _, rec = recorded
    src = rec.backlash["fitted"].source
    x = np.linspace(-0.3, 0.3, 7)
    rd = np.zeros(len(x), dtype=int)
    assert np.array_equal(src.overlap(rd, x), fitted_overlap(rec.designs.tooth(rd), rec.designs.kin(x, rd), src.lo[rd], src.hi[rd]))
