"""Named cost profiles: the cost weights and the UCT constant, from one TOML file.

`raqmdp/data/cost_profiles.toml` holds one table per profile with every field of
`CostWeights` and `uct_c` (C is in cost units, so it scales with the weights). The
default profile is `DEFAULT_PROFILE`; docs/cost.md says why each profile's values are
what they are. Loading validates every value (CostWeights and PlannerConfig do).
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass, fields
from functools import lru_cache
from importlib import resources

from ..params import CostWeights

DEFAULT_PROFILE = "calibrated"
WEIGHT_KEYS = tuple(f.name for f in fields(CostWeights))


@dataclass(frozen=True)
class CostProfile:
    name: str
    weights: CostWeights
    uct_c: float
    description: str = ""


def _profile(name: str, table: dict, source: str) -> CostProfile:
    allowed = set(WEIGHT_KEYS) | {"uct_c", "description"}
    unknown = sorted(set(table) - allowed)
    if unknown:
        raise ValueError(
            f"{source}: profile [{name}]: unknown key '{unknown[0]}'; allowed: "
            + ", ".join(sorted(allowed))
        )
    missing = [k for k in WEIGHT_KEYS + ("uct_c",) if k not in table]
    if missing:
        raise ValueError(f"{source}: profile [{name}]: key '{missing[0]}' is required")
    for key in WEIGHT_KEYS + ("uct_c",):
        value = table[key]
        if (
            isinstance(value, bool)
            or not isinstance(value, (int, float))
            or not math.isfinite(value)
            or value < 0
        ):
            raise ValueError(
                f"{source}: profile [{name}]: key '{key}' = {value!r}; allowed: "
                "a finite number >= 0"
            )
    weights = CostWeights(**{k: float(table[k]) for k in WEIGHT_KEYS})
    return CostProfile(name, weights, float(table["uct_c"]), str(table.get("description", "")))


@lru_cache(maxsize=1)
def load_profiles() -> dict[str, CostProfile]:
    """Every profile of the package's cost_profiles.toml, by name."""
    source = resources.files("raqmdp") / "data" / "cost_profiles.toml"
    data = tomllib.loads(source.read_text(encoding="utf-8"))
    return {name: _profile(name, table, "cost_profiles.toml") for name, table in data.items()}


def cost_profile(name: str = DEFAULT_PROFILE) -> CostProfile:
    """The named profile; ValueError naming the allowed names otherwise."""
    profiles = load_profiles()
    if name not in profiles:
        raise ValueError(f"cost_profile = {name!r}: must be one of {', '.join(profiles)}")
    return profiles[name]


def profile_names() -> tuple[str, ...]:
    return tuple(load_profiles())
