"""The metrics of the working zone, uniformity, load sharing and root strength (MODEL.md §5, §7, §7a), each
against an independent computation on six designs of each of two gear sets: the working zone's mean and
max and the cv from the folder's backlash.csv, the teeth in contact from summary.json's contact poses, and
the root stress index from a dense polyline of the flank whose 30-deg point is found numerically."""
import json
import math

import numpy as np
import pandas as pd
import pytest

import hdopt
from hdopt.io.results import write_analysis

GEAR_SETS = {"seed": ["gear.module=0.32", "gear.z_flexspline=160", "gear.z_circular=162"],
             "m0.5_z100": ["gear.module=0.5", "gear.z_flexspline=100", "gear.z_circular=102"]}
# rho_a, rho_f in modules of 0.32 mm (scaled to the gear set), gamma in deg; the last two put the critical
# point at the root end D (psi_D < 30 deg: a large, flat fillet)
DESIGNS = [(0.62, 0.62, 11.8), (0.5, 0.8, 14.0), (0.7, 0.55, 9.5), (0.45, 0.45, 12.5), (0.85, 0.85, 8.0),
           (0.55, 1.2, 15.0)]


def analysed(tmp_path_factory):
    out = []
    for gear, keys in GEAR_SETS.items():
        m = float(keys[0].split("=")[1])
        for k, (a, f, g) in enumerate(DESIGNS):
            s = m / 0.32
            cfg = hdopt.load_config({}, keys + [f"flexspline.rho_a={a * s}", f"flexspline.rho_f={f * s}",
                                                f"flexspline.gamma_deg={g}", "analysis.working_zone_deg=20"])
            an = hdopt.analyse_config(cfg)
            folder = tmp_path_factory.mktemp(f"{gear}_{k}")
            write_analysis(an, folder)
            out.append((gear, an, folder))
    return out


@pytest.fixture(scope="module")
def cases(tmp_path_factory):
    return analysed(tmp_path_factory)


def test_working_zone_and_cv_from_backlash_csv(cases):
    for gear, an, folder in cases:
        bl = pd.read_csv(folder / "backlash.csv")
        m = json.loads((folder / "summary.json").read_text())["metrics"]
        for prof in ("conjugate", "fitted"):
            rows = bl[(bl.cs_profile == prof) & bl.engaged]
            work = rows[rows.phi_deg <= 20.0 + 1e-9]
            assert len(work) >= 5, (gear, prof)              # pairs 0..8 at Zf 160, 0..5 at Zf 100 (backlash.csv: 12 digits)
            b = rows.backlash_um.to_numpy()
            got = m[prof]
            assert got["backlash_working_mean_um"] == pytest.approx(work.backlash_um.mean(), rel=1e-9)
            assert got["backlash_working_max_um"] == pytest.approx(work.backlash_um.max(), rel=1e-9)
            assert got["backlash_cv"] == pytest.approx(b.std() / b.mean(), rel=1e-9)
            assert got["backlash_cv"] == pytest.approx(got["backlash_std_um"] / got["backlash_mean_um"], rel=1e-12)


def test_working_zone_follows_its_key():
    """A narrower working zone holds fewer pairs: 5 deg at Zf 160 holds pairs 0, 1, 2 (0, 2.25, 4.5 deg)."""
    a = hdopt.analyse_config(hdopt.load_config({}, ["analysis.working_zone_deg=5"]))
    p = a.backlash["fitted"].pairs
    assert a.metrics()["fitted"]["backlash_working_mean_um"] == pytest.approx(np.mean(p.backlash[:3]) * 1e3, rel=1e-12)
    assert a.metrics()["fitted"]["backlash_working_max_um"] == pytest.approx(np.max(p.backlash[:3]) * 1e3, rel=1e-12)


