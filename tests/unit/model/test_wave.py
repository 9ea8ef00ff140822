"""Wave generator and motion (MODEL.md §2, §4): exact values and properties."""
import math

import numpy as np
import pytest
from scipy.integrate import quad

from hdopt.model.design import seed_base
from hdopt.model.wave import EllipticWave, ellipse_minor_axis, to_s2


@pytest.fixture(scope="module")
def wave():
    return EllipticWave.from_design(seed_base())


def test_base_design_axes(wave):
    # MODEL.md §2: a = 25.92, b = 25.277987 (+-1e-6), eps = 0.226807 (printed to 6 decimals)
    assert wave.a == pytest.approx(25.92, abs=1e-12)
    assert wave.b == pytest.approx(25.277987, abs=1e-6)
    assert wave.eps == pytest.approx(0.226807, abs=5e-7)


def test_perimeter_is_that_of_the_neutral_circle(wave):
    per, _ = quad(lambda t: math.hypot(wave.a * math.sin(t), wave.b * math.cos(t)), 0, 2 * math.pi,
                  epsabs=1e-13, limit=200)
    assert per == pytest.approx(2 * math.pi * wave.r_m, rel=1e-13)


def test_minor_axis_rejects_impossible_input():
    with pytest.raises(ValueError):
        ellipse_minor_axis(10.0, 11.0)


def test_phi_of_phi1_equals_the_arc_length_integral(wave):
    for phi1 in (-1.3, -0.2, 0.0, 0.4, 1.0, math.pi / 2):
        s, _ = quad(lambda t: math.hypot(*wave.radius(t)[:2]), 0.0, phi1, epsabs=1e-11, epsrel=0.0, limit=200)
        assert float(wave.phi_of_phi1(phi1)) == pytest.approx(s / wave.r_m, abs=1e-12)


def test_quarter_perimeter_maps_to_quarter_turn(wave):
    assert float(wave.phi_of_phi1(math.pi / 2)) == pytest.approx(math.pi / 2, abs=1e-14)
    assert float(wave.phi_of_phi1(-math.pi / 2)) == pytest.approx(-math.pi / 2, abs=1e-14)


def test_inverse_round_trip(wave):
    phi = np.linspace(-math.pi / 2, math.pi / 2, 101)
    assert np.max(np.abs(wave.phi_of_phi1(wave.phi1_of_phi(phi)) - phi)) < 1e-14




def test_g_at_minor_axis_is_half_a_cs_pitch(wave):
    d = seed_base()
    k = wave.kinematics(np.array([math.pi / 2]))
    assert float(k.g[0]) == pytest.approx(math.pi / d.z_c, abs=1e-14)
    assert float(k.g[0]) == pytest.approx(math.radians(90.0) * (1 - d.z_f / d.z_c), abs=1e-14)




def test_mu_is_the_tilt_of_the_normal(wave):
    x, h = np.linspace(0.05, 1.5, 12), 1e-6
    def pt(t):
        r = wave.radius(t)[0]
        return r * np.sin(t), r * np.cos(t)
    (xp, yp), (xm, ym) = pt(x + h), pt(x - h)
    normal_angle = np.arctan2(-(yp - ym), (xp - xm)) + math.pi / 2   # clockwise from +y: tangent turned
    tangent_cw = np.arctan2(xp - xm, yp - ym)
    normal_cw = tangent_cw - math.pi / 2
    mu = wave.kinematics(x).mu
    assert np.all(mu > 0)
    assert np.allclose(normal_cw - x, mu, atol=1e-9)
    del normal_angle




def test_m21_puts_the_tooth_axis_along_beta(wave):
    k = wave.kinematics(np.float64(0.3))
    x0, y0 = to_s2(k, 0.0, 0.0)
    x1, y1 = to_s2(k, 0.0, 1.0)
    assert math.atan2(x1 - x0, y1 - y0) == pytest.approx(float(k.beta), abs=1e-14)
    assert math.hypot(x0, y0) == pytest.approx(float(k.rho), abs=1e-12)


@pytest.mark.parametrize("w0_over_r_m", [0.001, 0.012, 0.05, 0.15, 0.3])
def test_phi_series_equals_the_incomplete_elliptic_integral(w0_over_r_m):
    # the closed form: the point at phi1 is (b sin t, a cos t), tan t = (a / b) tan phi1, and its arc length
    # from t = 0 is a [E(m) - E(pi/2 - t | m)], m = 1 - b^2 / a^2
    from scipy.special import ellipe, ellipeinc

    r_m = 25.0
    a = r_m * (1.0 + w0_over_r_m)
    w = EllipticWave(r_m=r_m, a=a, b=ellipse_minor_axis(a, r_m), ratio=1.0)
    phi1 = np.linspace(-math.pi, math.pi, 2001)
    m = 1.0 - (w.b / w.a) ** 2
    t = np.arctan2(w.a * np.sin(phi1), w.b * np.cos(phi1))
    closed = w.a * (ellipe(m) - ellipeinc(np.pi / 2.0 - t, m)) / w.r_m
    assert np.max(np.abs(w.phi_of_phi1(phi1) - closed)) < 1e-14
    assert w.phi_terms[0] == pytest.approx(1.0, abs=1e-14)        # inextensible: a quarter turn a quarter
    assert np.all(np.abs(w.phi_terms[1:]) > 1e-17) and len(w.phi_terms) < 60


def test_phi_series_of_a_cosine_curve_equals_its_quadrature():
    from hdopt.model.wave import CosineWave

    d = seed_base()
    w = CosineWave.from_design(d)
    phi1 = np.linspace(-math.pi / 2, math.pi / 2, 301)
    assert np.max(np.abs(w.phi_of_phi1(phi1) - w.phi_of_phi1_xp(phi1, np, nodes=64))) < 1e-14


def test_phi_series_given_per_element_is_each_curves_own():
    # a batch of many waves gives each element its curve's terms, padded with zeros to the longest series:
    # the same numbers as the curve's own
    import dataclasses

    from hdopt.engine.grid import Shared
    from hdopt.model.design import Numerics

    designs = [dataclasses.replace(seed_base(), w0=w0) for w0 in (0.05, 0.32, 1.5)]
    shared = Shared(Numerics(), designs[0].z_f)
    idx = [shared.wave_index(d) for d in designs]
    terms = shared.phi_terms()
    assert terms.shape == (3, max(len(shared.waves[i].phi_terms) for i in idx))
    assert len({len(shared.waves[i].phi_terms) for i in idx}) == 3           # series of different lengths
    phi1 = np.linspace(-1.5, 1.5, 7)
    for i in idx:
        own = shared.waves[i].phi_of_phi1(phi1)
        assert np.max(np.abs(shared.waves[i].phi_of_phi1(phi1, terms[i]) - own)) <= 4e-16
