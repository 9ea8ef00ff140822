"""Reading a config: YAML files (duplicate keys refused, 1e-3 a number), `--set` overrides,
circular.given_from, and `load_config`, which validates the result (`sections`, `checks`)."""
from __future__ import annotations

import copy
import json
import os
import re
from pathlib import Path

import yaml
from pydantic import ValidationError

from ..errors import ConfigError
from .checks import cross_checks
from .messages import to_config_error
from .sections import Config


class _Loader(yaml.SafeLoader):
    """Safe YAML that refuses duplicate keys and reads 1e-3 as a number."""


def _no_duplicates(loader: _Loader, node: yaml.Node, path: str = "") -> None:
    """ConfigError naming the first key given twice in any mapping, by its dotted path and both lines."""
    if isinstance(node, yaml.SequenceNode):
        for i, item in enumerate(node.value):
            _no_duplicates(loader, item, f"{path}[{i}]")
    elif isinstance(node, yaml.MappingNode):
        first: dict = {}
        for key_node, value_node in node.value:
            name = key_node.value if isinstance(key_node, yaml.ScalarNode) else repr(key_node.value)
            where = f"{path}.{name}" if path else name
            if name in first:
                raise ConfigError(where, loader.construct_object(value_node, deep=True),
                                  f"duplicate key (line {key_node.start_mark.line + 1}, first at line {first[name]})")
            first[name] = key_node.start_mark.line + 1
            _no_duplicates(loader, value_node, where)


def _mapping(loader: _Loader, node: yaml.MappingNode, deep: bool = False) -> dict:
    out: dict = {}
    for key_node, value_node in node.value:
        key = loader.construct_object(key_node, deep=deep)
        if key in out:
            raise ConfigError(str(key), None, f"duplicate key (line {key_node.start_mark.line + 1})")
        out[key] = loader.construct_object(value_node, deep=deep)
    return out


_Loader.add_constructor(yaml.resolver.BaseResolver.DEFAULT_MAPPING_TAG, _mapping)
_Loader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(r"""^(?:[-+]?(?:[0-9][0-9_]*)\.[0-9_]*(?:[eE][-+]?[0-9]+)?
                 |[-+]?(?:[0-9][0-9_]*)(?:[eE][-+]?[0-9]+)
                 |\.[0-9_]+(?:[eE][-+]?[0-9]+)?
                 |[-+]?\.(?:inf|Inf|INF)
                 |\.(?:nan|NaN|NAN))$""", re.X),
    list("-+0123456789."))


def read_yaml(path: str | os.PathLike) -> dict:
    """The top-level mapping of a YAML file, or ConfigError saying what is wrong with the file."""
    p = Path(path)
    if p.is_dir():
        raise ConfigError("", str(p), f"config '{p}' is a directory, not a YAML file")
    try:
        raw = p.read_bytes()
    except FileNotFoundError:
        raise ConfigError("", str(p), f"config file '{p}' does not exist") from None
    except OSError as exc:
        raise ConfigError("", str(p), f"cannot read config file '{p}': {exc.strerror}") from None
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        line = raw.count(b"\n", 0, exc.start) + 1
        column = exc.start - (raw.rfind(b"\n", 0, exc.start) + 1) + 1
        raise ConfigError("", str(p), f"config file '{p}' is not UTF-8 text (line {line}, column {column}: "
                                      f"byte 0x{raw[exc.start]:02x}); save it as UTF-8") from None
    loader = _Loader(text)
    try:
        node = loader.get_single_node()
        if node is not None:
            _no_duplicates(loader, node)
        data = loader.construct_document(node) if node is not None else None
    except yaml.MarkedYAMLError as exc:
        raise ConfigError("", str(p), f"config file '{p}': {_yaml_problem(exc)}") from None
    except yaml.YAMLError as exc:
        raise ConfigError("", str(p), f"config file '{p}': YAML error: {exc}") from None
    finally:
        loader.dispose()
    sections = ", ".join(Config.model_fields)
    if data is None:
        raise ConfigError("", str(p), f"config file '{p}' is empty: expected sections such as {sections}")
    if not isinstance(data, dict):
        what = "a list" if isinstance(data, list) else repr(data)[:40]
        raise ConfigError("", str(p), f"config file '{p}' holds {what} at the top level; it must be a mapping of "
                                      f"sections ({sections})")
    return data


