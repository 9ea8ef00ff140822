"""hdopt.Objectives: values equal to `analyse`, invalid designs, exact Jacobians, the CasADi values (an oracle)."""

import numpy as np
import pytest
from cases import random_designs
from conftest import REPO

import hdopt
from hdopt.engine.analysis import analyse
from hdopt.metrics import flat_metrics
from hdopt.problem.objectives import Objectives


def test_names_and_senses_follow_model_section_8(obj):
    assert obj.names == ["backlash_working_mean_um", "backlash_cv", "interference_margin_um", "teeth_in_contact"]
    assert obj.senses == ["min", "min", "max", "max"]
    assert obj.constraint_names == ["interference_margin_um", "root_stress_index"]
    assert obj.cfg.optimise.constraints == {"interference_margin_um": 0.0, "root_stress_index": 2.06}


def test_values_equal_analyse(obj):
    X = random_designs(4)
    ev = obj.evaluate(X)
    assert ev.F.shape == (4, 4) and ev.G.shape == (4, 2) and ev.valid.all()
    for x, f, g in zip(X, ev.F, ev.G):
        m = flat_metrics(analyse(obj.design(x), obj.numerics))
        want = [m["fitted_backlash_working_mean_um"], m["fitted_backlash_cv"], m["fitted_interference_margin_um"],
                m["teeth_in_contact"]]
        assert np.allclose(f, want, rtol=1e-12, atol=0)
        bounds = obj.cfg.optimise.constraints
        assert g[0] == pytest.approx(bounds["interference_margin_um"] - m["fitted_interference_margin_um"], rel=1e-12)
        assert g[1] == pytest.approx(m["root_stress_index"] - bounds["root_stress_index"], rel=1e-12)


def test_default_margin_bound_is_no_interference_beyond_the_contact(obj):
    """MODEL.md §8: margin >= 0. The seed's base design runs into its CS by 3.1 um on exit (infeasible);
    rho_a 0.5, rho_f 0.8, gamma 14 keeps 14.8 um of clearance outside its contact (feasible), though its
    least gap over the path, at the contact, is the fit's -0.0003 um."""
    assert obj.cfg.optimise.constraints["interference_margin_um"] == 0.0
    X = np.array([[0.62, 0.62, 11.8], [0.5, 0.8, 14.0]])
    ev = obj.evaluate(X)
    margin = ev.F[:, obj.names.index("interference_margin_um")]
    assert margin[0] == pytest.approx(-3.11, abs=0.01) and ev.G[0, 0] > 0
    assert margin[1] == pytest.approx(14.78, abs=0.01) and ev.G[1, 0] < 0
    least = Objectives(hdopt.load_config({"optimise": {"objectives": ["least_gap_um"]}})).evaluate(X).F[:, 0]
    assert least[0] == pytest.approx(margin[0], abs=1e-12) and -0.001 < least[1] < 0.0


def test_invalid_designs_are_flagged_not_raised(obj):
    X = np.array([[0.02, 0.6, 10.0], [0.6, 0.6, np.nan], [0.6, 0.02, 10.0], [0.62, 0.62, 11.8]])
    ev = obj.evaluate(X)
    assert list(ev.valid) == [False, False, False, True]
    assert ev.rule[:3] == ["tip_not_reached", "not_finite", "root_not_reached"] and ev.rule[3] is None
    assert np.all(np.isnan(ev.F[:3])) and np.all(np.isfinite(ev.F[3]))
    J = obj.jacobian(X)
    assert np.all(np.isnan(J[:3])) and np.all(np.isfinite(J[3]))












def test_constraint_jacobian_is_the_margins_negated(obj):
    x = np.array([0.62, 0.62, 11.8])
    assert np.allclose(obj.constraint_jacobian(x)[0, 0], -obj.jacobian(x)[0, 2], rtol=1e-14)




def test_objectives_and_casadi_functions_serialise(obj):
    """Workers receive the objectives by pickle (the config travels, the graphs are rebuilt) and the
    CasADi Functions survive serialize/deserialize with the same values."""
    import pickle

    import casadi as ca

    x = np.array([[0.55, 0.7, 12.5]])
    twin = pickle.loads(pickle.dumps(obj))
    assert np.array_equal(twin.evaluate(x).F, obj.evaluate(x).F)
    assert np.array_equal(twin.jacobian(x), obj.jacobian(x))
    f = obj.model.point[0][("R", "theta")]
    g = ca.Function.deserialize(f.serialize())
    args = [np.array([0.55, 0.7, 0.2]), np.array([0.0, 0.0]), 0.05, np.array([25.9, 0.1, 0.12])]   # p, turns, u, pose
    assert all(np.array_equal(np.asarray(a), np.asarray(b)) for a, b in zip(f(*args), g(*args)))


