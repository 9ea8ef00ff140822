"""Each stage's derivative beside its value, checked on its own against central differences (OpenMDAO's
check_partials): `engine.backlash.pair_stats` and `numerics.intervals.measure_covered` on random inputs, and,
through recorded batches of the seed design (configs/seed_base.yaml; p = rho_a, rho_f, gamma) and its
neighbours, the derivatives' stages (`derivatives.zones`, `profiles`, `gaps`) against the engine's own
numbers."""
import math

import numpy as np
import pytest
from conftest import REPO
from gradcheck import central_differences

from hdopt.config import load_config
from hdopt.derivatives.batch_grad import BatchGradients
from hdopt.engine.backlash import PAIR_STATS, pair_stats
from hdopt.engine.batch import drive
from hdopt.numerics.intervals import measure_covered
from hdopt.problem.objectives import Objectives

H = 1e-6                 # the central differences' step of the random inputs' p


# -- pair_stats -----------------------------------------------------------------------------------------------
def random_pairs(seed: int, rows: int = 40, pairs: int = 9, n: int = 3):
    """Backlash B(p) = B0 exp(A p) (rows, pairs) at p = 0 and its d/dp, engaged pairs (a row with none, a row
    with no working pair, a row with one pair, a row whose max is a tie), the working zone's pairs."""
    rng = np.random.default_rng(seed)
    B0 = rng.uniform(0.005, 0.05, (rows, pairs))
    A = rng.normal(size=(rows, pairs, n))
    engaged = rng.random((rows, pairs)) > 0.3
    working = np.arange(pairs) < 4
    engaged[0] = False
    engaged[1] = ~working
    engaged[2] = np.arange(pairs) == 5
    engaged[3] = True
    B0[3, 2] = B0[3, 6] = B0[3].max() + 0.01
    engaged[4] = True
    B0[4, 1] = B0[4, 3] = B0[4, :4].max() + 0.01          # a tie in the working max (and the max)

    def backlash(p):
        return np.where(engaged, B0 * np.exp(A @ p), np.nan)

    return backlash, B0[..., None] * A, engaged, working


def test_pair_stats_values_are_unchanged_by_the_derivative():
    backlash, dB, engaged, working = random_pairs(1)
    B = backlash(np.zeros(3))
    stats, d_stats = pair_stats(B, engaged, working, np.where(engaged[..., None], dB, np.nan))
    np.testing.assert_array_equal(stats, pair_stats(B, engaged, working))
    assert d_stats.shape == (len(B), len(PAIR_STATS), 3)


def test_pair_stats_derivative_against_central_differences():
    for seed in range(5):
        backlash, dB, engaged, working = random_pairs(seed)
        stats, d_stats = pair_stats(backlash(np.zeros(3)), engaged, working, np.where(engaged[..., None], dB, np.nan))
        fd = np.stack([(pair_stats(backlash(H * e), engaged, working) - pair_stats(backlash(-H * e), engaged, working))
                       / (2 * H) for e in np.eye(3)], axis=-1)
        smooth = np.ones(len(stats), bool)
        smooth[[3, 4]] = False                                  # the ties: the max is not differentiable
        np.testing.assert_allclose(d_stats[smooth], fd[smooth], rtol=1e-6, atol=1e-9)
        np.testing.assert_allclose(d_stats[~smooth][:, 1:5], fd[~smooth][:, 1:5], rtol=1e-6, atol=1e-9)


def test_pair_stats_derivative_special_rows():
    backlash, dB, engaged, working = random_pairs(2)
    stats, d = pair_stats(backlash(np.zeros(3)), engaged, working, np.where(engaged[..., None], dB, np.nan))
    assert np.isnan(stats[0]).all() and np.isnan(d[0]).all()                 # no engaged pair
    assert np.isnan(d[1, 4:]).all() and np.isfinite(d[1, :4]).all()          # no working pair
    assert stats[2, 2] == 0.0 and np.all(d[2, 2] == 0.0)                       # one pair: std 0
    np.testing.assert_array_equal(d[2, 0], dB[2, 5])
    np.testing.assert_array_equal(d[3, 0], dB[3, 2])                           # a tie: the first's
    np.testing.assert_array_equal(d[4, 5], dB[4, 1])