def _yaml_problem(exc: yaml.MarkedYAMLError) -> str:
    """A YAML error in words: what, and where (line and column of the file)."""
    mark = exc.problem_mark or exc.context_mark
    where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark else ""
    problem = exc.problem or ""
    if isinstance(exc, yaml.scanner.ScannerError) and "'\\t'" in problem:
        return f"a tab character{where}: YAML indents with spaces, never tabs"
    if isinstance(exc, yaml.composer.ComposerError) and "another document" in problem:
        return f"holds more than one YAML document (the second starts{where}); give one"
    if isinstance(exc, yaml.constructor.ConstructorError):
        return (f"unsupported YAML tag{where} ({problem}); give plain values: numbers, strings, lists and "
                f"mappings")
    return f"YAML syntax error{where}: {problem}"


def apply_override(data: dict, assignment: str) -> dict:
    """data with one `section.key=value` applied (value read as YAML); a new dict."""
    if "=" not in assignment:
        raise ConfigError("--set", assignment, "expected KEY=VALUE, e.g. flexspline.rho_a=0.7")
    key, text = assignment.split("=", 1)
    key = key.strip()
    parts = key.split(".")
    if not key or any(not part for part in parts):
        raise ConfigError("--set", assignment, "the key must be dotted names, e.g. flexspline.rho_a")
    try:
        value = yaml.load(text, Loader=_Loader) if text.strip() else None  # noqa: S506
    except (yaml.YAMLError, ConfigError):
        raise ConfigError(key, text, "the value is not a valid YAML scalar") from None
    out = copy.deepcopy(data)
    node = out
    for i, part in enumerate(parts[:-1]):
        nxt = node.setdefault(part, {})
        if not isinstance(nxt, dict):
            raise ConfigError(".".join(parts[:i + 1]), nxt, "is a value, not a section")
        node = nxt
    node[parts[-1]] = value
    return out


def load_config(source: str | os.PathLike | dict | Config, overrides: list[str] | tuple[str, ...] = ()) -> Config:
    """A validated Config from a YAML path, a dict or a Config, with `KEY=VALUE` overrides applied."""
    if isinstance(source, Config):
        data = source.as_dict()
    elif isinstance(source, dict):
        data = copy.deepcopy(source)
    else:
        data = read_yaml(source)
    for item in overrides:
        data = apply_override(data, item)
    data = _resolve_given(data)
    try:
        cfg = Config.model_validate(data)
    except ValidationError as exc:
        raise to_config_error(exc, data) from None
    cross_checks(cfg)
    return cfg


def _resolve_given(data: dict) -> dict:
    """circular.given_from read into circular.given (its source kept in circular.given_source), and
    analysis.cs_profile given by default where circular.profile is given."""
    circ = data.get("circular")
    if not isinstance(circ, dict):
        return data
    analysis = data.get("analysis")
    if circ.get("profile") == "given" and (analysis is None or isinstance(analysis, dict) and "cs_profile" not in analysis):
        data = {**data, "analysis": {**(analysis or {}), "cs_profile": "given"}}
    src = circ.get("given_from")
    if src is None:
        return data
    where = "circular.given_from"
    if circ.get("profile") != "given":
        raise ConfigError(where, src, "belongs to circular.profile: given (set it, or leave given_from out)")
    if circ.get("given") is not None:
        raise ConfigError(where, src, "give either circular.given or circular.given_from, not both")
    if not isinstance(src, str) or not src:
        raise ConfigError(where, src, "must be the path of a summary.json (hdopt analyse)")
    path = Path(src)
    if path.is_dir():
        path = path / "summary.json"
    try:
        summary = json.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise ConfigError(where, src, f"'{path}' does not exist (give a summary.json that hdopt analyse wrote)") from None
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise ConfigError(where, src, f"'{path}' is not a readable summary.json ({exc})") from None
    fitted = summary.get("fitted_cs") if isinstance(summary, dict) else None
    if not isinstance(fitted, dict):
        why = (summary.get("fitted_cs_error") or {}).get("rule") if isinstance(summary, dict) else None
        raise ConfigError(where, src, f"'{path}' has no fitted CS" + (f" (that design's: {why})" if why else
                                                                       " (is it a summary.json of hdopt analyse?)"))
    try:
        given = {arc: {"radius": float(fitted[arc]["radius"]), "centre": [float(v) for v in fitted[arc]["centre"]]}
                 for arc in ("concave", "convex")}
    except (KeyError, TypeError, ValueError):
        raise ConfigError(where, src, f"'{path}': its fitted_cs lacks the concave and convex radius and centre") from None
    return {**data, "circular": {**{k: v for k, v in circ.items() if k != "given_from"}, "given": given,
                                 "given_source": str(src)}}

