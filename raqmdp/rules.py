"""The rules of a parameter field, declared once, beside the value they constrain.

A frozen dataclass declares a field as `ruled(default, Rule(...))`: its kind, bounds,
allowed values, unit and help sit in the field's metadata, its `__post_init__` checks
every ruled field (`check_fields`), and whoever else checks or describes the field (the
scenario file's reader, the grid, the command line's flags and help) reads the same rule
(`rule_of`, `default_of`) instead of typing the bounds again. Imports nothing of the
project, so every layer can use it.
"""

from __future__ import annotations

import math
from dataclasses import MISSING, dataclass, field, fields
from typing import Any, TypeVar

RULE = "rule"  # the metadata key of a field's Rule
KINDS = ("int", "float", "choice", "bool")
T = TypeVar("T")


class _NoUnset:
    """Rule.unset's default: the field has no "not given" value."""

    def __repr__(self) -> str:
        return "NO_UNSET"


NO_UNSET = _NoUnset()


@dataclass(frozen=True)
class Rule:
    """What one field allows. kind: "int", "float", "choice" or "bool".

    low / high: bounds (None: unbounded on that side), included unless low_open /
    high_open. A float is finite unless `inf` (+inf allowed: a sensor's unlimited range)
    or `neg_inf` (-inf allowed). `unset`: a default that means "not given" (None, ""):
    the dataclass accepts it, it is not a value one gives (`allows` refuses it).
    """

    kind: str
    low: float | None = None
    high: float | None = None
    low_open: bool = False
    high_open: bool = False
    choices: tuple[str, ...] = ()
    inf: bool = False
    neg_inf: bool = False
    unset: Any = NO_UNSET
    unit: str = ""
    help: str = ""

    def __post_init__(self) -> None:
        if self.kind not in KINDS:
            raise ValueError(f"Rule.kind = {self.kind!r}: must be one of {', '.join(KINDS)}")

    def allows(self, value: Any) -> bool:
        """Whether `value` is one this field takes (a given value: `unset` is not)."""
        if self.kind == "bool":
            return isinstance(value, bool)
        if self.kind == "choice":
            return isinstance(value, str) and value in self.choices
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            return False
        if self.kind == "int" and not isinstance(value, int):
            return False
        if math.isnan(value):
            return False
        if math.isinf(value):
            return self.inf if value > 0 else self.neg_inf
        return self.in_bounds(value)

    def in_bounds(self, value: float) -> bool:
        if self.low is not None and not (value > self.low if self.low_open else value >= self.low):
            return False
        high = self.high
        return high is None or (value < high if self.high_open else value <= high)

    def is_unset(self, value: Any) -> bool:
        return (
            self.unset is not NO_UNSET and type(value) is type(self.unset) and value == self.unset
        )

    @property
    def allowed(self) -> str:
        """What is allowed, in words: "an integer in [1, 64]", "one of max, mean"."""
        if self.kind == "bool":
            return "true or false"
        if self.kind == "choice":
            return "one of " + ", ".join(self.choices)
        noun = "an integer" if self.kind == "int" else "a number"
        bounds = self._bounds()
        if self.kind == "float" and (self.low is None or self.high is None):
            noun = "a finite number"  # "a number in [a, b]" says finite already
        text = f"{noun} {bounds}".rstrip()
        extras = [word for word, on in (("inf", self.inf), ("-inf", self.neg_inf)) if on]
        return text + "".join(f", or {word}" for word in extras)

    def _bounds(self) -> str:
        low, high = self._shown(self.low), self._shown(self.high)
        if self.low is not None and self.high is not None:
            left, right = "(" if self.low_open else "[", ")" if self.high_open else "]"
            return f"in {left}{low}, {high}{right}"
        if self.low is not None:
            return f"{'>' if self.low_open else '>='} {low}"
        if self.high is not None:
            return f"{'<' if self.high_open else '<='} {high}"
        return ""

    def _shown(self, bound: float | None) -> str:
        if bound is None:
            return ""
        return str(int(bound)) if self.kind == "int" else f"{bound:g}"

    def check(self, owner: str, name: str, value: Any) -> None:
        """ValueError `Owner.name = value: must be <allowed>` unless allowed (or unset)."""
        if not (self.is_unset(value) or self.allows(value)):
            raise ValueError(f"{owner}.{name} = {value!r}: must be {self.allowed}")


def ruled(default: T, rule: Rule) -> T:
    """A dataclass field with this default and rule."""
    return field(default=default, metadata={RULE: rule})


def required(rule: Rule) -> Any:
    """A dataclass field without a default, with this rule."""
    return field(metadata={RULE: rule})


def rules_of(cls: Any) -> dict[str, Rule]:
    """Every ruled field of a dataclass (or an instance): name -> Rule, in field order."""
    return {f.name: f.metadata[RULE] for f in fields(cls) if RULE in f.metadata}


def rule_of(cls: Any, name: str) -> Rule:
    rules = rules_of(cls)
    if name not in rules:
        raise KeyError(f"{getattr(cls, '__name__', cls)}.{name} has no rule")
    return rules[name]


def default_of(cls: Any, name: str) -> Any:
    """The field's default (MISSING if it has none)."""
    found = next(f for f in fields(cls) if f.name == name)
    if found.default_factory is not MISSING:
        return found.default_factory()
    return found.default


def check_fields(obj: Any) -> None:
    """Check every ruled field of a dataclass instance against its rule (ValueError)."""
    owner = type(obj).__name__
    for name, rule in rules_of(obj).items():
        rule.check(owner, name, getattr(obj, name))
