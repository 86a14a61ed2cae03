"""Sweep grids: a TOML file whose cross product is a list of episode configs.

A grid file names a value or a list of values for each episode field, and the seeds:

    scenario = "stationary-object"
    planner = ["ra-qmdp", "mcts-p1"]
    sensor_range_m = [55, 75]
    alpha = 0.01              # a scalar is a fixed value
    seeds = 3                 # a count N means seeds 0..N-1; or an explicit list [0, 4, 9]
    timeout_s = 600           # optional per-episode timeout

A field left out of the grid is left out of the config: the episode applies the
planner's or scenario's default and reports the value it used. The expansion order is
fixed (fields in `FIELDS` order, the seed innermost), so the same grid always gives the
same list. The same seed across planners is deliberate: rows are seed-matched for
paired comparisons (each episode derives its randomness from SeedSequence(seed)).

Every value is checked before anything runs; a bad grid raises `GridError` naming the
file, the key and what is allowed.
"""

from __future__ import annotations

import hashlib
import itertools
import json
import math
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from raqmdp.planning.registry import REGISTRY, planner_spec  # the planner registry

# The fields are declared once, in runners/sweeps/fields.py; re-exported here for the sweep code.
from .fields import BY_NAME, COST_KEYS, FIELDS, NOT_IN_KEY, SUMO_OUTPUTS  # noqa: F401
from .plugins import plugin_problem
from .sumo_args import refusal

CONFIG_COLUMNS = tuple(FIELDS)
FIELD_RULES = {f.name: f.rule for f in BY_NAME.values() if f.rule is not None}
REQUIRED = ("scenario", "planner", "seed")
GRID_KEYS = tuple(k for k in FIELDS if k != "seed") + ("seeds", "timeout_s")
DEFAULT_TIMEOUT_S = 600.0
MAX_TIMEOUT_S = 7 * 24 * 3600.0  # a week: beyond it an alarm or deadline stops being sane [s]
MAX_EPISODES = 1_000_000  # grid size cap, checked before the cross product is expanded


class GridError(ValueError):
    """A grid file or episode config that cannot be run; the message says where and why."""


@dataclass(frozen=True)
class Grid:
    """A parsed grid: `axes` are (field, values) in expansion order, seed last.

    `configs()` is the cross product, one dict per episode, in a deterministic order.
    """

    path: str
    axes: tuple[tuple[str, tuple[Any, ...]], ...]
    timeout_s: float = DEFAULT_TIMEOUT_S

    def configs(self) -> list[dict[str, Any]]:
        names = [name for name, _ in self.axes]
        return [
            dict(zip(names, values))
            for values in itertools.product(*(vals for _, vals in self.axes))
        ]

    def __len__(self) -> int:
        return math.prod(len(vals) for _, vals in self.axes)


def normalize_value(key: str, value: Any, source: str = "<config>", name: str | None = None) -> Any:
    """Checked, canonical value of field `key` (called `name` in messages, default `key`):
    floats as float, integers as int."""
    kind, allowed = FIELDS[key]

    def bad(why: str) -> GridError:
        error = GridError(f"{source}: key '{name or key}': {why} {value!r}; allowed: {allowed}")
        error.why, error.allowed = why, allowed  # for callers that word it their way
        return error

    if isinstance(value, bool):
        raise bad("wrong type")
    if kind == "str":
        if not isinstance(value, str) or not value.strip():
            raise bad("wrong type" if not isinstance(value, str) else "empty value")
        return value
    if kind == "outputs":
        parts = [p.strip() for p in value.split(",")] if isinstance(value, str) else None
        if not parts or not all(p in SUMO_OUTPUTS for p in parts):
            raise bad("unknown output" if parts else "wrong type")
        return ",".join(p for p in SUMO_OUTPUTS if p in parts)  # canonical order
    if kind == "args":
        import shlex

        if not isinstance(value, str):
            raise bad("wrong type")
        try:
            words = shlex.split(value) if isinstance(value, str) else None
        except ValueError:
            words = None
        if not words or not words[0].startswith("-"):
            raise bad("not SUMO options")
        text = shlex.join(words)
        why = refusal(text)
        if why:
            raise bad(why + ":")
        return text
    if kind == "planner":
        if not isinstance(value, str):
            raise bad("wrong type")
        try:
            spec = planner_spec(value)
        except ValueError as exc:
            raise bad(f"unknown planner ({exc})") from None
        problem = None if value in REGISTRY else plugin_problem(spec.make)
        if problem:
            raise bad(f"not a planner plug-in ({value.partition(':')[2]} {problem}):")
        return value
    return _ruled_value(FIELD_RULES[key], value, bad)


def _ruled_value(rule, value: Any, bad) -> Any:
    """The canonical value of an "int", "float" or "choice" field by its declared rule
    (the dataclass's own: `runners.sweeps.fields`), or `bad(why)` raised."""
    if rule.kind == "choice":
        if not rule.allows(value):
            raise bad("unknown value" if isinstance(value, str) else "wrong type")
        return value
    if rule.kind == "int":
        if isinstance(value, float) and value.is_integer():
            value = int(value)
        if not isinstance(value, int):
            raise bad("wrong type")
        if not rule.allows(value):
            raise bad("out-of-range value")
        return value
    if not isinstance(value, (int, float)):
        raise bad("wrong type")
    number = float(value) + 0.0  # + 0.0 turns -0.0 into 0.0, so both hash alike
    if not rule.allows(number):
        raise bad("out-of-range value" if math.isfinite(number) else "non-finite value")
    return number


