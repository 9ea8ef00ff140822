"""hdopt.refine: ε-constraint IPOPT solves from front points, on a smooth toy and on the real objectives."""
from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

import hdopt
from conftest import REPO
from hdopt.optimise.refine import (
    RefineResult,
    RefineSettings,
    _farthest_points,
    kkt_residual,
    refine_front,
)

BOUNDS = ((0.4, 1.0), (0.4, 1.0), (6.0, 18.0))


class Toy:
    """Two smooth objectives over (rho_a, rho_f, gamma_deg): min |x - p1|², max -|x - p2|² (weighted),
    one constraint gamma_deg <= 14; designs with rho_a >= edge are invalid (NaN), like hdopt's."""

    names, senses, constraint_names = ["near_p1", "near_p2"], ["min", "max"], ["gamma_cap"]
    w = np.array([1.0, 1.0, 0.01])

    def __init__(self, p2=(0.75, 0.7, 16.0), edge=0.95):
        self.p1, self.p2, self.edge = np.array([0.55, 0.6, 9.0]), np.array(p2, float), edge

    def evaluate(self, X):
        X = np.atleast_2d(np.asarray(X, float))
        F = np.c_[(self.w * (X - self.p1) ** 2).sum(1), -(self.w * (X - self.p2) ** 2).sum(1)]
        G = (X[:, 2] - 14.0)[:, None]
        valid = X[:, 0] < self.edge
        F[~valid], G[~valid] = np.nan, np.nan
        return SimpleNamespace(F=F, G=G, valid=valid, rule=[None if v else "toy_edge" for v in valid])

    def jacobian(self, X):
        X = np.atleast_2d(np.asarray(X, float))
        return np.stack([2 * self.w * (X - self.p1), -2 * self.w * (X - self.p2)], axis=1)

    def constraint_jacobian(self, X):
        J = np.zeros((len(np.atleast_2d(X)), 1, 3))
        J[:, 0, 2] = 1.0
        return J


def toy_front(toy):
    """Six points near the p1-p2 segment, off the true front (so that there is room to refine)."""
    t = np.linspace(0.0, 1.0, 6)[:, None]
    X = toy.p1 + t * (toy.p2 - toy.p1)
    X[:, 2] = np.minimum(X[:, 2], 13.5)
    return X + np.array([0.02, -0.03, 0.3])


def dominates(a, b):
    return bool(np.all(a <= b) and np.any(a < b))


def to_min(F, senses):
    return np.asarray(F) * np.array([-1.0 if s == "max" else 1.0 for s in senses])


def test_kkt_residual_uses_only_active_constraints_with_nonnegative_multipliers():
    g_f = np.array([1.0, 0.0, 0.0])
    inner = np.array([0.5, 0.5, 0.5])
    # an active constraint whose gradient opposes the objective's: a KKT point
    assert kkt_residual(g_f, np.array([[-2.0, 0.0, 0.0]]), np.array([0.0]), inner) == pytest.approx(0.0, abs=1e-15)
    # the same constraint inactive, or one pointing the objective's way (lam < 0 would be needed): not
    assert kkt_residual(g_f, np.array([[-2.0, 0.0, 0.0]]), np.array([-0.1]), inner) == pytest.approx(0.5)
    assert kkt_residual(g_f, np.array([[2.0, 0.0, 0.0]]), np.array([0.0]), inner) == pytest.approx(0.5)
    # the box: at u = 0 the bound holds the objective back, at u = 1 it does not
    at0, at1 = np.array([0.0, 0.5, 0.5]), np.array([1.0, 0.5, 0.5])
    assert kkt_residual(g_f, np.zeros((0, 3)), np.zeros(0), at0) == pytest.approx(0.0, abs=1e-15)
    assert kkt_residual(g_f, np.zeros((0, 3)), np.zeros(0), at1) == pytest.approx(0.5)
    # a part of the gradient no active constraint can balance is what remains
    g2 = np.array([3.0, 4.0, 0.0])
    assert kkt_residual(g2, np.array([[-1.0, 0.0, 0.0]]), np.array([0.0]), inner) == pytest.approx(4.0 / 6.0)


def test_smooth_problem_reaches_a_kkt_point():
    toy = Toy()
    X = toy_front(toy)
    F = toy.evaluate(X).F
    res = refine_front(toy, X, F, BOUNDS, RefineSettings(points=3, seed=1, max_iter=50))
    assert isinstance(res, RefineResult)
    assert res.status == ["Solve_Succeeded"] * 3
    assert np.all(res.kkt < 1e-5), res.kkt
    assert res.added.all()
    for n, row in enumerate(res.start):
        assert dominates(to_min(res.F[n], toy.senses), to_min(F[row], toy.senses))
    assert res.hv_after > res.hv_before
    # the union is non-dominated and the starts that were dominated left it
    Fm = to_min(res.front_F, toy.senses)
    assert not any(dominates(a, b) for a in Fm for b in Fm)
    def in_front(f):
        return any(np.array_equal(f, g) for g in res.front_F)

    assert all(in_front(f) for f in res.F) and not any(in_front(F[row]) for row in res.start)