# -- measure_covered -------------------------------------------------------------------------------------------
def random_intervals(rng, m: int = 7, n: int = 3):
    """Intervals (m, 2) with ends moving by A (m, 2, n): two share a start and two touch (an end on a start),
    each shared end moving as one."""
    a = np.sort(rng.uniform(0.0, 10.0, (m, 2)), axis=1)
    A = rng.normal(size=(m, 2, n))
    a[1, 0], A[1, 0] = a[0, 0], A[0, 0]
    a[3, 0], A[3, 0] = a[2, 1], A[2, 1]
    for i in (1, 3):
        a[i, 1] = max(a[i, 1], a[i, 0] + 0.5)
    return a, A


@pytest.mark.parametrize("k", [1, 2])
def test_measure_covered_gradient_against_central_differences(k):
    rng = np.random.default_rng(10 + k)
    for _ in range(30):
        a, A = random_intervals(rng)

        def measure(p):
            return measure_covered([tuple(iv) for iv in a + A @ p], k)

        value, grad = measure_covered([tuple(iv) for iv in a], k, A, tol=1e-12)
        assert value == measure(np.zeros(3))
        fd = np.array([(measure(H * e) - measure(-H * e)) / (2 * H) for e in np.eye(3)])
        np.testing.assert_allclose(grad, fd, atol=1e-7)


def test_measure_covered_gradient_of_no_interval():
    value, grad = measure_covered([], 1, np.zeros((0, 2, 4)))
    assert value == 0.0 and np.array_equal(grad, np.zeros(4))


# -- the derivatives' stages through recorded batches -----------------------------------------------------------
@pytest.fixture(scope="module")
def seed():
    """The seed design's objectives, its variables x0 (rho_a, rho_f mm, gamma deg), and x -> the record of a
    batch (`engine.batch.Record`)."""
    obj = Objectives(load_config(REPO / "configs" / "seed_base.yaml"))
    d = obj.base
    x0 = np.array([d.rho_a, d.rho_f, math.degrees(d.gamma)])

    def batch(X):
        out = []
        rule = [None] * len(X)
        drive(obj.numerics, [obj.design(x) for x in X], len(X), rule, lambda res: res.record,
              lambda i, j, rec: out.append(rec), profiles=("fitted", "conjugate"), record=True)
        assert all(r is None for r in rule) and all(b is out[0] for b in out)
        return out[0]

    return obj, x0, batch


def per_x(J):
    """d/dp (..., 3) -> d/dx: gamma in degrees."""
    return J * np.array([1.0, 1.0, math.pi / 180.0])


def own(b, key, d):
    """The indices of design d's elements of record part key (pieces or points), in their order."""
    return np.nonzero(getattr(b, key).gid == d)[0]


def check(f, J, x0, rtol=1e-4, atol=1e-7, judged=0.9, steps=(1e-5, 1e-6)):
    """J (k, 3) against central differences of f (X -> (len(X), k): the engine's numbers of designs X) at
    x0, steps `steps` (times max(|x|, 1)): an entry where the two agree within 1e-3 (relative, or
    atol) is smooth there and must match the smaller step's within rtol (or atol: the engine's roundoff,
    ~1e-13 mm, over the step); at least `judged` of the entries must be smooth."""
    J = np.asarray(J, float)
    scale = np.maximum(np.abs(x0), 1.0)
    D1, D2 = central_differences(f, x0, [h * scale for h in steps], batched=True)
    smooth = np.abs(D1 - D2) <= 1e-3 * np.abs(D2) + atol
    assert smooth.mean() >= judged, f"only {smooth.mean():.0%} of the entries are smooth"
    err = np.abs(J - D2) - rtol * np.abs(D2) - atol
    bad = smooth & (err > 0)
    assert not bad.any(), f"mismatch at {np.argwhere(bad).tolist()}: {J[bad]} vs {D2[bad]}"


