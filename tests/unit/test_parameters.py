"""The parameter map (`config.parameters`): each continuous key's rate beside its value, checked against
central differences of `design_from`, and the map against the sections and the derivatives' parameters."""
import dataclasses
import math

import numpy as np
import pytest

from hdopt.config import (FACE_GEOMETRY_KEYS, FIELDS, MAPPED_KEYS, Config, continuous_keys, design_from, design_rates,
                          load_config)
from hdopt.derivatives.symbolic import EXTRA_FIELDS, TOOTH_FIELDS
from hdopt.model.face import SECTION_FIELDS

W0_GIVEN = {"gear": {"w0": 0.33}}          # a config that gives w0 in mm (gear.w0 varies, not its coefficient)
FACE = {"face": {"width": 8.0, "sections": 5, "diaphragm_distance": 35.0, "taper_um_per_mm": 0.4}}
# the Design field of the face (MODEL.md §12) that is no parameter of the derivatives: each section's fs_shift is
FACE_FIELDS = ("taper",)      # (its taper z)


def _sections(key):
    if key.startswith("face."):
        return load_config(FACE).sections()
    return (load_config(W0_GIVEN) if key == "gear.w0" else Config()).sections()


def _field_differences(sections, keys, x, h):
    """{Design field: [central difference d field / d key for each key]} at values x of the keys."""
    out = {}
    for j, key in enumerate(keys):
        up, dn = dict(zip(keys, x)), dict(zip(keys, x))
        up[key] += h
        dn[key] -= h
        a, b = design_from(sections, up), design_from(sections, dn)
        for f in dataclasses.fields(a):
            va, vb = getattr(a, f.name), getattr(b, f.name)
            if isinstance(va, float) and va != vb:
                out.setdefault(f.name, [0.0] * len(keys))[j] = (va - vb) / (2.0 * h)
    return out


def _value(sections, key):
    sec, name = key.split(".", 1)
    return float(sections[sec][name])


def _assert_rates(sections, keys, x):
    rates = design_rates(sections, keys, dict(zip(keys, x)))
    fd = _field_differences(sections, keys, x, 1e-4)
    assert set(rates) >= set(fd)
    for field, row in rates.items():
        assert row == pytest.approx(fd.get(field, [0.0] * len(keys)), rel=1e-7, abs=1e-12), field


@pytest.mark.parametrize("key", MAPPED_KEYS)
def test_each_continuous_key_rate_is_central_difference(key):
    sections = _sections(key)
    _assert_rates(sections, [key], [_value(sections, key)])


def test_module_and_w0_coefficient_together():
    sections = Config().sections()
    keys = ["gear.module", "gear.w0_coefficient", "flexspline.gamma_deg"]
    for x in ([0.32, 1.0, 11.8], [0.5, 0.9, 7.0], [0.41, 1.1, 16.0]):
        _assert_rates(sections, keys, x)
    rates = design_rates(sections, keys, {"gear.module": 0.5, "gear.w0_coefficient": 0.9})
    half_dz = (162 - 160) / 2.0
    assert rates["w0"] == [0.9 * half_dz, 0.5 * half_dz, 0.0]
    assert rates["m"] == [1.0, 0.0, 0.0]
    assert rates["gamma"] == [0.0, 0.0, math.pi / 180.0]


def test_the_map_covers_every_continuous_key_once():
    assert sorted(MAPPED_KEYS + FACE_GEOMETRY_KEYS) == sorted(continuous_keys())
    assert len(set(MAPPED_KEYS)) == len(MAPPED_KEYS)


def test_the_fields_are_the_derivatives_parameters():
    fields = [p.field for p in FIELDS]
    assert len(set(fields)) == len(fields)
    # the taper moves the derivatives' parameter fs_shift of each section (`model.face`): not one itself
    assert (set(fields) - set(FACE_FIELDS)) | set(SECTION_FIELDS) == set(TOOTH_FIELDS + EXTRA_FIELDS)


def test_radians_are_math_radians_bit_for_bit():
    sections = Config().sections()
    rng = np.random.default_rng(3)
    for x in np.r_[rng.uniform(-89.9, 89.9, 2000), 0.0, 11.8, -0.0]:
        assert design_from(sections, {"flexspline.gamma_deg": float(x)}).gamma == math.radians(float(x))


def test_only_the_moved_fields_and_unknown_keys_refused():
    sections = Config().sections()
    assert set(design_rates(sections, ["flexspline.rho_a", "circular.flank_offset_um"])) == {"rho_a", "cs_offset"}
    assert set(design_rates(sections, ["gear.module"])) == {"m", "w0"}
    assert set(design_rates(load_config(W0_GIVEN).sections(), ["gear.module"])) == {"m"}
    with pytest.raises(ValueError, match="not continuous design keys"):
        design_rates(sections, ["gear.z_flexspline"])
