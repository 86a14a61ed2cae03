"""Scenario kinds: one registered object per kind of experiment (docs/scenarios.md).

A kind says which object roles a scenario of it may declare, whether it needs a [merge]
table and which [episode] fields, when an episode of it ends (besides a collision and the
time limit, which every kind has, checked first by the episode loop), over which window
`v_mean_mps` is taken and which kind-specific metric columns it adds. The episode loop
(raqmdp.cosim.episode) and the metrics (raqmdp.cosim.metrics) call these hooks instead of
checking the kind's name.

- `stationary-object` (experiment 1): ends when the EV has stood still (< 0.05 m/s) for
  1 s with every stationary object detected ("stopped behind the object"), or, on a road
  with lanes to pass it, when the EV's rear bumper is `PASSED_OBJECT_M` beyond the front
  of every stationary object ("passed the object").
- `highway-ramp` (experiment 2): ends `episode.end_after_merge_s` after the merge instant
  (both the EV and the merging vehicle passed `merge.x_m`; "after the merge").
- `highway` (a stretch of road with traffic): ends when the EV's front reaches
  `episode.end_x_m` ("reached the end of the stretch").

Nothing here imports libsumo, the scenario loader or the metrics class: the hooks read
the snapshot (raqmdp.world) and the metrics object's attributes.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Callable, Mapping

import numpy as np

STOPPED_MPS = 0.05  # the EV counts as standing still below this speed [m/s]
STOPPED_HOLD_S = 1.0  # ... for this long, with the object detected, to end the episode [s]
PASSED_OBJECT_M = 50.0  # EV rear this far beyond a stationary object's front: passed [m]
APPROACH_WINDOW_S = 10.0  # stationary-object: v_mean over this long before detection [s]


class EndCondition:
    """The per-episode state of a kind's end rule; `check` returns the reason or None."""

    def check(self, world, metrics, detected: Callable[[str], bool]) -> str | None:
        return None


@dataclass(frozen=True)
class Kind:
    """name: `scenario.kind`; roles: the `[[objects]] role`s allowed; needs_merge: the
    kind has (and needs) a [merge] table; episode_fields: [episode] fields beyond
    max_time_s, name -> required."""

    name: str
    roles: tuple[str, ...]
    needs_merge: bool = False
    episode_fields: Mapping[str, bool] = field(default_factory=dict)
    description: str = ""

    def end_condition(self, scenario) -> EndCondition:
        return EndCondition()

    def on_step(self, metrics, world) -> None:
        """Kind-specific bookkeeping of one step's truth (after the common metrics)."""

    def approach_mask(self, metrics, t: np.ndarray) -> np.ndarray:
        """The steps over which v_mean_mps and speed_std_mps are taken."""
        return np.ones_like(t, dtype=bool)

    def columns(self, metrics, t: np.ndarray, v: np.ndarray) -> dict[str, Any]:
        """The kind's own metric columns."""
        return {}

    def config_columns(self, sensor: Mapping[str, float], phantom: str, tree: bool
                       ) -> dict[str, Any]:
        """The sensor and belief columns that describe this kind's episodes: the
        merging vehicle's speed noise (the default: experiment 2's knob)."""
        return {"detection_width_m": None, "speed_noise_mps": sensor["speed_bias_std_mps"],
                "phantom": None}


def _finite(x) -> float | None:
    return None if x is None or not math.isfinite(x) else float(x)


# ---------------------------------------------------------------------------- experiment 1

class _StationaryEnd(EndCondition):
    def __init__(self, objects: tuple[str, ...]):
        self.objects = objects
        self.stopped_since: float | None = None

    def check(self, world, metrics, detected) -> str | None:
        if not self.objects:
            return None
        ego = world.ego
        if all(detected(i) for i in self.objects):
            if ego.speed_mps < STOPPED_MPS:
                if self.stopped_since is None:
                    self.stopped_since = world.time_s
                if world.time_s - self.stopped_since >= STOPPED_HOLD_S:
                    return "stopped behind the object"
            else:
                self.stopped_since = None
        fronts = [world.other(i) for i in self.objects]
        if all(o is not None for o in fronts) and all(
                ego.position_m - ego.length_m >= o.position_m + PASSED_OBJECT_M
                for o in fronts):
            return "passed the object"
        return None


