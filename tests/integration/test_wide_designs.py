"""Property tests over wide ranges: every design is valid with finite metrics or invalid with a named rule."""
import math
from dataclasses import replace

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import hdopt
from hdopt.analysis import analyse
from hdopt.design import seed_base
from hdopt.errors import InvalidDesign
from hdopt.metrics import flat_metrics
from hdopt.objectives import Objectives

RULES = {"radius_not_positive", "gamma_out_of_range", "tangent_beyond_tip", "tangent_beyond_root",
         "tip_not_reached", "root_not_reached", "tip_land_vanishes", "flanks_cross", "space_closed",
         "flank_not_monotonic", "no_conjugate_profile"}
FINITE = ("conjugate_length_mm", "secondary_length_mm", "double_contact_length_mm", "blank_zone_deg",
          "contact_poses_deg")

designs = st.builds(
    lambda m, zf, dz, w0s, ha, hf, ks, tb, tc, rim, ra, rf, g: replace(
        seed_base(), m=m, z_f=zf, z_c=zf + dz, w0=w0s * m * dz / 2, ha=ha, hf=hf, ks=ks, tb=tb, tc=tc, rim=rim,
        rho_a=ra, rho_f=rf, gamma=math.radians(g)),
    st.floats(0.1, 2.0), st.integers(30, 400), st.sampled_from([1, 2, 3, 4, 6]), st.floats(0.5, 2.0),
    st.floats(0.3, 1.2), st.floats(0.4, 1.4), st.floats(0.3, 0.7), st.floats(0.0, 0.5), st.floats(0.0, 0.5),
    st.floats(0.5, 4.0), st.floats(0.02, 5.0), st.floats(0.02, 5.0), st.floats(-10.0, 60.0))


@settings(max_examples=120, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(designs)
def test_any_design_is_valid_with_finite_metrics_or_invalid_with_a_rule(d):
    try:
        a = analyse(d)
    except InvalidDesign as exc:
        assert exc.rule in RULES
        return
    m = flat_metrics(a)
    for k in FINITE:
        assert math.isfinite(m[k]), k
    assert 0.0 <= m["conjugate_length_mm"] <= a.tooth.l3 + 1e-12
    for prof in ("conjugate", "fitted"):
        b = a.backlash[prof]
        if b is None:
            assert prof == "fitted" and a.fitted_error is not None and a.fitted_error.rule.startswith("fitted_")
            continue
        assert b.engaged_pairs == int(b.pairs.engaged.sum())
        if b.engaged_pairs:
            assert all(math.isfinite(v) for v in (b.max, b.mean, b.std))
        assert np.all(np.isfinite(b.pairs.backlash[b.pairs.engaged]))


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.floats(0.02, 5.0), st.floats(0.02, 5.0), st.floats(-10.0, 60.0))
def test_objectives_never_raise_and_never_pass_nan_as_valid(ra, rf, g):
    obj = _objectives()
    ev = obj.evaluate([[ra, rf, g]])
    if ev.valid[0]:
        assert np.all(np.isfinite(ev.F)) and np.all(np.isfinite(ev.G)) and ev.rule[0] is None
    else:
        assert isinstance(ev.rule[0], str) and np.all(np.isnan(ev.F))


_OBJ = []


def _objectives():
    if not _OBJ:
        _OBJ.append(Objectives(hdopt.load_config({})))
    return _OBJ[0]
