"""Every exact derivative against central differences under step control (`support/gradcheck.py`)."""
import math

import numpy as np
import pytest
from cases import SMOOTH_DESIGNS, random_designs
from conftest import REPO
from gradcheck import assert_gradient, roundoff
from oracles import analysis_of, jacobian_each

import hdopt
from hdopt.model.contact import conjugate_residual
from hdopt.model.design import seed_base
from hdopt.model.wave import EllipticWave, to_s2
from hdopt.metrics import resolve
from hdopt.problem.objectives import Objectives


def assert_objectives_gradient(o, x, J):
    """assert_gradient of the objectives o at x, each objective with its steps and tolerance
    (`fitted_working`); (worst relative error over its tolerance, share of the entries judged)."""
    worst, judged = 0.0, []
    groups = {}
    for i, name in enumerate(o.names):
        groups.setdefault(difference_steps(name, o.cfg.analysis.cs_profile), []).append(i)
    for (steps, rtol), rows in groups.items():
        w, share = assert_gradient(lambda P: o.evaluate(P).F[:, rows], J[rows], x, rtol=rtol, steps=steps,
                                   noise=roundoff([o.names[i] for i in rows]), batched=True, min_checked=0.0)
        worst = max(worst, w / rtol)
        judged += [share] * len(rows)
    return worst, float(np.mean(judged))


def test_exact_jacobian_against_central_differences(obj):
    """Every objective on 20 random designs across the optimisation bounds."""
    worst, judged = [], []
    for x in random_designs(20, seed=21):
        J = obj.jacobian(x)[0]
        w, share = assert_objectives_gradient(obj, x, J)
        worst.append(w)
        judged.append(share)
    assert max(worst) <= 1.0
    # the margin and the backlash are minima over poses, samples and pairs: where the active element
    # switches within the steps an entry is not smooth at the 1e-5 level and is not judged
    assert np.mean(judged) >= 0.85


def test_the_gradient_check_catches_a_wrong_derivative(obj):
    x = np.array([0.62, 0.62, 11.8])
    J = obj.jacobian(x)[0]
    f = lambda P: obj.evaluate(P).F  # noqa: E731
    assert_gradient(f, J, x, batched=True)
    wrong = J.copy()
    wrong[1, 2] *= 1.001                       # 0.1 % off in one entry
    with pytest.raises(AssertionError, match="derivative mismatch"):
        assert_gradient(f, wrong, x, batched=True)
    swapped = J[:, [1, 0, 2]]                  # rho_a and rho_f mixed up
    with pytest.raises(AssertionError, match="derivative mismatch"):
        assert_gradient(f, swapped, x, batched=True)


@pytest.mark.parametrize("name", ["secondary_length_mm", "blank_zone_deg", "contact_poses_deg",
                                  "conjugate_backlash_max_um", "conjugate_interference_margin_um",
                                  "fitted_backlash_max_um", "conjugate_length_concave_mm", "least_gap_um",
                                  "conjugate_least_gap_um", "backlash_working_mean_um", "backlash_working_max_um",
                                  "backlash_cv", "conjugate_backlash_working_mean_um",
                                  "conjugate_backlash_working_max_um", "conjugate_backlash_cv", "teeth_in_contact",
                                  "root_stress_index"])
def test_other_metrics_have_exact_jacobians(name):
    o = Objectives(hdopt.load_config({"optimise": {"objectives": [name]}}))
    steps, rtol = difference_steps(name)
    # designs whose least gap is an end of engagement (a clear interference), so every metric is smooth
    for x in ([0.62, 0.62, 11.8], [0.5, 0.75, 9.0], [0.76, 0.63, 7.1]):
        J = o.jacobian(x)[0]
        worst, share = assert_gradient(lambda P: o.evaluate(P).F, J, np.array(x), rtol=rtol, steps=steps,
                                       batched=True)
        assert share == 1.0 and worst <= rtol


def difference_steps(name, cs_profile: str = "fitted"):
    """The steps and the tolerance of a metric's central differences. The pairs near the major axis hold
    the contacting flank, whose gap against the fitted CS is the fit's noise (~5e-11 um a value: the fitted
    circles follow the design); the working zone's backlash and the cv (its mean and std) weigh those pairs
    enough that their differences need larger steps, whose truncation and noise leave ~1e-5 relative."""
    base, prof, _ = resolve(name, cs_profile)
    if prof == "fitted" and (base.startswith("backlash_working") or base == "backlash_cv"):
        return (1e-3, 1e-4, 1e-5), 3e-5
    return (1e-4, 1e-5, 1e-6), 1e-5


