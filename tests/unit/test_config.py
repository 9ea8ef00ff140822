"""Configuration: MODEL.md §1 defaults, strict validation with the key, the value and the rule."""
import math

import pytest
from conftest import REPO

from hdopt.config import Config, load_config
from hdopt.errors import ConfigError
from hdopt.model.design import seed_base


def test_defaults_are_the_seed_base_design():
    assert Config().design() == seed_base()


def test_seed_base_yaml_is_the_default_config():
    assert load_config(REPO / "configs" / "seed_base.yaml") == Config()


def test_degrees_become_radians_once():
    cfg = load_config({"flexspline": {"gamma_deg": 30}})
    assert cfg.design().gamma == pytest.approx(math.radians(30.0), abs=1e-15)


def test_derived_w0():
    d = load_config({"gear": {"module": 0.5, "z_flexspline": 100, "z_circular": 104, "w0_coefficient": 0.9}}).design()
    assert d.w0 == pytest.approx(0.9 * 0.5 * 4 / 2)


def test_overrides_are_typed_and_nested():
    cfg = load_config({}, ["flexspline.rho_a=0.7", "analysis.cs_profile=conjugate", "gear.z_circular=164"])
    assert cfg.flexspline.rho_a == 0.7 and cfg.analysis.cs_profile == "conjugate" and cfg.gear.z_circular == 164


def test_override_accepts_exponent_without_dot():
    assert load_config({}, ["analysis.contact_tolerance_um=5e-1"]).analysis.contact_tolerance_um == 0.5


@pytest.mark.parametrize("data, overrides, key, words", [
    ({"gear": {"modul": 1}}, [], "gear.modul", "unknown key"),
    ({"gearbox": {}}, [], "gearbox", "unknown key"),
    ({"flexspline": {"rho_a": -1}}, [], "flexspline.rho_a", "greater than 0"),
    ({"flexspline": {"rho_a": "big"}}, [], "flexspline.rho_a", "valid number"),
    ({"flexspline": {"rho_a": True}}, [], "flexspline.rho_a", "valid number"),
    ({"flexspline": {"rho_a": float("nan")}}, [], "flexspline.rho_a", "finite"),
    ({"gear": {"z_flexspline": 160.5}}, [], "gear.z_flexspline", "whole number"),
    ({"gear": {"z_circular": 158}}, [], "gear.z_circular", "greater than gear.z_flexspline"),
    ({"flexspline": {"gamma_deg": 95}}, [], "flexspline.gamma_deg", "less than 90"),
    ({"analysis": {"cs_profile": "best"}}, [], "analysis.cs_profile", "'conjugate', 'fitted' or 'given'"),
    ({"flexspline": [1, 2]}, [], "flexspline", "mapping"),
    ({}, ["flexspline.rho_a"], "--set", "KEY=VALUE"),
    ({"flexspline": {"rho_a": 0.5}}, ["flexspline.rho_a.x=1"], "flexspline.rho_a", "not a section"),
    ({}, ["flexspline.rho_a=[1"], "flexspline.rho_a", "YAML"),
])
def test_bad_input_names_key_value_and_rule(data, overrides, key, words):
    with pytest.raises(ConfigError) as info:
        load_config(data, overrides)
    assert info.value.key == key
    assert words in str(info.value)
    assert "\n" not in str(info.value)


@pytest.mark.parametrize("text, words", [
    ("gear:\n  module: 0.3\n  module: 0.4\n", "duplicate key"),
    ("gear:\n\tmodule: 0.3\n", "a tab character at line 2"),
    ("", "empty"),
    ("- 1\n- 2\n", "mapping of sections"),
    ("gear: {module: 0.3\n", "YAML syntax error"),
])
def test_bad_files(tmp_path, text, words):
    p = tmp_path / "c.yaml"
    p.write_text(text)
    with pytest.raises(ConfigError) as info:
        load_config(p)
    assert words in str(info.value)


def test_missing_directory_and_binary_files(tmp_path):
    with pytest.raises(ConfigError, match="does not exist"):
        load_config(tmp_path / "nope.yaml")
    with pytest.raises(ConfigError, match="is a directory"):
        load_config(tmp_path)
    p = tmp_path / "bin.yaml"
    p.write_bytes(b"gear: {module: \xff\xfe}\n")
    with pytest.raises(ConfigError, match="not UTF-8"):
        load_config(p)
