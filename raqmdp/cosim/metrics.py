"""Episode metrics from the per-step ground truth (definitions in docs/metrics.md).

- v_mean_mps: time-mean EV speed over the approach: stationary-object, over the last
  APPROACH_WINDOW_S = 10 s before the object is first detected (the speed the planner holds
  while it cannot see the object; from the start if it is seen earlier, the whole episode
  if never); highway-ramp, from the start until the merge instant. speed_std_mps is the
  standard deviation of the speed over the same window (oscillation).
- max_abs_jerk_mps3: max |a_k - a_{k-1}| / 0.5 s over the EV acceleration sampled at the
  2 Hz decision instants (the paper's magnitudes); max_abs_jerk_20hz_mps3 the same on
  every 0.05 s step.
- min_gap_m / min_time_headway_s: bumper gap between the EV and any vehicle sharing its
  lane (ahead or behind), and that gap over the follower's speed (follower faster than
  0.5 m/s).
- merge instant (highway-ramp): when the second of EV and merging vehicle passes the
  merge point; gap/headway/EV speed at that instant; the MV's speed when it passed it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..models import safe_distance
from ..world import WorldSnapshot

DECISION_PERIOD_S = 0.5
APPROACH_WINDOW_S = 10.0  # stationary-object: v_mean over this long before detection [s]


def _in_lane(position_m: float, lane_from_m: float) -> bool:
    return position_m >= lane_from_m


@dataclass
class EpisodeMetrics:
    step_s: float
    merge_x_m: float | None = None
    merging_id: str | None = None
    times: list = field(default_factory=list)
    speeds: list = field(default_factory=list)
    accels: list = field(default_factory=list)
    decision_accels: list = field(default_factory=list)
    min_gap_m: float = math.inf
    min_time_headway_s: float = math.inf
    first_detection_s: float | None = None
    first_detection_gap_m: float | None = None
    crashed: bool = False
    ev_merge_s: float | None = None
    mv_merge_s: float | None = None
    mv_speed_at_merge_mps: float | None = None
    gap_at_merge_m: float | None = None
    headway_at_merge_s: float | None = None
    ev_speed_at_merge_mps: float | None = None
    merge_instant_s: float | None = None
    final_gap_m: float | None = None

    def on_decision(self, accel_mps2: float) -> None:
        self.decision_accels.append(accel_mps2)

    def on_detection(self, time_s: float, gap_m: float) -> None:
        if self.first_detection_s is None:
            self.first_detection_s = time_s
            self.first_detection_gap_m = gap_m

    def on_step(self, world: WorldSnapshot, applied_accel_mps2: float) -> float:
        """Record one step's truth; returns the true gap to the nearest vehicle ahead."""
        ego = world.ego
        self.times.append(world.time_s)
        self.speeds.append(ego.speed_mps)
        self.accels.append(applied_accel_mps2)
        gap_ahead = math.inf
        for other in world.others:
            if not _in_lane(other.position_m, other.lane_from_m):
                continue
            d = other.position_m - ego.position_m
            if d > 0:
                gap, follower_speed = d - other.length_m, ego.speed_mps
                gap_ahead = min(gap_ahead, gap)
            else:
                gap, follower_speed = -d - ego.length_m, other.speed_mps
            if gap <= 0:
                self.crashed = True
            self.min_gap_m = min(self.min_gap_m, gap)
            if follower_speed > 0.5:
                self.min_time_headway_s = min(self.min_time_headway_s,
                                              max(gap, 0.0) / follower_speed)
        if self.merge_x_m is not None and self.merging_id is not None:
            self._merge(world)
        self.final_gap_m = gap_ahead if math.isfinite(gap_ahead) else None
        return gap_ahead

    def _merge(self, world: WorldSnapshot) -> None:
        mv = world.other(self.merging_id)
        ego = world.ego
        if self.ev_merge_s is None and ego.position_m >= self.merge_x_m:
            self.ev_merge_s = world.time_s
        if mv is not None and self.mv_merge_s is None and mv.position_m >= self.merge_x_m:
            self.mv_merge_s = world.time_s
            self.mv_speed_at_merge_mps = mv.speed_mps
        if self.merge_instant_s is None and self.ev_merge_s is not None \
                and self.mv_merge_s is not None and mv is not None:
            self.merge_instant_s = world.time_s
            d = mv.position_m - ego.position_m
            if d > 0:
                gap, follower = d - mv.length_m, ego.speed_mps
            else:
                gap, follower = -d - ego.length_m, mv.speed_mps
            self.gap_at_merge_m = gap
            self.headway_at_merge_s = gap / follower if follower > 0 else math.inf
            self.ev_speed_at_merge_mps = ego.speed_mps

    @property
    def merged(self) -> bool:
        return self.merge_instant_s is not None

    def summary(self) -> dict:
        t = np.asarray(self.times)
        v = np.asarray(self.speeds)
        if self.merge_x_m is None:
            end = self.first_detection_s
            mask = (t <= end) & (t >= end - APPROACH_WINDOW_S) if end is not None \
                else np.ones_like(t, dtype=bool)
        else:
            end = self.merge_instant_s
            mask = t <= end if end is not None else np.ones_like(t, dtype=bool)
        v_mean = float(v[mask].mean()) if mask.any() else float("nan")
        v_std = float(v[mask].std()) if mask.any() else float("nan")
        a = np.asarray(self.accels)
        jerk20 = float(np.max(np.abs(np.diff(a))) / self.step_s) if a.size > 1 else 0.0
        ad = np.asarray(self.decision_accels)
        jerk2 = float(np.max(np.abs(np.diff(ad))) / DECISION_PERIOD_S) if ad.size > 1 else 0.0

        def finite(x):
            return None if x is None or not math.isfinite(x) else float(x)

        out = {
            "crashed": bool(self.crashed),
            "v_mean_mps": v_mean,
            "speed_std_mps": v_std,
            "s_star_v_mean_m": float(safe_distance(v_mean, 0.0)) if math.isfinite(v_mean) else None,
            "max_abs_jerk_mps3": jerk2,
            "max_abs_jerk_20hz_mps3": jerk20,
            "min_gap_m": finite(self.min_gap_m),
            "min_time_headway_s": finite(self.min_time_headway_s),
            "sim_time_s": float(t[-1] - t[0]) if t.size else 0.0,
        }
        if self.merge_x_m is None:
            out["first_detection_gap_m"] = finite(self.first_detection_gap_m)
            out["speed_at_detection_mps"] = (
                float(v[t <= self.first_detection_s][-1])
                if self.first_detection_s is not None and (t <= self.first_detection_s).any()
                else None)
            out["final_gap_m"] = finite(self.final_gap_m)
            out["final_speed_mps"] = float(v[-1]) if v.size else None
        else:
            out.update({
                "gap_at_merge_m": finite(self.gap_at_merge_m),
                "headway_at_merge_s": finite(self.headway_at_merge_s),
                "ev_speed_at_merge_mps": finite(self.ev_speed_at_merge_mps),
                "mv_speed_at_merge_mps": finite(self.mv_speed_at_merge_mps),
            })
        return out
