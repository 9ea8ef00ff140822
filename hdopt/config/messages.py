"""A pydantic validation error in the words of `ConfigError`: the dotted key, the value and the rule."""
from __future__ import annotations

from typing import Any, get_args

from pydantic import BaseModel, ValidationError

from ..errors import ConfigError
from .sections import Config


def _section_model(ann: Any) -> type[BaseModel] | None:
    """The section model of a field's annotation (`X` or `X | None`), or None."""
    for t in (ann, *get_args(ann)):
        if isinstance(t, type) and issubclass(t, BaseModel):
            return t
    return None


def to_config_error(exc: ValidationError, data: Any = None) -> ConfigError:
    """The first error of a validation as a ConfigError; `data` (what was validated) tells list items apart."""
    err = exc.errors(include_url=False)[0]
    loc = [p for p in err["loc"] if p != "[key]"]   # '[key]': the error is in a mapping's key itself
    key, node = "", data
    for p in loc:                                   # list items as key[i], mapping keys dotted
        in_list = isinstance(node, list) and isinstance(p, int)
        key += f"[{p}]" if in_list else (f".{p}" if key else str(p))
        node = node[p] if in_list and p < len(node) else node.get(p) if isinstance(node, dict) else None
    kind, msg = err["type"], err["msg"]
    value: Any = err.get("input")
    if "[key]" in err["loc"]:
        return ConfigError(key, value, "not a known name here (" + msg[0].lower() + msg[1:] + ")")
    if kind == "extra_forbidden":
        model: type[BaseModel] = Config
        for part in loc[:-1]:
            field = model.model_fields.get(str(part))
            model = (_section_model(field.annotation) if field else None) or model
        allowed = ", ".join(model.model_fields)
        return ConfigError(key, value, f"unknown key (allowed here: {allowed})")
    if kind == "int_type" and isinstance(value, float):
        return ConfigError(key, value, "must be a whole number, written without a decimal point (e.g. 160)")
    if kind == "float_type" and isinstance(value, str) and _is_number(value):
        return ConfigError(key, value, "input should be a valid number, not a string: write it without the quotes")
    if kind in ("model_type", "model_attributes_type", "dict_type"):
        return ConfigError(key, value, "must be a mapping of keys (a section)")
    if kind == "value_error":
        return ConfigError(key, value, msg.removeprefix("Value error, "))
    if kind == "finite_number":
        return ConfigError(key, value, "must be a finite number (not NaN or infinity)")
    return ConfigError(key, value, msg[0].lower() + msg[1:] if msg else kind)


def _is_number(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True