@dataclass(frozen=True)
class StationaryObjectKind(Kind):
    def end_condition(self, scenario) -> EndCondition:
        return _StationaryEnd(tuple(o.id for o in scenario.objects
                                    if o.role == "stationary-object"))

    def approach_mask(self, metrics, t):
        end = metrics.first_detection_s
        if end is None:
            return np.ones_like(t, dtype=bool)
        return (t <= end) & (t >= end - APPROACH_WINDOW_S)

    def columns(self, metrics, t, v):
        first = metrics.first_detection_s
        return {
            "first_detection_gap_m": _finite(metrics.first_detection_gap_m),
            "speed_at_detection_mps": (float(v[t <= first][-1])
                                       if first is not None and (t <= first).any() else None),
            "final_gap_m": _finite(metrics.final_gap_m),
            "final_speed_mps": float(v[-1]) if v.size else None,
        }

    def config_columns(self, sensor, phantom, tree):
        """Experiment 1's knobs: the detection curve's width and the phantom's placement."""
        return {"detection_width_m": sensor["detection_width_m"], "speed_noise_mps": None,
                "phantom": phantom if tree else None}


# ---------------------------------------------------------------------------- experiment 2

class _MergeEnd(EndCondition):
    def __init__(self, after_s: float):
        self.after_s = after_s

    def check(self, world, metrics, detected) -> str | None:
        if metrics.merged:
            last = max(metrics.ev_merge_s, metrics.mv_merge_s)
            if world.time_s - last >= self.after_s:
                return "after the merge"
        return None


@dataclass(frozen=True)
class HighwayRampKind(Kind):
    def end_condition(self, scenario) -> EndCondition:
        return _MergeEnd(scenario.episode.end_after_merge_s)

    def on_step(self, metrics, world) -> None:
        if metrics.merge_x_m is not None and metrics.merging_id is not None:
            metrics.track_merge(world)

    def approach_mask(self, metrics, t):
        end = metrics.merge_instant_s
        return t <= end if end is not None else np.ones_like(t, dtype=bool)

    def columns(self, metrics, t, v):
        return {
            "gap_at_merge_m": _finite(metrics.gap_at_merge_m),
            "headway_at_merge_s": _finite(metrics.headway_at_merge_s),
            "ev_speed_at_merge_mps": _finite(metrics.ev_speed_at_merge_mps),
            "mv_speed_at_merge_mps": _finite(metrics.mv_speed_at_merge_mps),
        }


# ---------------------------------------------------------------------------- stretch

class _StretchEnd(EndCondition):
    def __init__(self, end_x_m: float):
        self.end_x_m = end_x_m

    def check(self, world, metrics, detected) -> str | None:
        if world.ego.position_m >= self.end_x_m:
            return "reached the end of the stretch"
        return None


@dataclass(frozen=True)
class HighwayKind(Kind):
    def end_condition(self, scenario) -> EndCondition:
        return _StretchEnd(scenario.episode.end_x_m)

    def config_columns(self, sensor, phantom, tree):
        """Traffic under the range-limited sensor: the phantom applies to every lane."""
        return {"detection_width_m": sensor["detection_width_m"], "speed_noise_mps": None,
                "phantom": phantom if tree else None}


KINDS: dict[str, Kind] = {}


def register(kind: Kind) -> Kind:
    if kind.name in KINDS:
        raise ValueError(f"scenario kind {kind.name!r} is registered already")
    KINDS[kind.name] = kind
    return kind


register(StationaryObjectKind(
    "stationary-object", ("stationary-object",),
    description="a stopped vehicle in the EV's lane beyond sensor range (experiment 1)"))
register(HighwayRampKind(
    "highway-ramp", ("merging-vehicle",), needs_merge=True,
    episode_fields={"end_after_merge_s": True},
    description="a vehicle merging from an on-ramp into the EV's lane (experiment 2)"))
register(HighwayKind(
    "highway", (), episode_fields={"end_x_m": True},
    description="a stretch of multi-lane highway with traffic, driven to its end"))


def scenario_kind(name: str) -> Kind:
    """The registered kind; ValueError naming the allowed ones."""
    try:
        return KINDS[name]
    except (KeyError, TypeError):
        raise ValueError(f"scenario kind {name!r} is not one of {tuple(KINDS)}") from None
