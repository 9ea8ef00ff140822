"""The two backends of one formulation: the CasADi graphs' values against numpy's, metric by metric."""
import numpy as np
import pytest
from cases import SMOOTH_DESIGNS, random_designs
from oracles import evaluate_casadi

from hdopt.model.design import seed_base
from hdopt.model.wave import EllipticWave


def test_casadi_backend_agrees_on_every_metric(obj):
    X = random_designs(6, seed=8)
    a, b = obj.evaluate(X), evaluate_casadi(obj, X)
    assert np.array_equal(a.valid, b.valid)
    assert np.allclose(a.F, b.F, rtol=1e-9, atol=1e-9)       # atol in µm / mm: 1e-12 mm


def test_smooth_values_from_casadi_agree(smooth):
    a, b = smooth.evaluate(SMOOTH_DESIGNS), evaluate_casadi(smooth, SMOOTH_DESIGNS)
    assert np.allclose(a.F, b.F, rtol=1e-9, atol=1e-9)


@pytest.fixture(scope="module")
def wave():
    return EllipticWave.from_design(seed_base())


def test_quadrature_backend_agrees_with_elliptic_integral(wave):
    phi1 = np.linspace(-1.5, 1.5, 31)
    assert np.max(np.abs(wave.phi_of_phi1_xp(phi1, np) - wave.phi_of_phi1(phi1))) < 1e-13
