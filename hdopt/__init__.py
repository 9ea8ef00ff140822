"""hdopt: meshing analysis and optimisation of double-circular-arc harmonic drives."""
from __future__ import annotations

__version__ = "0.1.0"

from .errors import ConfigError, HdoptError, InvalidDesign

# imported on first use: `python -m hdopt.cli` imports this package, and a bad config should fail before
# numpy, scipy and the meshing core load
_LAZY = {"Analysis": ".engine.analysis", "Numerics": ".model.design", "analyse": ".engine.analysis",
         "Design": ".model.design", "Objectives": ".problem.objectives"}


def load_config(source, overrides=()):
    """A validated configuration from a YAML path or a dict (see hdopt.config)."""
    from .config import load_config as _load

    return _load(source, overrides)


def analyse_config(cfg):
    """The full analysis of a Config (or YAML path / dict)."""
    from .config import Config
    from .engine.analysis import analyse

    if not isinstance(cfg, Config):
        cfg = load_config(cfg)
    return analyse(cfg.design(), cfg.numerics())


def __getattr__(name):
    if name in _LAZY:
        import importlib

        value = getattr(importlib.import_module(_LAZY[name], __name__), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'hdopt' has no attribute {name!r}")


__all__ = ["Analysis", "Objectives", "ConfigError", "Design", "HdoptError", "InvalidDesign", "Numerics", "analyse",
           "analyse_config", "load_config", "__version__"]