def test_the_choice_of_points_is_deterministic_and_spread():
    Z = np.random.default_rng(0).random((20, 3))
    a, b = _farthest_points(Z, 5, seed=3), _farthest_points(Z, 5, seed=3)
    assert a == b and len(set(a)) == 5
    assert _farthest_points(Z, 50, seed=3) != [] and len(_farthest_points(Z, 50, seed=3)) == 20


def test_the_reference_point_can_be_given():
    toy = Toy()
    X = toy_front(toy)
    F = toy.evaluate(X).F
    ref = np.array([1.0, -1.0])                           # min 1.0, max -1.0: worse than every front point
    res = refine_front(toy, X, F, BOUNDS, RefineSettings(points=1, ref_point=ref, max_iter=20))
    assert np.allclose(res.ref_point, ref)
    assert 0.0 < res.hv_before <= res.hv_after


def test_an_invalid_start_and_the_edge_of_the_valid_designs():
    # p2 lies beyond the edge: improving near_p2 walks IPOPT into invalid designs (NaN), which it must
    # back away from within the evaluation budget
    toy = Toy(p2=(1.2, 0.7, 14.0), edge=0.79)
    X = np.array([[0.8, 0.6, 10.0], [0.78, 0.6, 12.0]])  # invalid, valid near the edge
    F = toy.evaluate(X).F
    res = refine_front(toy, X, F, BOUNDS, RefineSettings(points=2, objective=1, start=[0, 1], max_iter=20))
    assert res.status[0] == "invalid_start" and not res.added[0]
    assert np.array_equal(res.X[0], X[0]) and np.isnan(res.kkt[0])
    assert res.X[1, 0] < 0.79 and np.all(np.isfinite(res.F[1]))
    assert res.evaluations[1, 0] <= 4 * 20 + 10 + 1
    assert res.hv_after >= res.hv_before


# -- the real objectives ----------------------------------------------------------------------------------------
# The default bounds, margin >= 0 (no interference beyond the contact) and the root index <= 2.06: of the 12
# designs below, those with clearance and a root no weaker than the seed's are feasible.
@pytest.fixture(scope="module")
def real_front():
    obj = hdopt.Objectives(hdopt.load_config("configs/seed_base.yaml"))
    X = np.array([[a, f, g] for a in (0.5, 0.8) for f in (0.5, 0.8) for g in (8.0, 11.5, 15.0)])
    ev = obj.evaluate(X)
    ok = ev.valid & np.all(ev.G <= 0.0, axis=1)
    X, F = X[ok], ev.F[ok]
    from pymoo.util.nds.non_dominated_sorting import NonDominatedSorting

    nd = NonDominatedSorting().do(to_min(F, obj.senses), only_non_dominated_front=True)
    return obj, X[nd], F[nd]


def test_refined_points_of_a_real_front(real_front):
    obj, X, F = real_front
    res = refine_front(obj, X, F, BOUNDS, RefineSettings(points=2, seed=1, max_iter=15))
    assert res.X.shape == (2, 3) and res.F.shape == (2, 4) and res.G.shape == (2, len(obj.constraint_names))
    assert res.added.any(), res.status
    for n, row in enumerate(res.start):
        if res.added[n]:
            assert np.all(res.G[n] <= 0.0)
            assert not dominates(to_min(F[row], obj.senses), to_min(res.F[n], obj.senses))
            assert np.isfinite(res.kkt[n])
            ev = obj.evaluate(res.X[n:n + 1])           # the reported values are the model's
            assert np.allclose(ev.F[0], res.F[n])
    assert res.hv_after >= res.hv_before


def test_an_infeasible_start_keeps_its_point():
    strict = hdopt.Objectives(hdopt.load_config("configs/seed_base.yaml",
                                                ["optimise.constraints.interference_margin_um=10"]))
    X = np.array([[0.8, 0.8, 8.0], [0.62, 0.62, 13.0]])  # margins about -40.6 and +6.3 µm: both infeasible
    F = strict.evaluate(X).F
    res = refine_front(strict, X, F, BOUNDS, RefineSettings(points=1, start=[0], max_iter=5))
    assert not res.added[0]
    assert np.array_equal(res.X[0], X[0]) and "kept start" in res.status[0]


def test_refinement_over_four_variables_moves_w0_too():
    """Any continuous key is a variable of the refinement: its exact Jacobian column goes to IPOPT."""
    cfg = hdopt.load_config(REPO / "configs" / "seed_pareto.yaml", ["optimise.variables.gear.w0_coefficient=[0.8, 1.2]"])
    obj = hdopt.Objectives(cfg)
    X = np.array([[0.5, 0.5, 12.0, 1.0], [0.55, 0.5, 13.0, 1.1], [0.5, 0.6, 14.0, 0.95]])
    ev = obj.evaluate(X)
    ok = ev.valid & np.all(ev.G <= 0.0, axis=1)
    res = refine_front(obj, X[ok], ev.F[ok], obj.bounds, RefineSettings(points=1, seed=1, max_iter=8))
    assert res.X.shape == (1, 4) and np.isfinite(res.X).all()
    assert np.allclose(obj.evaluate(res.X).F, res.F)
