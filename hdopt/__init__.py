"""hdopt: meshing analysis and optimisation of double-circular-arc harmonic drives."""
from __future__ import annotations

__version__ = "0.1.0"

from .analysis import Analysis, Numerics, analyse  # noqa: E402
from .design import Design  # noqa: E402
from .errors import ConfigError, HdoptError, InvalidDesign  # noqa: E402


def load_config(source, overrides=()):
    """A validated configuration from a YAML path or a dict (see hdopt.config)."""
    from .config import load_config as _load

    return _load(source, overrides)


def analyse_config(cfg):
    """The full analysis of a Config (or YAML path / dict)."""
    from .config import Config

    if not isinstance(cfg, Config):
        cfg = load_config(cfg)
    return analyse(cfg.design(), cfg.numerics())


def __getattr__(name):
    if name == "Objectives":                      # imported on first use (CasADi loads lazily)
        from .objectives import Objectives

        return Objectives
    raise AttributeError(f"module 'hdopt' has no attribute {name!r}")


__all__ = ["Analysis", "Objectives", "ConfigError", "Design", "HdoptError", "InvalidDesign", "Numerics", "analyse",
           "analyse_config", "load_config", "__version__"]
