"""Errors hdopt raises on purpose: each one names what is wrong and the rule it breaks."""
from __future__ import annotations


class HdoptError(Exception):
    """Base of hdopt's own errors (the CLI turns them into one readable line, never a traceback)."""


class ConfigError(HdoptError):
    """A configuration value breaks a rule: carries the dotted key, the value and the rule."""

    def __init__(self, key: str, value: object, rule: str):
        self.key, self.value, self.rule = key, value, rule
        shown = repr(value)
        if isinstance(value, str) and len(shown) > 120:     # a path: its end tells which one
            shown = shown[:40] + "..." + shown[-77:]
        elif not isinstance(value, str) and len(shown) > 60:
            shown = shown[:57] + "..."
        where = f"key '{key}' = {shown}: " if key else ""
        super().__init__(f"{where}{rule}")


class InvalidDesign(HdoptError):
    """A design for which the model (MODEL.md §3, §6) does not exist; `rule` is a short stable name."""

    def __init__(self, rule: str, detail: str):
        self.rule, self.detail = rule, detail
        super().__init__(f"invalid design ({rule}): {detail}")
