"""Scenario kinds, declared: roles, end rules and the metric window (docs/scenarios.md).

A scenario says in its scenario.toml which vehicles play which role (`[[objects]] role`),
when an episode ends (`[episode] end`, a list of END_RULES; a collision and the time limit
end every episode, checked first by the episode loop) and over which window `v_mean_mps`
is taken (`[episode] metric_window`, one of WINDOWS). `Kind` holds these declarations and
the hooks the episode loop (raqmdp.cosim.episode) and the metrics (raqmdp.cosim.metrics)
call; nothing checks a kind's name. The three kinds of the paper's experiments are
presets (`KINDS`, `[scenario] kind = ...`): a scenario naming one gets its rules unless it
declares its own; a scenario naming none is "custom" and declares what it needs.

End rules:
- `stopped-behind-object`: the EV has stood still (< 0.05 m/s) for 1 s with every
  stationary object detected;
- `passed-object`: the EV's rear bumper is `PASSED_OBJECT_M` beyond the front of every
  stationary object (on a road with lanes to pass it);
- `after-merge`: `episode.end_after_merge_s` after the merge instant (both the EV and the
  merging vehicle passed the merge point);
- `ego-reaches`: the EV's front reaches road coordinate `episode.end_s_m`.
Windows: `before-detection` (the APPROACH_WINDOW_S before a stationary object is first
detected), `until-merge` (from the start to the merge instant), `whole-episode`.
The metric columns follow the roles: a stationary object adds first_detection_gap_m,
speed_at_detection_mps, final_gap_m, final_speed_mps; a merging vehicle the merge columns.

Nothing here imports libsumo, the scenario loader or the metrics class: the hooks read
the snapshot (raqmdp.world) and the metrics object's attributes.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Callable, Mapping

import numpy as np

STOPPED_MPS = 0.05  # the EV counts as standing still below this speed [m/s]
STOPPED_HOLD_S = 1.0  # ... for this long, with the object detected, to end the episode [s]
PASSED_OBJECT_M = 50.0  # EV rear this far beyond a stationary object's front: passed [m]
APPROACH_WINDOW_S = 10.0  # before-detection: v_mean over this long before detection [s]

STATIONARY, MERGING = "stationary-object", "merging-vehicle"
ROLES = (STATIONARY, MERGING)
# rule -> (the role it needs, or None; the [episode] field it needs, or None)
END_RULES: dict[str, tuple[str | None, str | None]] = {
    "stopped-behind-object": (STATIONARY, None),
    "passed-object": (STATIONARY, None),
    "after-merge": (MERGING, "end_after_merge_s"),
    "ego-reaches": (None, "end_s_m"),
}
WINDOWS: dict[str, str | None] = {  # window -> the role it needs
    "before-detection": STATIONARY,
    "until-merge": MERGING,
    "whole-episode": None,
}
CUSTOM = "custom"  # the kind of a scenario that names no preset


class EndCondition:
    """The per-episode state of the end rules; `check` returns the reason or None."""

    def __init__(self, rules: tuple[str, ...], scenario):
        self.rules = rules
        self.stationary = tuple(o.id for o in scenario.objects if o.role == STATIONARY)
        self.after_merge_s = scenario.episode.end_after_merge_s
        self.end_s_m = scenario.episode.end_s_m
        self.stopped_since: float | None = None
        # each rule's method, looked up once (check runs every step)
        self._checks = tuple(getattr(self, "_" + rule.replace("-", "_")) for rule in rules)

    def check(self, world, metrics, detected: Callable[[str], bool]) -> str | None:
        for rule_check in self._checks:
            reason = rule_check(world, metrics, detected)
            if reason is not None:
                return reason
        return None

    def _stopped_behind_object(self, world, metrics, detected) -> str | None:
        if not self.stationary or not all(detected(i) for i in self.stationary):
            return None
        if world.ego.speed_mps >= STOPPED_MPS:
            self.stopped_since = None
            return None
        if self.stopped_since is None:
            self.stopped_since = world.time_s
        if world.time_s - self.stopped_since >= STOPPED_HOLD_S:
            return "stopped behind the object"
        return None

    def _passed_object(self, world, metrics, detected) -> str | None:
        if not self.stationary:
            return None
        ego = world.ego
        fronts = [world.other(i) for i in self.stationary]
        if all(o is not None for o in fronts) and all(
            ego.position_m - ego.length_m >= o.position_m + PASSED_OBJECT_M for o in fronts
        ):
            return "passed the object"
        return None

    def _after_merge(self, world, metrics, detected) -> str | None:
        if metrics.merged:
            last = max(metrics.ev_merge_s, metrics.mv_merge_s)
            if world.time_s - last >= self.after_merge_s:
                return "after the merge"
        return None

    def _ego_reaches(self, world, metrics, detected) -> str | None:
        if world.ego.position_m >= self.end_s_m:
            return "reached the end of the stretch"
        return None


def _finite(x) -> float | None:
    return None if x is None or not math.isfinite(x) else float(x)


@dataclass(frozen=True)
class Kind:
    """name: the preset's name (or "custom"); roles: the `[[objects]] role`s allowed;
    end: the end rules (END_RULES) in the order they are checked; window: the metric
    window (WINDOWS); description: one line for `docs/scenarios.md` and listings."""

    name: str
    roles: tuple[str, ...]
    end: tuple[str, ...] = ()
    window: str = "whole-episode"
    description: str = ""

    def __post_init__(self) -> None:
        for rule in self.end:
            if rule not in END_RULES:
                raise ValueError(f"end rule {rule!r}: must be one of {tuple(END_RULES)}")
        if self.window not in WINDOWS:
            raise ValueError(f"metric window {self.window!r}: must be one of {tuple(WINDOWS)}")

    @property
    def needs_merge(self) -> bool:
        return MERGING in self.roles

    def episode_fields(self) -> dict[str, bool]:
        """[episode] fields beyond max_time_s that the end rules need (name -> True)."""
        return {name: True for r in self.end if (name := END_RULES[r][1]) is not None}

    def end_condition(self, scenario) -> EndCondition:
        return EndCondition(self.end, scenario)

    def on_step(self, metrics, world) -> None:
        """Role-specific bookkeeping of one step's truth (after the common metrics)."""
        if (
            MERGING in self.roles
            and metrics.merge_x_m is not None
            and metrics.merging_id is not None
        ):
            metrics.track_merge(world)

    def approach_mask(self, metrics, t: np.ndarray) -> np.ndarray:
        """The steps over which v_mean_mps and speed_std_mps are taken."""
        if self.window == "before-detection":
            end = metrics.first_detection_s
            if end is None:
                return np.ones_like(t, dtype=bool)
            return (t <= end) & (t >= end - APPROACH_WINDOW_S)
        if self.window == "until-merge":
            end = metrics.merge_instant_s
            return t <= end if end is not None else np.ones_like(t, dtype=bool)
        return np.ones_like(t, dtype=bool)

    def columns(self, metrics, t: np.ndarray, v: np.ndarray) -> dict[str, Any]:
        """The metric columns of the kind's roles."""
        out: dict[str, Any] = {}
        if STATIONARY in self.roles:
            first = metrics.first_detection_s
            out.update(
                {
                    "first_detection_gap_m": _finite(metrics.first_detection_gap_m),
                    "speed_at_detection_mps": (
                        float(v[t <= first][-1])
                        if first is not None and (t <= first).any()
                        else None
                    ),
                    "final_gap_m": _finite(metrics.final_gap_m),
                    "final_speed_mps": float(v[-1]) if v.size else None,
                }
            )
        if MERGING in self.roles:
            out.update(
                {
                    "gap_at_merge_m": _finite(metrics.gap_at_merge_m),
                    "headway_at_merge_s": _finite(metrics.headway_at_merge_s),
                    "ev_speed_at_merge_mps": _finite(metrics.ev_speed_at_merge_mps),
                    "mv_speed_at_merge_mps": _finite(metrics.mv_speed_at_merge_mps),
                }
            )
        return out

    def config_columns(
        self, sensor: Mapping[str, float], phantom: str, tree: bool
    ) -> dict[str, Any]:
        """The sensor and belief columns that describe the episodes: with a merging
        vehicle its speed noise (experiment 2's knob), else the detection curve's width
        and the phantom's placement (experiment 1's)."""
        if MERGING in self.roles:
            return {
                "detection_width_m": None,
                "speed_noise_mps": sensor["speed_bias_std_mps"],
                "phantom": None,
            }
        return {
            "detection_width_m": sensor["detection_width_m"],
            "speed_noise_mps": None,
            "phantom": phantom if tree else None,
        }


KINDS: dict[str, Kind] = {}


def register(kind: Kind) -> Kind:
    if kind.name in KINDS or kind.name == CUSTOM:
        raise ValueError(f"scenario kind {kind.name!r} is registered already")
    KINDS[kind.name] = kind
    return kind


register(
    Kind(
        "stationary-object",
        (STATIONARY,),
        ("stopped-behind-object", "passed-object"),
        "before-detection",
        "a stopped vehicle in the EV's lane beyond sensor range (experiment 1)",
    )
)
register(
    Kind(
        "highway-ramp",
        (MERGING,),
        ("after-merge",),
        "until-merge",
        "a vehicle merging from an on-ramp into the EV's lane (experiment 2)",
    )
)
register(
    Kind(
        "highway",
        (),
        ("ego-reaches",),
        "whole-episode",
        "a stretch of multi-lane highway with traffic, driven to its end",
    )
)


def scenario_kind(name: str) -> Kind:
    """The registered preset; ValueError naming the allowed ones."""
    try:
        return KINDS[name]
    except (KeyError, TypeError):
        raise ValueError(f"scenario kind {name!r} is not one of {tuple(KINDS)}") from None
