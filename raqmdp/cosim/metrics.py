"""Episode metrics from the per-step ground truth (definitions in docs/metrics.md).

- v_mean_mps: time-mean EV speed over the approach, the window the scenario's kind gives
  (raqmdp.cosim.kinds): stationary-object, the last APPROACH_WINDOW_S = 10 s before the
  object is first detected (the speed the planner holds while it cannot see the object;
  from the start if it is seen earlier, the whole episode if never); highway-ramp, from
  the start until the merge instant; highway, the whole episode. speed_std_mps is the
  standard deviation of the speed over the same window (oscillation).
  v_mean_stretch_mps: the mean over the whole episode, every kind.
- max_abs_jerk_mps3: max |a_k - a_{k-1}| / 0.5 s over the EV acceleration sampled at the
  2 Hz decision instants (the paper's magnitudes); max_abs_jerk_20hz_mps3 the same on
  every 0.05 s step.
- min_gap_m / min_time_headway_s: bumper gap between the EV and any vehicle in the EV's
  current main-road lane (`road_lane`, a ramp vehicle from `road_from_m` on), ahead or
  behind, and that gap over the follower's speed (follower faster than 0.5 m/s).
  min_ttc_lane_s: over the same pairs, gap / closing speed while they close.
- lanes: lane_changes (the EV's road_lane changed between two steps), unsafe_lane_changes
  (at that step the gap to the new lane's leader or follower is below the RSS s*, or
  their TTC is below UNSAFE_TTC_S), aborted_lane_changes (commanded through
  `on_lane_change_command` and not completed within its duration + 1 s), time_laneN_s,
  max_follower_brake_mps2 (the hardest braking of the new follower within 3 s of any
  lane change; empty without a lane change).
- merge instant (highway-ramp): when the second of EV and merging vehicle passes the
  merge point; gap/headway/EV speed at that instant (gap and headway only if the EV is
  then on the MV's lane); the MV's speed when it passed it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..tree.models import safe_distance
from ..world import VehicleTruth, WorldSnapshot
from .kinds import APPROACH_WINDOW_S, KINDS, Kind  # noqa: F401 (APPROACH_WINDOW_S: API)

DECISION_PERIOD_S = 0.5
UNSAFE_TTC_S = 2.0  # a completed lane change with a TTC below this is unsafe [s]
LANE_CHANGE_S = 3.0  # duration of a commanded lane change unless the command says [s]
ABORT_MARGIN_S = 1.0  # not completed within duration + this: aborted [s]
LANE_COLUMNS = 3  # time_lane0_s .. time_lane2_s
FOLLOWER_WATCH_S = 3.0  # after a lane change, the new follower's braking is watched this long [s]


def shares_lane(ego: VehicleTruth, other: VehicleTruth) -> bool:
    """Whether `other` is in the EV's current main-road lane now (a ramp vehicle from its
    merge point on)."""
    return other.road_lane == ego.road_lane and other.position_m >= other.road_from_m


def _pair(ego: VehicleTruth, other: VehicleTruth) -> tuple[float, float, float, float]:
    """(bumper gap, follower speed, leader speed, closing speed) of EV and other."""
    d = other.position_m - ego.position_m
    if d > 0:
        return d - other.length_m, ego.speed_mps, other.speed_mps, ego.speed_mps - other.speed_mps
    return -d - ego.length_m, other.speed_mps, ego.speed_mps, other.speed_mps - ego.speed_mps


@dataclass
class _Command:
    time_s: float
    from_lane: int
    to_lane: int
    deadline_s: float
    done: bool = False


@dataclass
class EpisodeMetrics:
    step_s: float
    merge_x_m: float | None = None
    merging_id: str | None = None
    kind: Kind | None = None  # None: highway-ramp if merge_x_m is given, else stationary
    times: list = field(default_factory=list)
    speeds: list = field(default_factory=list)
    accels: list = field(default_factory=list)
    decision_accels: list = field(default_factory=list)
    min_gap_m: float = math.inf
    min_time_headway_s: float = math.inf
    min_ttc_lane_s: float = math.inf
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
    lane: int | None = None  # the EV's road_lane at the last step
    lane_steps: dict = field(default_factory=dict)  # road_lane -> steps spent in it
    lane_changes: int = 0
    unsafe_lane_changes: int = 0
    lane_change_log: list = field(default_factory=list)  # (time_s, from, to, unsafe why)
    commands: list = field(default_factory=list)
    follower_watch: tuple | None = None  # (new follower's id, until time_s) after a change
    max_follower_brake_mps2: float | None = None  # None: no lane change; 0: no braking

    def __post_init__(self) -> None:
        if self.kind is None:
            self.kind = KINDS["highway-ramp" if self.merge_x_m is not None else "stationary-object"]

    @property
    def _kind(self) -> Kind:
        """The kind's rules (never None after __post_init__)."""
        assert self.kind is not None
        return self.kind

    def on_decision(self, accel_mps2: float) -> None:
        self.decision_accels.append(accel_mps2)

    def on_detection(self, time_s: float, gap_m: float) -> None:
        if self.first_detection_s is None:
            self.first_detection_s = time_s
            self.first_detection_gap_m = gap_m

    def on_lane_change_command(
        self, time_s: float, from_lane: int, to_lane: int, duration_s: float = LANE_CHANGE_S
    ) -> None:
        """The planner commanded a change from main-road lane from_lane to to_lane at
        time_s, to take duration_s. It is aborted unless the EV is on to_lane by
        time_s + duration_s + ABORT_MARGIN_S; repeating the command while it is pending
        is the same change."""
        if from_lane == to_lane:
            return
        for c in self.commands:
            if (
                not c.done
                and (c.from_lane, c.to_lane) == (from_lane, to_lane)
                and time_s <= c.deadline_s
            ):
                return
        self.commands.append(
            _Command(time_s, int(from_lane), int(to_lane), time_s + duration_s + ABORT_MARGIN_S)
        )

    def on_step(self, world: WorldSnapshot, applied_accel_mps2: float) -> float:
        """Record one step's truth; returns the true gap to the nearest vehicle ahead."""
        ego = world.ego
        self.times.append(world.time_s)
        self.speeds.append(ego.speed_mps)
        self.accels.append(applied_accel_mps2)
        self._lanes(world)
        gap_ahead, lane = math.inf, ego.road_lane
        for other in world.others:
            # not shares_lane(ego, other), without the call (dense-highway: ~37 a step)
            if other.road_lane != lane or not other.position_m >= other.road_from_m:
                continue
            gap, follower_speed, _, closing = _pair(ego, other)
            if other.position_m - ego.position_m > 0:
                gap_ahead = min(gap_ahead, gap)
            if gap <= 0:
                self.crashed = True
            self.min_gap_m = min(self.min_gap_m, gap)
            if follower_speed > 0.5:
                self.min_time_headway_s = min(
                    self.min_time_headway_s, max(gap, 0.0) / follower_speed
                )
            if closing > 0:
                self.min_ttc_lane_s = min(self.min_ttc_lane_s, max(gap, 0.0) / closing)
        self._kind.on_step(self, world)
        self._watch_follower(world)
        self.final_gap_m = gap_ahead if math.isfinite(gap_ahead) else None
        return gap_ahead

    def _watch_follower(self, world: WorldSnapshot) -> None:
        """The new follower's hardest braking within FOLLOWER_WATCH_S of a lane change
        (SUMO's acceleration of that vehicle; a conflict measure of the change)."""
        if self.follower_watch is None:
            return
        vid, until = self.follower_watch
        if world.time_s > until + 1e-9:
            self.follower_watch = None
            return
        other = world.other(vid) if vid is not None else None
        if other is not None:
            self.max_follower_brake_mps2 = max(
                self.max_follower_brake_mps2 or 0.0, -other.accel_mps2
            )

    def _lanes(self, world: WorldSnapshot) -> None:
        ego = world.ego
        lane = ego.road_lane
        self.lane_steps[lane] = self.lane_steps.get(lane, 0) + 1
        if self.lane is not None and lane != self.lane:
            self.lane_changes += 1
            why = self._unsafe(world)
            self.unsafe_lane_changes += why is not None
            behind = [
                o for o in world.others if shares_lane(ego, o) and o.position_m <= ego.position_m
            ]
            follower = max(behind, key=lambda o: o.position_m, default=None)
            self.follower_watch = (
                follower.id if follower else None,
                world.time_s + FOLLOWER_WATCH_S,
            )
            self.max_follower_brake_mps2 = self.max_follower_brake_mps2 or 0.0
            self.lane_change_log.append((world.time_s, self.lane, lane, why))
            for c in self.commands:
                if not c.done and c.to_lane == lane and world.time_s <= c.deadline_s:
                    c.done = True
        self.lane = lane

    def _unsafe(self, world: WorldSnapshot) -> str | None:
        """Why the EV's position in its (new) lane is unsafe, or None: the gap to the
        nearest leader or follower there below s*(follower, leader) of eq. 8, or their
        TTC below UNSAFE_TTC_S."""
        ego = world.ego
        ahead = behind = None
        for other in world.others:
            if not shares_lane(ego, other):
                continue
            d = other.position_m - ego.position_m
            if d > 0 and (ahead is None or d < ahead.position_m - ego.position_m):
                ahead = other
            elif d <= 0 and (behind is None or d > behind.position_m - ego.position_m):
                behind = other
        for name, near in (("leader", ahead), ("follower", behind)):
            if near is None:
                continue
            gap, follower, leader, closing = _pair(ego, near)
            s_star = float(safe_distance(follower, leader))
            if gap < s_star:
                return f"{name} gap {gap:.1f} m < s* {s_star:.1f} m"
            if closing > 0 and gap / closing < UNSAFE_TTC_S:
                return f"{name} TTC {gap / closing:.2f} s < {UNSAFE_TTC_S:g} s"
        return None

    def track_merge(self, world: WorldSnapshot) -> None:
        """highway-ramp: the EV's and the MV's passing of the merge point."""
        # Kind.on_step calls this only with a merge point and a merging vehicle
        assert self.merging_id is not None and self.merge_x_m is not None
        mv = world.other(self.merging_id)
        ego = world.ego
        if self.ev_merge_s is None and ego.position_m >= self.merge_x_m:
            self.ev_merge_s = world.time_s
        if mv is not None and self.mv_merge_s is None and mv.position_m >= self.merge_x_m:
            self.mv_merge_s = world.time_s
            self.mv_speed_at_merge_mps = mv.speed_mps
        if (
            self.merge_instant_s is None
            and self.ev_merge_s is not None
            and self.mv_merge_s is not None
            and mv is not None
        ):
            self.merge_instant_s = world.time_s
            self.ev_speed_at_merge_mps = ego.speed_mps
            if mv.road_lane != ego.road_lane:  # the EV moved over: no gap in one lane
                return
            d = mv.position_m - ego.position_m
            if d > 0:
                gap, follower = d - mv.length_m, ego.speed_mps
            else:
                gap, follower = -d - ego.length_m, mv.speed_mps
            self.gap_at_merge_m = gap
            self.headway_at_merge_s = gap / follower if follower > 0 else math.inf

    @property
    def merged(self) -> bool:
        return self.merge_instant_s is not None

    @property
    def aborted_lane_changes(self) -> int:
        """Commanded changes not completed by their deadline, the deadline within the
        episode (one still pending at the end is not counted)."""
        end = self.times[-1] if self.times else -math.inf
        return sum(1 for c in self.commands if not c.done and c.deadline_s < end)

    def summary(self) -> dict:
        t = np.asarray(self.times)
        v = np.asarray(self.speeds)
        mask = self._kind.approach_mask(self, t)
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
        out.update(self._kind.columns(self, t, v))
        out.update(
            {
                "v_mean_stretch_mps": float(v.mean()) if v.size else None,
                "min_ttc_lane_s": finite(self.min_ttc_lane_s),
                "lane_changes": self.lane_changes,
                "unsafe_lane_changes": self.unsafe_lane_changes,
                "aborted_lane_changes": self.aborted_lane_changes,
                "max_follower_brake_mps2": (
                    None
                    if self.max_follower_brake_mps2 is None
                    else round(self.max_follower_brake_mps2, 6)
                ),
                **{
                    f"time_lane{i}_s": round(self.lane_steps.get(i, 0) * self.step_s, 6)
                    for i in range(LANE_COLUMNS)
                },
            }
        )
        return out