def test_piece_ends_against_the_engine(seed):
    obj, x0, batch = seed
    b = batch(x0[None])
    bg = BatchGradients(b, obj.model)
    u, du, _ = bg.zones.piece_ends()
    P, KU = b.pieces, b.pieces.knot_u
    np.testing.assert_allclose(u, np.c_[KU[P.start], KU[P.end]], atol=1e-10)
    npc = len(P.gid)

    def ends(X):
        bb = batch(X)
        rows = []
        for d in range(len(X)):
            q = own(bb, "pieces", d)
            assert len(q) == npc
            rows.append(np.c_[bb.pieces.knot_u[bb.pieces.start[q]], bb.pieces.knot_u[bb.pieces.end[q]]].ravel())
        return np.array(rows)

    check(ends, per_x(du.reshape(-1, du.shape[-1])), x0)


def test_cs_points_against_the_engine(seed):
    obj, x0, batch = seed
    b = batch(x0[None])
    bg = BatchGradients(b, obj.model)
    pts = bg.profiles.cs_points(bg.zones.piece_ends()[1])
    src = b.points.src
    keep = np.array([np.sum(src == s) == 1 for s in src])                   # a flank point with one contact
    np.testing.assert_allclose(pts["R"], np.hypot(b.points.x2, b.points.y2), atol=1e-10)

    def radii(X):
        bb = batch(X)
        out = np.full((len(X), keep.sum()), np.nan)
        for d in range(len(X)):
            q = own(bb, "points", d)
            c = bb.points
            at = {s: i for s, i in zip(c.src[q], q)}
            for col, s in enumerate(src[keep]):
                if s in at:
                    out[d, col] = np.hypot(c.x2[at[s]], c.y2[at[s]])
        return out

    check(radii, per_x(pts["dR"][keep]), x0)


def test_fitted_circles_against_the_engine(seed):
    obj, x0, batch = seed
    b = batch(x0[None])
    bg = BatchGradients(b, obj.model)
    dc = bg.profiles.circle_grads(bg.profiles.cs_points(bg.zones.piece_ends()[1]))
    check(lambda X: batch(X).circles, per_x(dc[0]), x0)


@pytest.mark.parametrize("prof", ["fitted", "conjugate"])
def test_gap_at_fixed_poses_against_the_engine(seed, prof):
    """Each gap source's derivative at the seed's engaged tooth pairs' poses and at 401 poses
    across the engagement
    (fixed phi1)."""
    obj, x0, batch = seed
    b = batch(x0[None])
    bg = BatchGradients(b, obj.model)
    pts = bg.profiles.cs_points(bg.zones.piece_ends()[1])
    grad = bg.gap_grad(prof, pts)
    r = b.backlash[prof]
    ok = np.isfinite(r.gap)
    src = r.source
    grid = np.linspace(-0.6, 0.6, 401)          # rad: engaged poses, some where the flank crosses the band's end
    grid = grid[np.isfinite(src.at(np.zeros(len(grid), dtype=int), grid))]
    phi1 = np.r_[b.designs.pair_phi1(r.rows, r.pose)[ok], grid]
    d0 = np.zeros(len(phi1), dtype=int)
    v, g, _ = grad.gap(d0, phi1)
    np.testing.assert_allclose(v, src.at(d0, phi1), atol=1e-9)

    def gaps(X):
        bb = batch(X)
        s = bb.backlash[prof].source
        return np.array([s.at(np.full(len(phi1), d), phi1) for d in range(len(X))])

    # the engine's fitted circles converge to ~1e-13 mm: against them, steps of 1e-4 and 1e-5
    check(gaps, per_x(g), x0, steps=(1e-4, 1e-5) if prof == "fitted" else (1e-5, 1e-6))