@pytest.mark.parametrize("name", ["root_stress_index", "backlash_cv", "teeth_in_contact", "backlash_working_mean_um"])
def test_new_metrics_have_exact_jacobians_in_the_gear_set_keys(name):
    """The new metrics' Jacobian columns in the module, w0*, the heights and the tangent (the chain rule
    through the gear set's motion) against central differences, and the root index where its critical
    point sits at the root end D (a large, flat fillet: psi_D < 30 deg)."""
    keys = {"gear.module": [0.25, 0.4], "gear.w0_coefficient": [0.8, 1.2], "flexspline.addendum": [0.5, 0.7],
            "flexspline.dedendum": [0.6, 1.0], "flexspline.tangent_above": [0.0, 0.3]}
    cfg = hdopt.load_config({"optimise": {"objectives": [name], "variables": keys}})
    o = Objectives(cfg)
    steps, rtol = difference_steps(name)
    points = [[0.62, 0.62, 11.8, 0.32, 1.0, 0.6, 0.8, 0.15], [0.55, 0.9, 13.0, 0.3, 1.1, 0.65, 0.85, 0.1]]
    for x in points:
        J = o.jacobian(x)[0]
        worst, share = assert_gradient(lambda P: o.evaluate(P).F, J, np.array(x), rtol=rtol, steps=steps,
                                       batched=True)
        assert share == 1.0 and worst <= rtol
    if name == "root_stress_index":
        from hdopt.config import design_from
        from hdopt.model.profile import FlexsplineTooth
        from hdopt.model.strength import root_rules
        values = dict(zip([k for k, _ in cfg.variables().values()], points[1]))
        assert root_rules(FlexsplineTooth.from_design(design_from(cfg.sections(), values))) == 1   # T = D


@pytest.mark.parametrize("x, sign, kind", [([0.5, 0.62, 11.8], +1, "edge"),      # clearance at the exit end
                                            ([0.5, 0.8, 14.0], +1, "zoom"),       # clearance at a dip beyond the wall
                                            ([0.62, 0.62, 11.8], -1, "edge")])    # runs into the CS on exit
def test_margin_jacobian_on_clearance_and_interference(x, sign, kind):
    """The margin's derivative is that of its active local least gap: an end of engagement moving with
    the design, or a stationary minimum; batched and per design, against central differences."""
    o = Objectives(hdopt.load_config({"optimise": {"objectives": ["interference_margin_um", "least_gap_um"]}}))
    x = np.array(x)
    b = analysis_of(o, x)[0].backlash["fitted"]
    assert np.sign(b.margin.value) == sign and b.margin.kind == kind
    J = o.jacobian(x)[0]
    assert np.allclose(J, jacobian_each(o, x)[0], rtol=1e-6, atol=1e-9)
    f = lambda P: o.evaluate(P).F[:, :1]  # noqa: E731
    worst, share = assert_gradient(f, J[:1], x, rtol=1e-5, noise=roundoff(o.names[:1]), batched=True)
    assert share == 1.0 and worst <= 1e-5
    assert np.all(J[0] != 0.0)


def test_gamma_is_differentiated_in_degrees(obj):
    x = np.array([0.62, 0.62, 11.8])
    J = obj.jacobian(x)[0]
    h = 1e-4
    d = (obj.evaluate(x + [0, 0, h]).F[0] - obj.evaluate(x - [0, 0, h]).F[0]) / (2 * h)
    assert np.allclose(J[:, 2], d, rtol=1e-4)
    assert not np.allclose(J[:, 2], d * 180 / math.pi, rtol=1e-2)


EVERY_KEY = {"gear.module": [0.2, 0.5], "gear.w0_coefficient": [0.8, 1.2], "flexspline.addendum": [0.5, 0.7],
             "flexspline.dedendum": [0.6, 1.0], "flexspline.thickness_ratio": [0.4, 0.6],
             "flexspline.tangent_above": [0.0, 0.3], "flexspline.tangent_below": [0.0, 0.3],
             "flexspline.rim": [1.0, 2.0], "flexspline.flank_offset_um": [-5.0, 5.0], "circular.addendum": [0.5, 0.7],
             "circular.dedendum": [0.6, 1.0], "circular.flank_offset_um": [-5.0, 5.0]}
GIVEN = ["circular.profile=given", "analysis.cs_profile=given",
         "circular.given={concave: {radius: 0.62044, centre: [-0.36583, 25.83889]}, "
         "convex: {radius: 0.61956, centre: [0.86752, 25.99910]}}"]          # ~ the seed's fitted CS