def test_objectives_over_any_continuous_key():
    """optimise.variables with gear.w0_coefficient: X's fourth column is w0*, each design analysed with its
    own w0 (the numbers of `analyse` of that design)."""
    from hdopt.config import design_from

    cfg = hdopt.load_config(REPO / "configs" / "seed_pareto.yaml", ["optimise.variables.gear.w0_coefficient=[0.8, 1.2]"])
    o = Objectives(cfg)
    assert o.variables == ["rho_a", "rho_f", "gamma_deg", "gear.w0_coefficient"]
    X = np.array([[0.62, 0.62, 11.8, 0.9], [0.62, 0.62, 11.8, 1.1], [0.55, 0.7, 13.0, 1.0]])
    ev = o.evaluate(X)
    assert ev.valid.all() and not np.allclose(ev.F[0], ev.F[1])
    for x, f in zip(X, ev.F):
        d = design_from(cfg.sections(), {"flexspline.rho_a": x[0], "flexspline.rho_f": x[1],
                                         "flexspline.gamma_deg": x[2], "gear.w0_coefficient": x[3]})
        assert d.w0 == pytest.approx(x[3] * 0.32)
        m = flat_metrics(analyse(d, o.numerics))
        assert np.array_equal(f, [m["fitted_backlash_working_mean_um"], m["fitted_backlash_cv"],
                                  m["fitted_interference_margin_um"], m["teeth_in_contact"]])
    assert np.array_equal(ev.F[2], Objectives(hdopt.load_config(REPO / "configs" / "seed_pareto.yaml")).evaluate(X[2, :3]).F[0])


EVERY_KEY = {"gear.module": [0.2, 0.5], "gear.w0_coefficient": [0.8, 1.2], "flexspline.addendum": [0.5, 0.7],
             "flexspline.dedendum": [0.6, 1.0], "flexspline.thickness_ratio": [0.4, 0.6],
             "flexspline.tangent_above": [0.0, 0.3], "flexspline.tangent_below": [0.0, 0.3],
             "flexspline.rim": [1.0, 2.0], "circular.addendum": [0.5, 0.7], "circular.dedendum": [0.6, 1.0]}






def test_refinement_takes_any_continuous_key_and_refuses_what_has_no_derivative():
    from hdopt.optimise.run import check_run_config

    base = REPO / "configs" / "seed_pareto.yaml"
    check_run_config(hdopt.load_config(base, ["optimise.variables.gear.w0_coefficient=[0.8, 1.2]",
                                              "optimise.refine.points=2"]))
    o = Objectives(hdopt.load_config(base, ["optimise.variables.gear.w0_coefficient=[0.8, 1.2]"]))
    assert o.differentiable_variables() and o.model.fields == ("rho_a", "rho_f", "gamma", "w0")


def test_a_fixed_default_variable_leaves_the_jacobian_its_other_columns():
    o = Objectives(hdopt.load_config(REPO / "configs" / "seed_pareto.yaml", ["optimise.variables.rho_a=null"]))
    full = Objectives(hdopt.load_config(REPO / "configs" / "seed_pareto.yaml"))
    x = np.array([0.62, 0.62, 11.8])
    assert np.array_equal(o.jacobian(x[1:])[0], full.jacobian(x)[0][:, 1:])


def test_a_design_without_an_engaged_pair_in_its_working_zone_is_an_invalid_point(monkeypatch):
    """MODEL.md §7: the working zone's backlash of a design none of whose engaged pairs lies in the zone is
    null; where an objective reads it the design is invalid with that rule, never a crash (the zone is made
    empty here: pair 0 at the major axis is engaged in every design of the box)."""
    from hdopt.engine import batch

    init = batch.Shared.__init__

    def no_working_pairs(self, nm, z_f):
        init(self, nm, z_f)
        self.working = np.zeros_like(self.working)

    monkeypatch.setattr(batch.Shared, "__init__", no_working_pairs)
    o = Objectives(hdopt.load_config({}))
    ev = o.evaluate(np.array([[0.62, 0.62, 11.8], [0.5, 0.8, 14.0]]))
    assert not ev.valid.any() and ev.rule == ["working_zone_not_engaged"] * 2 and np.isnan(ev.F).all()
    m = analyse(o.design([0.62, 0.62, 11.8]), o.numerics).metrics()["fitted"]
    assert np.isnan(m["backlash_working_mean_um"]) and np.isnan(m["backlash_working_max_um"])
    assert np.isfinite(m["backlash_mean_um"]) and np.isfinite(m["backlash_cv"])
    plain = Objectives(hdopt.load_config({"optimise": {"objectives": ["backlash_mean_um"], "constraints": {}}}))
    assert plain.evaluate(np.array([[0.62, 0.62, 11.8]])).valid.all()       # only where an objective reads it
