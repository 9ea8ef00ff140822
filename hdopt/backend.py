"""Array namespaces: the model's closed forms are written once and evaluated with numpy or CasADi.

`np` itself is the numpy backend. `CASADI` offers the same names over casadi's symbolic and numeric
types, so `wave.py`, `profile.py` and `conjugate.py` build CasADi graphs from the formulas the numpy
path runs (the derivatives of hdopt.objectives come from those graphs).
"""
from __future__ import annotations

import types


def _casadi_namespace() -> types.SimpleNamespace:
    import casadi as ca

    return types.SimpleNamespace(
        name="casadi",
        sin=ca.sin, cos=ca.cos, tan=ca.tan, sqrt=ca.sqrt, arctan=ca.atan, arctan2=ca.atan2,
        arccos=ca.acos, arcsin=ca.asin, abs=ca.fabs, sign=ca.sign, hypot=lambda a, b: ca.sqrt(a * a + b * b),
        minimum=ca.fmin, maximum=ca.fmax, pi=ca.pi,
    )


_CASADI = None


def casadi_ns() -> types.SimpleNamespace:
    """The CasADi namespace (imported on first use: the numpy path never loads casadi)."""
    global _CASADI
    if _CASADI is None:
        _CASADI = _casadi_namespace()
    return _CASADI