@pytest.mark.parametrize("wave", ["ellipse", "cosine", "small_deformation", "given_cs"])
def test_jacobian_columns_of_every_continuous_key(wave):
    """optimise.variables over every continuous key: the Jacobian's columns (the module, w0*, every height,
    the thickness, the tangent heights, the rim, the CS heights, both flank offsets; the wave generator, the
    tooth pairs' poses, r_c and the band move with them) against central differences, for each wave
    generator, and against a given CS (held: only its offset and the band move it)."""
    over = [f"optimise.variables.{k}={v}" for k, v in EVERY_KEY.items()]
    if wave in ("cosine", "small_deformation"):
        over.append("gear.wave_generator=cosine")
    if wave == "small_deformation":
        over.append("gear.kinematics=small_deformation")
    if wave == "given_cs":
        over += GIVEN
    o = Objectives(hdopt.load_config(REPO / "configs" / "seed_pareto.yaml", over))
    assert o.variables == ["rho_a", "rho_f", "gamma_deg", *EVERY_KEY]
    X = np.array([[0.62, 0.62, 11.8, 0.32, 1.0, 0.6, 0.8, 0.5, 0.15, 0.15, 1.6, 0.0, 0.6, 0.8, 0.0],
                  [0.5, 0.55, 13.0, 0.3, 1.1, 0.65, 0.85, 0.48, 0.12, 0.18, 1.5, 1.5, 0.62, 0.82, -2.0]])
    if wave == "given_cs":                      # a CS that exists fits one gear set: m 0.32 mm
        X[1, 3] = 0.32
    J = o.jacobian(X)
    assert J.shape == (2, 4, 15) and np.isfinite(J).all()
    for x, j in zip(X, J):
        worst, judged = assert_objectives_gradient(o, x, j)
        assert judged >= 0.85


def test_module_and_w0_coefficient_both_move_w0():
    """w0 = w0* m (Zc - Zf) / 2: with both varying, the Jacobian's columns are those of the chain rule at
    each design (`config.design_rates` there), not at the config's values."""
    o = Objectives(hdopt.load_config(REPO / "configs" / "seed_pareto.yaml", [
        "optimise.variables.gear.module=[0.2, 0.5]", "optimise.variables.gear.w0_coefficient=[0.8, 1.2]"]))
    x = np.array([0.6, 0.64, 12.0, 0.4, 1.15])
    assert_gradient(lambda P: o.evaluate(P).F, o.jacobian(x)[0], x, noise=roundoff(o.names), batched=True)


def test_smooth_jacobian_against_central_differences(smooth):
    for x in SMOOTH_DESIGNS:
        J = smooth.jacobian(x)[0]
        worst, share = assert_gradient(lambda P: smooth.evaluate(P).F, J, x, rtol=1e-5, batched=True)
        assert worst <= 1e-5 and share == 1.0


def test_closed_form_condition_equals_finite_difference_of_the_motion(seed_analysis):
    a = seed_analysis
    rng = np.random.default_rng(3)
    u = rng.uniform(0, a.tooth.l3, 200)
    phi1 = rng.uniform(-1.5, 1.5, 200)
    x, y, nx, ny = a.tooth.point_normal(u)
    h = 1e-6
    kp, km, k = a.wave.kinematics(phi1 + h), a.wave.kinematics(phi1 - h), a.wave.kinematics(phi1)
    (xp, yp), (xm, ym) = to_s2(kp, x, y), to_s2(km, x, y)
    vx, vy = (xp - xm) / (2 * h), (yp - ym) / (2 * h)
    # the normal turned into S2, then back: f = n1 . W21^T dr2/dphi1
    cb, sb = np.cos(k.beta), np.sin(k.beta)
    n2x, n2y = cb * nx + sb * ny, -sb * nx + cb * ny
    assert np.allclose(conjugate_residual(a.tooth, a.wave, u, phi1), n2x * vx + n2y * vy, atol=1e-8)


@pytest.fixture(scope="module")
def wave():
    return EllipticWave.from_design(seed_base())


def test_radius_derivatives_match_finite_differences(wave):
    x, h = np.linspace(-1.4, 1.4, 15), 1e-5
    rho, drho, d2rho = wave.radius(x)
    rp, rm = wave.radius(x + h)[0], wave.radius(x - h)[0]
    assert np.allclose(drho, (rp - rm) / (2 * h), atol=1e-8)
    assert np.allclose(d2rho, (rp - 2 * rho + rm) / h ** 2, atol=1e-4)


def test_pose_derivatives_match_finite_differences(wave):
    x, h = np.linspace(-1.4, 1.4, 15), 1e-6
    k, kp, km = wave.kinematics(x), wave.kinematics(x + h), wave.kinematics(x - h)
    assert np.allclose(k.dg, (kp.g - km.g) / (2 * h), atol=1e-8)
    assert np.allclose(k.dbeta, (kp.beta - km.beta) / (2 * h), atol=1e-8)
