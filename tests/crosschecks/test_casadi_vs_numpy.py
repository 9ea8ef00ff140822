"""The two backends of one formulation: the CasADi graphs' values against numpy's, metric by metric."""
import numpy as np
import pytest
from conftest import REPO

import hdopt
from hdopt.model.design import seed_base
from hdopt.model.wave import EllipticWave


@pytest.fixture(scope="module")
def obj():
    return hdopt.Objectives(hdopt.load_config(REPO / "configs" / "seed_base.yaml"))   # the public path


def random_designs(n, seed=5):
    rng = np.random.default_rng(seed)
    return np.c_[rng.uniform(0.45, 0.85, n), rng.uniform(0.45, 0.85, n), rng.uniform(7.0, 16.0, n)]


def test_casadi_backend_agrees_on_every_metric(obj):
    X = random_designs(6, seed=8)
    a, b = obj.evaluate(X), obj.evaluate(X, backend="casadi")
    assert np.array_equal(a.valid, b.valid)
    assert np.allclose(a.F, b.F, rtol=1e-9, atol=1e-9)       # atol in µm / mm: 1e-12 mm


TAU = 0.5     # um


SMOOTH_DESIGNS = np.array([[0.62, 0.62, 11.8],      # runs into the CS by 3 um: an end of engagement
                    [0.5, 0.8, 14.0],        # 14.8 um of clearance at a dip beyond the exit wall
                    [0.7, 0.55, 9.5]])


def objectives(tau):
    cfg = hdopt.load_config(REPO / "configs" / "seed_base.yaml",
                            ["optimise.objectives=[backlash_max_um, interference_margin_um, backlash_mean_um]",
                             f"optimise.smoothing_um={tau}"])
    return hdopt.Objectives(cfg)


@pytest.fixture(scope="module")
def smooth():
    return objectives(TAU)


def test_smooth_values_from_casadi_agree(smooth):
    a, b = smooth.evaluate(SMOOTH_DESIGNS), smooth.evaluate(SMOOTH_DESIGNS, backend="casadi")
    assert np.allclose(a.F, b.F, rtol=1e-9, atol=1e-9)


@pytest.fixture(scope="module")
def wave():
    return EllipticWave.from_design(seed_base())


def test_quadrature_backend_agrees_with_elliptic_integral(wave):
    phi1 = np.linspace(-1.5, 1.5, 31)
    assert np.max(np.abs(wave.phi_of_phi1_xp(phi1, np) - wave.phi_of_phi1(phi1))) < 1e-13
