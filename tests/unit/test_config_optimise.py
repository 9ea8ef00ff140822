"""The optimise section of the config: defaults, and each rule naming its key, value and rule."""
import pytest
from conftest import REPO

import hdopt


def test_defaults_match_the_issue():
    o = hdopt.load_config({}).optimise
    assert o.variables == {"rho_a": [0.45, 0.85], "rho_f": [0.45, 0.85], "gamma_deg": [7.0, 16.0]}
    assert (o.algorithm, o.pop_size, o.generations, o.seed) == ("nsga2", 100, 100, 1)
    assert o.parallel.backend == "serial" and o.refine.points == 0 and o.select.weights is None


def test_seed_pareto_config_loads():
    cfg = hdopt.load_config(REPO / "configs" / "seed_pareto.yaml")
    o = cfg.optimise
    assert o.select.weights == [0.4, 0.2, 0.2, 0.2]
    f = cfg.flexspline                      # the seed's base design lies inside the bounds
    assert o.variables["rho_a"][0] < f.rho_a < o.variables["rho_a"][1]
    assert o.variables["gamma_deg"][0] < f.gamma_deg < o.variables["gamma_deg"][1]


@pytest.mark.parametrize("override,key,rule", [
    ("optimise.variables.rho_a=[0.9, 0.5]", "optimise.variables.rho_a", "lower < upper"),
    ("optimise.variables.rho_f=[0.0, 0.5]", "optimise.variables.rho_f", "inside (0, 100]"),
    ("optimise.variables.gamma_deg=[7, 95]", "optimise.variables.gamma_deg", "inside (-90, 90)"),
    ("optimise.variables.gamma_deg=[7]", "optimise.variables.gamma_deg", "at least 2"),
    ("optimise.variables.module=[0.3, 0.4]", "optimise.variables.module", "not a continuous design key (allowed: "
     "rho_a, rho_f, gamma_deg, gear.module"),
    ("optimise.variables.gear.z_flexspline=[100, 200]", "optimise.variables.gear.z_flexspline", "not a continuous"),
    ("optimise.variables.gear.module=[0, 0.4]", "optimise.variables.gear.module", "inside (0, 50]"),
    ("optimise.variables.flexspline.rho_a=[0.5, 0.6]", "optimise.variables.flexspline.rho_a",
     "the same key as optimise.variables.rho_a"),
    ("optimise.variables.gear.w0=[0.3, 0.4]", "optimise.variables.gear.w0", "vary gear.w0_coefficient"),
    ("optimise.algorithm=moead", "optimise.algorithm", "'nsga2', 'nsga3' or 'agemoea'"),
    ("optimise.pop_size=3", "optimise.pop_size", "greater than or equal to 4"),
    ("optimise.generations=0", "optimise.generations", "greater than or equal to 1"),
    ("optimise.seed=-1", "optimise.seed", "greater than or equal to 0"),
    ("optimise.parallel.backend=mpi", "optimise.parallel.backend", "'serial', 'processes' or 'dask'"),
    ("optimise.parallel.workers=0", "optimise.parallel.workers", "greater than or equal to 1"),
    ("optimise.parallel.scheduler_address=tcp://h:8786", "optimise.parallel.scheduler_address", "backend: dask"),
    ("optimise.refine.points=-1", "optimise.refine.points", "greater than or equal to 0"),
    ("optimise.refine.max_iter=0", "optimise.refine.max_iter", "greater than or equal to 1"),
    ("optimise.select.weights=[1, 1]", "optimise.select.weights", "one weight per objective (4"),
    ("optimise.select.weights=[1, 0, 1, 1]", "optimise.select.weights", "greater than 0"),
    ("optimise.hv_reference={backlash_mean_um: 100}", "optimise.hv_reference", "missing: backlash_cv, backlash_working_mean_um"),
])
def test_bad_optimise_keys(override, key, rule):
    with pytest.raises(hdopt.ConfigError) as e:
        hdopt.load_config(REPO / "configs" / "seed_pareto.yaml", [override])
    assert e.value.key == key
    assert rule in e.value.rule


def test_any_continuous_key_may_be_a_variable():
    """Besides the defaults rho_a, rho_f, gamma_deg (null fixes one), any continuous key of gear,
    flexspline, circular, given nested (--set) or dotted (YAML), in order after the defaults."""
    cfg = hdopt.load_config(REPO / "configs" / "seed_pareto.yaml", [
        "optimise.variables.gear.w0_coefficient=[0.8, 1.2]", "optimise.variables.rho_a=null"])
    assert cfg.variables() == {"rho_f": ("flexspline.rho_f", [0.45, 0.85]),
                               "gamma_deg": ("flexspline.gamma_deg", [7.0, 16.0]),
                               "gear.w0_coefficient": ("gear.w0_coefficient", [0.8, 1.2])}
    dotted = hdopt.load_config({"optimise": {"variables": {"flexspline.addendum": [0.5, 0.7]}}})
    assert list(dotted.variables()) == ["rho_a", "rho_f", "gamma_deg", "flexspline.addendum"]
