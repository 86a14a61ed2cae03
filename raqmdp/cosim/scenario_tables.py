"""Reading scenario.toml's tables, every problem collected (raqmdp.cosim.scenario).

`Problems` gathers (field, message) pairs while the readers go through the file, so that
one load reports every missing or invalid field at once (`Problems.raise_any`); a reader
that finds a problem records it and returns a placeholder (None), and the readers that
depend on its value skip their own checks.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any, Mapping

from .scenario_files import ScenarioError


class Problems:
    """The problems of one scenario file, in the order they were found."""

    def __init__(self, path: str | Path):
        self.path = path
        self.items: list[tuple[str, str]] = []

    def add(self, field: str, message: str) -> None:
        self.items.append((field, message))

    def absorb(self, error: ScenarioError) -> None:
        """A ScenarioError raised by a file reader: its problems join this list (its
        own file named where it is not this one)."""
        for field, message in error.problems:
            if str(error.path) != str(self.path):
                field = f"{error.path}: {field}"
            self.add(field, message)

    def __bool__(self) -> bool:
        return bool(self.items)

    def raise_any(self) -> None:
        if self.items:
            field, message = self.items[0]
            raise ScenarioError(self.path, field, message, list(self.items))

    # ------------------------------------------------------------------ field readers

    def unknown(self, section: str, table: Mapping, allowed: set[str]) -> None:
        for key in table:
            if key not in allowed:
                where = f"{section}.{key}" if section else key
                self.add(where, f"unknown field; allowed: {sorted(allowed)}")

    def table(self, config: Mapping, name: str, required: bool = True) -> dict:
        """config[name] as a table; a missing one is {} (its fields then report missing)."""
        table = config.get(name)
        if table is None:
            return {}
        if not isinstance(table, dict):
            self.add(name, f"must be a table [{name}]")
            return {}
        return table

    def string(
        self, table: Mapping, section: str, key: str, default: str | None = None
    ) -> str | None:
        value = table.get(key, default)
        if value is None:
            self.add(f"{section}.{key}", "missing: a non-empty string")
            return None
        if not isinstance(value, str) or not value:
            self.add(f"{section}.{key}", f"{value!r}: must be a non-empty string")
            return None
        return value

    def number(
        self, table: Mapping, section: str, key: str, check, allowed: str, default: Any = None
    ) -> float | None:
        """table[key] as a float passing `check`; missing (no default) or invalid: a
        problem naming `allowed`."""
        raw = table.get(key, default)
        if raw is None:
            self.add(f"{section}.{key}", f"missing: must be {allowed}")
            return None
        value = as_float(raw)
        if value is None or math.isnan(value) or not check(value):
            self.add(f"{section}.{key}", f"{raw!r} is not allowed: must be {allowed}")
            return None
        return value

    def choice(
        self,
        table: Mapping,
        section: str,
        key: str,
        allowed: tuple[str, ...],
        default: str | None = None,
    ) -> str | None:
        value = table.get(key, default)
        if value is None:
            self.add(f"{section}.{key}", f"missing: one of {allowed}")
            return None
        if value not in allowed:
            self.add(f"{section}.{key}", f"{value!r} is not one of {allowed}")
            return None
        return value

    def lane_list(
        self, table: Mapping, section: str, key: str, lanes: int, default: Any = None
    ) -> tuple[int, ...] | None:
        raw = table.get(key, default)
        if (
            not isinstance(raw, list)
            or not all(
                isinstance(i, int) and not isinstance(i, bool) and 0 <= i < lanes for i in raw
            )
            or len(set(raw)) != len(raw)
        ):
            self.add(
                f"{section}.{key}",
                f"{raw!r}: must be a list of distinct road lane indices in 0 .. {lanes - 1}",
            )
            return None
        return tuple(raw)


def as_float(raw: Any) -> float | None:
    if isinstance(raw, bool):
        return None
    if isinstance(raw, (int, float)):
        return float(raw)
    if isinstance(raw, str) and raw.strip().lower() in ("inf", "+inf", "-inf"):
        return float(raw.strip().lower())
    return None


def finite_positive(v: float) -> bool:
    return math.isfinite(v) and v > 0


def finite_nonnegative(v: float) -> bool:
    return math.isfinite(v) and v >= 0
