"""hdopt.optimise helpers: the incremental archive, the hypervolume map, the knee and ASF choices."""
import numpy as np
import pytest

from hdopt.optimise.front import (
    archive_update,
    empty_archive,
    hv_map,
    hypervolume,
    nondominated,
    select,
)
from hdopt.optimise.run import signs

S = signs(["min", "min", "max", "max"])


def brute_nondominated(Fm):
    return [i for i in range(len(Fm))
            if not any(np.all(Fm[j] <= Fm[i]) and np.any(Fm[j] < Fm[i]) for j in range(len(Fm)))]


def test_incremental_archive_is_the_front_of_everything_seen():
    rng = np.random.default_rng(3)
    arc, seen = empty_archive(4, 1), []
    for gen in range(1, 25):
        F = rng.random((30, 4))
        F[rng.random(30) < 0.2] = F[0]                 # repeated designs: equal points do not dominate
        ids = np.arange(30 * gen, 30 * gen + 30)
        arc = archive_update(arc, ids, rng.random((30, 3)), F, rng.random((30, 1)), gen, S)
        seen.append((ids, F))
    ids = np.concatenate([i for i, _ in seen])
    F = np.concatenate([f for _, f in seen])
    expected = ids[brute_nondominated(F * S)]
    assert sorted(arc["ids"]) == sorted(expected)
    assert list(nondominated(F * S)) == brute_nondominated(F * S)
    assert np.all(np.diff(arc["generation"]) >= 0)   # old rows first, then the new ones


def test_hv_map_waits_for_two_different_feasible_designs():
    F = np.array([[60.0, 60.0, -0.05, 0.40]])
    assert hv_map(F, S, None) is None
    assert hv_map(np.r_[F, F], S, None) is None                     # no range at all
    flat = hv_map(np.r_[F, [[50.0, 70.0, -0.05, 0.41]]], S, None)   # the margin has no range: 1e-3 of it
    np.testing.assert_allclose(flat["scale"], [10.0, 10.0, 1e-3, 0.01])
    m = hv_map(np.r_[F, [[50.0, 70.0, -0.01, 0.41]]], S, None)
    np.testing.assert_allclose(m["offset"], [50.0, 60.0, 0.01, -0.41])
    np.testing.assert_allclose(m["scale"], [10.0, 10.0, 0.04, 0.01])
    np.testing.assert_allclose(m["reference"], [61.0, 71.0, -0.054, 0.399])   # 10 % beyond the worst
    # the map's own points: the unit box's HV minus what the two corners leave out
    hv = hypervolume(np.r_[F, [[50.0, 70.0, -0.01, 0.41]]], S, m)
    assert 0.0 < hv < 1.1 ** 4
    ref = np.array([100.0, 100.0, -1.0, 0.3])
    assert hv_map(np.r_[F, [[50.0, 70.0, -0.01, 0.41]]], S, ref)["reference"] == pytest.approx(ref)


def test_hypervolume_of_a_single_point_is_its_box():
    m = {"offset": np.zeros(2), "scale": np.ones(2), "reference_normalised": np.array([1.0, 1.0])}
    assert hypervolume(np.array([[0.25, 0.5]]), np.ones(2), m) == pytest.approx(0.75 * 0.5)
    assert hypervolume(np.array([[-0.25, -0.5]]), -np.ones(2), m) == pytest.approx(0.75 * 0.5)   # 'max' senses


def test_asf_follows_the_weights_and_the_knee_is_a_bend():
    t = np.linspace(0.0, 1.0, 21)
    F = np.c_[t, np.where(t <= 0.5, 1.0 - 1.8 * t, 0.1 - 0.1 * (t - 0.5) / 0.5)]    # a bend at t = 0.5
    s = np.ones(2)
    c = select(F, s, [1.0, 1.0])
    assert c["knee"] == 10 and 10 in c["high_tradeoff"]
    heavy_first = select(F, s, [10.0, 1.0])["asf"]
    heavy_second = select(F, s, [1.0, 10.0])["asf"]
    assert F[heavy_first, 0] < F[heavy_second, 0]                   # the heavier objective is better
    assert select(F[:2], s, [1.0, 1.0])["knee"] is None and select(F[:0], s, [1, 1])["asf"] is None
