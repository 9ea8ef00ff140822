"""The variants of MODEL.md §9: cosine wave generators (exact, small deformation), w0 in mm, and the
centre-based profile of Liu et al. (Machines 13 (2025) 535), checked the way Liu's paper computes."""
import math
from dataclasses import replace

import numpy as np
import pytest

import hdopt
from brute import BruteMesh
from conftest import REPO
from hdopt.engine.analysis import analyse
from hdopt.model.contact import conjugate_residual
from hdopt.model.design import seed_base
from hdopt.errors import ConfigError, InvalidDesign
from hdopt.problem.objectives import Objectives
from hdopt.model.profile import FlexsplineTooth
from hdopt.model.wave import CosineWave


@pytest.fixture(scope="module")
def liu():
    cfg = hdopt.load_config(REPO / "configs" / "liu2025.yaml")
    return cfg, analyse(cfg.design(), cfg.numerics())






def test_every_contact_satisfies_the_condition_on_every_wave(liu):
    for d in (liu[1].design, replace(seed_base(), wave_generator="cosine"),
              replace(seed_base(), wave_generator="cosine", kinematics="small_deformation")):
        a = analyse(d)
        assert len(a.contacts.u) > 50
        assert np.max(np.abs(conjugate_residual(a.tooth, a.wave, a.contacts.u, a.contacts.phi1))) < 1e-10


def test_cosine_wave_is_inextensible():
    d = seed_base()
    w = CosineWave.from_design(replace(d, wave_generator="cosine"))
    assert w.r0 + w.e == pytest.approx(d.r_m + d.w0, abs=1e-14)
    t = np.linspace(0, 2 * math.pi, 8193)[:-1]
    rho, drho, _ = w.radius(t)
    assert np.mean(np.hypot(rho, drho)) == pytest.approx(d.r_m, rel=1e-13)
    assert float(w.phi_of_phi1(math.pi / 2)) == pytest.approx(math.pi / 2, abs=1e-13)


def test_exact_cosine_agrees_with_the_brute_force():
    d = replace(seed_base(), wave_generator="cosine")
    a = analyse(d)
    bm = BruteMesh(d, a.tooth)
    c = a.contacts
    u = np.unique(c.u)[::15]
    brute = bm.contacts(u)
    bu, bxy = np.array([b[0] for b in brute]), np.array([(b[2], b[3]) for b in brute])
    sel = np.isin(c.u, u)
    worst = max(np.hypot(*(bxy[bu == uu] - (x, y)).T).min() for uu, x, y in zip(c.u[sel], c.x2[sel], c.y2[sel])
                if np.any(bu == uu))
    assert worst < 0.5e-3


def test_small_deformation_is_the_exact_cosine_to_first_order():
    """Liu's kinematics equal the exact cosine curve's up to terms of order (w0/r_m)^2."""
    from hdopt.model.wave import build_wave
    d = replace(seed_base(), wave_generator="cosine")
    exact, small = build_wave(d), build_wave(replace(d, kinematics="small_deformation"))
    phi = np.linspace(-math.pi / 2, math.pi / 2, 181)
    ke, ks = exact.kinematics(exact.phi1_of_phi(phi)), small.kinematics(phi)
    eps = d.w0 / d.r_m
    assert np.max(np.abs(ke.rho - ks.rho)) <= 5 * eps ** 2 * d.r_m
    assert np.max(np.abs(ke.mu - ks.mu)) <= 5 * eps ** 2
    assert np.max(np.abs(exact.phi1_of_phi(phi) - small.polar(phi))) <= 5 * eps ** 2
    # but not to second order: the relative rolling speed at the major axis is itself of that order
    assert abs(float(ks.dg[90])) == pytest.approx(eps ** 2, rel=0.02) and abs(float(ke.dg[90])) < 1e-12


def test_w0_in_mm_equals_the_coefficient():
    a = hdopt.load_config({"gear": {"w0": 0.32}}).design()
    b = hdopt.load_config({"gear": {"w0_coefficient": 1.0}}).design()
    assert a == b


@pytest.mark.parametrize("data, key", [
    ({"gear": {"kinematics": "small_deformation"}}, "gear.kinematics"),
    ({"gear": {"w0": 0.3, "w0_coefficient": 1.0}}, "gear.w0"),
    ({"flexspline": {"construction": "centres", "r1": 0.6}}, "flexspline.c1"),
    ({"flexspline": {"r1": 0.6}}, "flexspline.r1"),
])
def test_variant_config_errors(data, key):
    with pytest.raises(ConfigError) as info:
        hdopt.load_config(data)
    assert info.value.key == key


def test_centres_construction_rejects_overlapping_arcs(liu):
    d = liu[1].design
    c = list(d.centres)
    c[0] = 2.0                                     # r1 so large the circles overlap
    with pytest.raises(InvalidDesign) as info:
        FlexsplineTooth.from_design(replace(d, centres=tuple(c)))
    assert info.value.rule == "arcs_overlap"


def test_optimising_needs_the_standard_construction(liu):
    with pytest.raises(ConfigError, match="standard construction"):
        Objectives(liu[0])


def test_kinematic_models_study_runs_top_to_bottom(tmp_path):
    import os
    import subprocess
    import sys
    env = {**os.environ, "HDOPT_STUDY_OUT": str(tmp_path), "MPLBACKEND": "Agg"}
    r = subprocess.run([sys.executable, str(REPO / "studies" / "03_kinematic_models.py")], capture_output=True,
                       text=True, env=env, timeout=600)
    assert r.returncode == 0, r.stderr
    assert "cosine, small deformation" in r.stdout
    assert (tmp_path / "kinematic_models.png").stat().st_size > 20_000


def test_variants_run_through_study_and_export(tmp_path):
    import subprocess
    import sys
    cli = [sys.executable, "-m", "hdopt.cli"]
    liu = str(REPO / "configs" / "liu2025.yaml")
    r = subprocess.run(cli + ["study", liu, "--out", str(tmp_path / "s"), "--set", "study.sweeps.rho_f=[0.74, 0.76, 0.785]"],
                       capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr
    import pandas as pd
    df = pd.read_csv(tmp_path / "s" / "study.csv")
    assert df.valid.all() and df.gamma_deg.nunique() == 3            # gamma follows from the centres
    r = subprocess.run(cli + ["export", liu, "--dxf", str(tmp_path / "liu.dxf")], capture_output=True, text=True,
                       timeout=300)
    assert r.returncode == 0, r.stderr
    r = subprocess.run(cli + ["study", liu, "--out", str(tmp_path / "t"), "--set", "study.sweeps.gamma_deg=[10, 12]"],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 2 and "gamma follows from the centres" in r.stderr