def test_teeth_in_contact_from_the_contact_poses(cases):
    for gear, an, folder in cases:
        m = json.loads((folder / "summary.json").read_text())["metrics"]
        assert m["teeth_in_contact"] == pytest.approx(2 * an.design.z_f * m["contact_poses_deg"] / 360.0, rel=1e-14)
    seed = cases[0][1].metrics()
    assert seed["teeth_in_contact"] == pytest.approx(20.7, abs=0.05)     # MODEL.md §5: base design ~ 20.7


def polyline_root(an, n: int = 200_001):
    """Y_F Y_S of an analysed design from a dense polyline of its concave arc: T where the chord's direction
    makes 30 deg with the tooth axis (interpolated between vertices), or the arc's end it does not reach."""
    t = an.tooth
    u = np.linspace(t.l2, t.l3, n)
    x, y, _, _ = t.point_normal(u)
    ang = np.arctan2(np.diff(x), -np.diff(y))            # the chord's angle from -y1, toward +x1 (grows to D)
    xa, ya = t.point_normal(np.array([0.0]))[:2]
    mid_x, mid_y = 0.5 * (x[1:] + x[:-1]), 0.5 * (y[1:] + y[:-1])
    target = math.radians(30.0)
    if ang[0] > target:
        Tx, Ty, rule = x[0], y[0], "C"
    elif ang[-1] < target:
        Tx, Ty, rule = x[-1], y[-1], "D"
    else:
        i = int(np.argmax(ang >= target))
        w = (target - ang[i - 1]) / (ang[i] - ang[i - 1])
        Tx, Ty, rule = mid_x[i - 1] + w * (mid_x[i] - mid_x[i - 1]), mid_y[i - 1] + w * (mid_y[i] - mid_y[i - 1]), "30deg"
    s_f, h_f = 2 * Tx, ya[0] - Ty
    L, q = s_f / h_f, s_f / (2 * t.rho_f)
    y_f = 6 * h_f * an.design.m / s_f ** 2
    y_s = (1.2 + 0.13 * L) * q ** (1 / (1.21 + 2.3 / L))
    return {"s_F_mm": s_f, "h_F_mm": h_f, "Y_F": y_f, "Y_S": y_s, "index": y_f * y_s, "rule": rule}


def test_root_stress_index_against_a_dense_polyline(cases):
    rules = set()
    for gear, an, folder in cases:
        m = json.loads((folder / "summary.json").read_text())["metrics"]
        ref = polyline_root(an)
        parts = m["root_stress"]
        assert parts["rule"] == ref["rule"], (gear, an.design)
        rules.add(ref["rule"])
        for k in ("s_F_mm", "h_F_mm", "Y_F", "Y_S"):
            assert parts[k] == pytest.approx(ref[k], rel=1e-6), (gear, k)
        assert m["root_stress_index"] == pytest.approx(ref["index"], rel=1e-6)
    assert rules == {"30deg", "D"}


def test_root_stress_index_of_the_seed_base_tooth(cases):
    """MODEL.md §7a's independent value: 2.0555 (s_F 0.66220 mm, h_F 0.42272 mm, Y_F 1.85086, Y_S 1.11055)."""
    m = cases[0][1].metrics()
    p = m["root_stress"]
    assert m["root_stress_index"] == pytest.approx(2.0555, abs=5e-5)
    assert (p["s_F_mm"], p["h_F_mm"]) == pytest.approx((0.66220, 0.42272), abs=5e-6)
    assert (p["Y_F"], p["Y_S"]) == pytest.approx((1.85086, 1.11055), abs=5e-6)
    assert p["rule"] == "30deg"


def test_root_stress_index_is_scale_free(cases):
    """Y_F and Y_S are ratios: scaling every length by k leaves the index as it is."""
    from hdopt.model.profile import FlexsplineTooth
    from hdopt.model.strength import root_strength

    d = cases[0][1].design
    base = root_strength(FlexsplineTooth.from_design(d), d.m).index
    for k in (0.5, 3.0):
        s = d.scaled(k)
        assert root_strength(FlexsplineTooth.from_design(s), s.m).index == pytest.approx(base, rel=1e-12)