def validate_config(config: dict[str, Any], source: str = "<config>") -> dict[str, Any]:
    """A copy of `config` with checked, canonical values; `GridError` if it cannot run."""
    if not isinstance(config, dict):
        raise GridError(f"{source}: an episode config must be a dict, got {config!r}")
    unknown = sorted(set(config) - set(FIELDS))
    if unknown:
        raise GridError(f"{source}: unknown key '{unknown[0]}'; allowed keys: " + ", ".join(FIELDS))
    missing = [k for k in REQUIRED if k not in config]
    if missing:
        raise GridError(
            f"{source}: key '{missing[0]}' is required; allowed: " + FIELDS[missing[0]][1]
        )
    return {k: normalize_value(k, config[k], source) for k in FIELDS if k in config}


def check_timeout(value: Any, name: str = "timeout_s") -> float:
    """A per-episode timeout in seconds: a finite number in (0, MAX_TIMEOUT_S]."""
    if (
        isinstance(value, bool)
        or not isinstance(value, (int, float))
        or not math.isfinite(value)
        or not 0 < value <= MAX_TIMEOUT_S
    ):
        raise GridError(
            f"{name}: bad value {value!r}; allowed: a number of seconds > 0 "
            f"and <= {MAX_TIMEOUT_S:g}"
        )
    return float(value)


def episode_key(config: dict[str, Any], scenario_hash: str | None = None) -> str:
    """Short identity of an episode: sha256 of its canonical config (16 hex digits).

    Canonical means checked values (60 and 60.0 are the same), sorted keys, compact JSON.
    scenario_hash (`runners.sweeps.scenarios.identify`): the scenario's content stands for its
    name, so every spelling of one folder gives one key and an edited scenario a new one.
    """
    canonical = validate_config(config)
    for name in NOT_IN_KEY:
        canonical.pop(name, None)
    if scenario_hash is not None:
        canonical["scenario"] = "sha256:" + scenario_hash
    text = json.dumps(canonical, sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def _values(key: str, raw: Any, source: str, name: str | None = None) -> tuple[Any, ...]:
    """The checked, duplicate-free values of one grid key (a scalar is a one-value list)."""
    name = name or key
    items = raw if isinstance(raw, list) else [raw]
    if not items:
        raise GridError(
            f"{source}: key '{name}': empty list; allowed: a non-empty list, "
            f"each value {FIELDS[key][1]}"
        )
    values = tuple(normalize_value(key, item, source, name) for item in items)
    if len(set(values)) != len(values):
        dup = next(v for v in values if values.count(v) > 1)
        raise GridError(
            f"{source}: key '{name}': value {dup!r} appears twice; each grid point must be distinct"
        )
    return values


def _seeds(raw: Any, source: str) -> tuple[int, ...]:
    if isinstance(raw, int) and not isinstance(raw, bool):
        if raw > MAX_EPISODES:
            raise GridError(
                f"{source}: key 'seeds': {raw} seeds; allowed: a grid of at most "
                f"{MAX_EPISODES} episodes"
            )
        if raw < 1:
            raise GridError(
                f"{source}: key 'seeds': out-of-range value {raw!r}; allowed: "
                "a count N >= 1 (seeds 0..N-1) or a list of integers >= 0"
            )
        return tuple(range(raw))
    if not isinstance(raw, list):
        raise GridError(
            f"{source}: key 'seeds': wrong type {raw!r}; allowed: a count "
            "N >= 1 (seeds 0..N-1) or a list of integers >= 0"
        )
    return _values("seed", raw, source, name="seeds")


def parse_grid(data: dict[str, Any], source: str = "<grid>") -> Grid:
    """A `Grid` from the parsed TOML table `data`; `source` names it in messages."""
    unknown = [k for k in data if k not in GRID_KEYS]
    if unknown:
        raise GridError(
            f"{source}: unknown key '{unknown[0]}'; allowed keys: " + ", ".join(GRID_KEYS)
        )
    for key in ("scenario", "planner", "seeds"):
        if key not in data:
            allowed = FIELDS[key][1] if key in FIELDS else "a count N or a list of seeds"
            raise GridError(f"{source}: key '{key}' is required; allowed: {allowed}")
    axes = [
        (key, _values(key, data[key], source)) for key in FIELDS if key in data and key != "seed"
    ]
    axes.append(("seed", _seeds(data["seeds"], source)))
    size = math.prod(len(values) for _, values in axes)
    if size > MAX_EPISODES:
        raise GridError(
            f"{source}: the grid has {size} episodes; allowed: at most "
            f"{MAX_EPISODES} (split it into several grids)"
        )
    timeout = check_timeout(data.get("timeout_s", DEFAULT_TIMEOUT_S), f"{source}: key 'timeout_s'")
    return Grid(path=source, axes=tuple(axes), timeout_s=timeout)


def load_grid(path: str | Path) -> Grid:
    """Read and check a grid file; `GridError` (naming the file and key) if it is bad."""
    source = str(path)
    try:
        with open(path, "rb") as f:
            data = tomllib.load(f)
    except OSError as exc:
        raise GridError(f"{source}: cannot read grid file: {exc.strerror or exc}") from None
    except tomllib.TOMLDecodeError as exc:
        raise GridError(f"{source}: not valid TOML: {exc}") from None
    except UnicodeDecodeError as exc:
        raise GridError(
            f"{source}: not UTF-8 text (byte {exc.start}); allowed: a TOML grid file in UTF-8"
        ) from None
    return parse_grid(data, source)
