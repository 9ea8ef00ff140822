"""The face's worst sections as objectives (MODEL.md §12, `metric@face`): the batched values against the
sections' analyses, the exact Jacobian's columns (the tooth, w0*, the face's geometry and the taper, with
the fixed CS moving with the design section) against central differences, the gap of two sections against
the brute force, and a face-aware optimisation run with refinement."""
from dataclasses import replace

import numpy as np
import pytest
from brute import assert_brute_backlash
from conftest import REPO
from gradcheck import assert_gradient, roundoff

import hdopt
from hdopt.engine.analysis import analyse
from hdopt.model.profile import FlexsplineTooth
from hdopt.workflows.face import analyse_face

FACE = REPO / "configs" / "seed_face.yaml"
OBJECTIVES = ("interference_margin_um@face", "least_gap_um@face", "backlash_working_mean_um@face",
              "teeth_in_contact@face", "backlash_working_mean_um")
VARIABLES = ("optimise.variables={rho_a: [0.45, 0.85], rho_f: [0.45, 0.85], gamma_deg: [7, 16], "
             "gear.w0_coefficient: [0.9, 1.1], face.diaphragm_distance: [20, 60], face.width: [4, 12], "
             "face.taper_um_per_mm: [-5, 5]}")


def face_objectives(*extra):
    cfg = hdopt.load_config(FACE, [f"optimise.objectives=[{', '.join(OBJECTIVES)}]", "optimise.constraints={}",
                                   VARIABLES, *extra])
    return hdopt.Objectives(cfg)


def test_face_objectives_are_the_worst_sections_of_the_face_analysis():
    """Objectives.evaluate's `x@face` are analyse_face's worst sections (the same engine, batched over
    designs and sections), and its plain metric the design section's own analysis."""
    obj = face_objectives()
    X = np.array([[0.62, 0.62, 11.8, 1.0, 35.0, 8.0, 0.0], [0.45, 0.45, 12.2, 1.0, 35.0, 8.0, 1.5],
                  [0.5, 0.6, 13.0, 1.05, 30.0, 10.0, -1.0]])
    ev = obj.evaluate(X)
    assert ev.valid.all()
    for x, f in zip(X, ev.F):
        values = dict(zip(obj.variable_keys, x))
        over = [f"{k}={float(v)!r}" for k, v in values.items()]
        cfg = hdopt.load_config(FACE, over)
        res = analyse_face(cfg)
        worst = res.worst()
        for q, name in enumerate(OBJECTIVES[:4]):
            assert f[q] == pytest.approx(worst[name.removesuffix("@face")][0], rel=1e-12, abs=1e-12), name
        planar = analyse(cfg.design(), cfg.numerics(), profiles=("fitted",)).metrics()["fitted"]
        assert f[4] == pytest.approx(planar["backlash_working_mean_um"], rel=1e-12)


def test_a_face_metric_without_a_face_is_a_config_error():
    with pytest.raises(hdopt.ConfigError, match="face"):
        hdopt.load_config(REPO / "configs" / "seed_base.yaml", ["optimise.objectives=[least_gap_um@face]"])


@pytest.mark.parametrize("x", [[0.62, 0.62, 11.8, 1.0, 35.0, 8.0, 0.0], [0.47, 0.5, 12.6, 1.03, 28.0, 9.0, 1.2]])
def test_face_jacobian_columns_against_central_differences(x):
    """Every column - rho_a, rho_f, gamma, w0* (the design section's CS moves with them), the diaphragm
    distance and the width (the sections' deflections and positions) and the taper (their tooth's shift) -
    of every face objective and of the plain one."""
    obj = face_objectives()
    x = np.asarray(x)
    J = obj.jacobian(x)[0]
    assert np.isfinite(J).all()
    worst, judged = assert_gradient(lambda P: obj.evaluate(P).F, J, x, noise=roundoff(obj.names), batched=True)
    assert judged >= 0.85
    taper = obj.variables.index("face.taper_um_per_mm")
    assert np.all(J[:4 - 1, taper] != 0.0) and J[4, taper] == 0.0       # the taper moves the sections only


def test_two_sections_against_the_brute_force():
    """Two coned, tapered sections of one design (z = -4 and +4 mm of a face 8 mm wide, L 35 mm, taper
    1.5 um/mm) against the design section's fitted CS, brute force (support/brute.py: its own wave, frames,
    contacts and gap, the section's deflection and shifted flank as inputs): per pair, least gap and margin
    within 0.3 um."""
    cfg = hdopt.load_config(FACE, ["flexspline.rho_a=0.45", "flexspline.rho_f=0.45", "flexspline.gamma_deg=12.2",
                                   "face.taper_um_per_mm=1.5"])
    res = analyse_face(cfg)
    planar = analyse(replace(cfg.design(), cs_offset=0.0), cfg.numerics(), profiles=("fitted",))
    cx, cy = planar.fitted_cs.polyline(3000)
    for k in (0, len(res.z) - 1):
        a = res.analyses[k]
        assert a.design.fs_shift == pytest.approx(1.5e-3 * res.z[k]) and a.design.w0_scale != 1.0
        assert a.tooth == FlexsplineTooth.from_design(a.design)           # the shifted flank the brute force takes
        assert_brute_backlash(a, a.backlash["given"], cx, cy)


def test_a_face_aware_optimisation_with_the_taper_a_variable(tmp_path):
    """`hdopt optimise` with face objectives and the taper a variable: a front whose reported objectives
    are the face's worst sections of its designs, and a refinement with the exact Jacobian."""
    from hdopt.optimise.run import run_optimise

    cfg = hdopt.load_config(FACE, [
        "optimise.objectives=[interference_margin_um@face, backlash_working_mean_um@face]",
        "optimise.constraints={least_gap_um@face: -60.0}", "optimise.variables.face.taper_um_per_mm=[-5, 5]",
        "optimise.pop_size=8", "optimise.generations=3", "optimise.refine.points=1", "optimise.refine.max_iter=3",
        "analysis.pose_samples=361", "analysis.flank_samples=121", "analysis.gap_flank_samples=81",
        "analysis.gap_pose_samples=91"])
    run = run_optimise(cfg, tmp_path, figures=False)
    assert run["front_size"] >= 1 and run["evaluations"] >= 16
    import pandas as pd

    front = pd.read_csv(tmp_path / "pareto.csv")
    assert {"interference_margin_um@face", "backlash_working_mean_um@face", "face.taper_um_per_mm"} <= set(front.columns)
    obj = hdopt.Objectives(cfg)
    F = obj.evaluate(front[obj.variables].to_numpy()).F
    np.testing.assert_allclose(F, front[obj.names].to_numpy(), rtol=1e-9, atol=1e-9)


def test_the_variables_columns_are_checked():
    """X must have a column a variable: a face key among the variables does not take the others' places."""
    obj = face_objectives()
    with pytest.raises(ValueError, match="columns"):
        obj.evaluate(np.array([[0.5]]))
