"""YAML configuration: validated, frozen settings (MODEL.md §1 keys and defaults).

    sections.py    the pydantic models of the sections and `Config`; `continuous_keys`
    checks.py      the rules that span keys and sections (`cross_checks`)
    loading.py     YAML files, `--set` overrides, circular.given_from, `load_config`
    messages.py    pydantic's validation errors as `ConfigError`s
    parameters.py  the parameter map: config key → Design field → symbolic parameter, with its rate
                   (`design_from` and its derivative `design_rates`)

This is the only place where the user's degrees and coefficients become the core's millimetres and
radians (`Config.design`, `Config.numerics`). Every rule broken by a file, a dict or a `--set` override
raises `ConfigError` naming the key, the value and the rule.
"""
from .checks import cross_checks
from .loading import apply_override, load_config, read_yaml
from .messages import to_config_error
from .parameters import (
    CENTRES_KEYS,
    DESIGN_SECTIONS,
    FACE_GEOMETRY_KEYS,
    FIELDS,
    MAPPED_KEYS,
    Linear,
    W0,
    design_from,
    design_rates,
    face_from,
    given_arcs,
    section_rates,
    with_values,
)
from .sections import (
    DEFAULT_VARIABLES,
    SHORT_VARIABLES,
    AnalysisConfig,
    FaceConfig,
    ArcConfig,
    Bounds,
    CircularConfig,
    Config,
    FlexsplineConfig,
    GearConfig,
    GivenCSConfig,
    OptimiseConfig,
    ParallelConfig,
    RefineConfig,
    SelectConfig,
    Spread,
    StudyBase,
    StudyConfig,
    ToleranceConfig,
    continuous_keys,
)

__all__ = [
    "CENTRES_KEYS", "DEFAULT_VARIABLES", "DESIGN_SECTIONS", "FACE_GEOMETRY_KEYS", "FIELDS", "MAPPED_KEYS", "SHORT_VARIABLES",
    "W0", "AnalysisConfig", "ArcConfig", "Bounds", "CircularConfig", "Config", "FaceConfig", "FlexsplineConfig",
    "GearConfig", "GivenCSConfig", "Linear", "OptimiseConfig", "ParallelConfig", "RefineConfig",
    "SelectConfig", "Spread", "StudyBase", "StudyConfig", "ToleranceConfig", "apply_override",
    "continuous_keys", "cross_checks", "design_from", "design_rates", "face_from", "given_arcs", "load_config",
    "read_yaml", "section_rates", "to_config_error", "with_values",
]
