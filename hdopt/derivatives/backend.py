"""Array namespaces: the model's closed forms are written once and evaluated with numpy or CasADi.

`np` itself is the numpy backend. `casadi_ns()` offers the same names over casadi's symbolic and
numeric types, so the closed forms of `model` (wave, profile, contact, spline) build CasADi graphs from
the formulas the numpy path runs (the derivatives of the objectives come from those graphs).
"""
from __future__ import annotations

import functools
import types


def _casadi_namespace() -> types.SimpleNamespace:
    import casadi as ca

    return types.SimpleNamespace(
        name="casadi",
        sin=ca.sin, cos=ca.cos, tan=ca.tan, sqrt=ca.sqrt, arctan=ca.atan, arctan2=ca.atan2,
        arccos=ca.acos, arcsin=ca.asin, abs=ca.fabs, sign=ca.sign, hypot=lambda a, b: ca.sqrt(a * a + b * b),
        minimum=ca.fmin, maximum=ca.fmax, pi=ca.pi,
    )


@functools.lru_cache(maxsize=1)
def casadi_ns() -> types.SimpleNamespace:
    """The CasADi namespace (imported on first use: the numpy path never loads casadi)."""
    return _casadi_namespace()
