"""The stepping core's rules that need no episode state (raqmdp.cosim.stepping): a lane
change under way, the motion planner's lead from the tracks, the EV's state for the
planner, the lanes the planner can occupy, where a blocked view starts per lane, the
trace's merger columns and whether a lane exists at the EV."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..actions import ActionSpace
from ..planning.baselines import track_lane
from ..planning.belief import EgoState
from ..tree.road import LEAD_SWITCH


@dataclass
class _LaneChange:
    """A lane change under way in SUMO: from, to, and when it ends [s]."""

    from_lane: int
    to_lane: int
    end_s: float

    def remaining_steps(self, now_s: float, step_s: float) -> int:
        return max(0, math.ceil((self.end_s - now_s) / step_s - 1e-9))

    def lead_lanes(self, now_s: float, duration_s: float) -> set[int]:
        """Whose lead the motion planner follows: both lanes' nearer one in the first
        LEAD_SWITCH of the change, the target lane's after (as the tree, raqmdp.tree.road)."""
        done = 1.0 - (self.end_s - now_s) / duration_s
        return {self.to_lane} if done >= LEAD_SWITCH else {self.from_lane, self.to_lane}


def _lead_from_tracks(
    ego_x: float, tracks, lanes: tuple[int, ...] | set[int] = (0,), include_merging: bool = False
) -> tuple[float, float]:
    """Gap and speed of the nearest tracked vehicle ahead in the lanes the EV occupies.

    include_merging: also a vehicle that will merge into one of them and is ahead of the EV
    (projected to the merge point), the usual virtual lead of a merge. The `idm` policy
    uses it; with a tree planner the behavior planner owns the merge decision, and the
    motion planner guards only the lane as it is.
    """
    gap, speed = math.inf, 0.0
    for t in tracks:
        if t.position_m <= ego_x:
            continue  # behind: its lane is not looked up
        lane, lane_from = track_lane(t)
        if lane not in lanes:
            continue
        if t.position_m < lane_from and not include_merging:
            continue
        g = t.position_m - t.length_m - ego_x
        if g < gap:
            gap, speed = g, t.speed_mps
    return gap, speed


def _ego_state(
    ego, accel: float, change: _LaneChange | None, now_s: float, step_s: float
) -> EgoState:
    """The EV's state for the planner: its lane, or the change under way."""
    if change is not None:
        steps = change.remaining_steps(now_s, step_s)
        if steps > 0:
            return EgoState(
                ego.position_m,
                ego.speed_mps,
                accel,
                lane=change.from_lane,
                target_lane=change.to_lane,
                lane_change_steps=steps,
            )
        return EgoState(ego.position_m, ego.speed_mps, accel, lane=change.to_lane)
    return EgoState(ego.position_m, ego.speed_mps, accel, lane=ego.road_lane)


def _planner_lanes(ego: EgoState, road, actions: ActionSpace) -> tuple[int, ...]:
    """The lanes the planner can occupy: its own (and target) for LaneKeep only, with
    lane changes every lane of the road that exists where the EV is (a lane added
    further on, or dropped behind, holds no prior object)."""
    if actions.changes_lanes:
        own = set(ego.lateral[:2])
        return tuple(
            i for i, (lo, hi) in enumerate(road.lanes) if i in own or lo <= ego.position_m < hi
        )
    return tuple(sorted(set(ego.lateral[:2])))


LANE_SAMPLE_M = 2.0  # spacing of the lane centre-line points the line of sight checks [m]
HIDDEN_LOOKAHEAD_M = 150.0  # how far ahead they go when the sensor range is unlimited [m]


def _hidden_from(perception, frame, ego, lanes: tuple[int, ...], sensor) -> tuple[float, ...]:
    """Per road lane, the first s ahead of the EV (up to the sensor range) at which the
    sensor cannot see the lane's centre line (inf: seen; lanes the planner does not use:
    inf), for the belief's prior over what a blocked view may hide."""
    reach = sensor.range_m if math.isfinite(sensor.range_m) else HIDDEN_LOOKAHEAD_M
    s = ego.position_m + np.arange(LANE_SAMPLE_M, reach + LANE_SAMPLE_M, LANE_SAMPLE_M)
    xy = np.full((len(lanes), len(s), 2), np.nan)
    for i, lane in enumerate(lanes):
        xy[i] = frame.lane_points(lane, s)  # NaN off the lane
    out = [math.inf] * frame.n_lanes
    hidden = perception.lane_hidden_from_m(xy, np.broadcast_to(s, xy.shape[:2]))
    for lane, first in zip(lanes, hidden):
        out[lane] = float(first)
    return tuple(out)


def _merging_columns(world, merging_id: str, tracks) -> dict:
    """The merging vehicle in the trace: its true speed, the tracker's estimate and its
    std (sigma_N), and the signed gap from the EV's front to its rear (> 0: MV ahead)."""
    mv = world.other(merging_id)
    track = next((t for t in tracks if t.id == merging_id), None)
    return {
        "mv_speed_mps": mv.speed_mps if mv else None,
        "mv_speed_estimate_mps": track.speed_mps if track else None,
        "mv_speed_std_mps": math.sqrt(track.speed_var_mps2) if track else None,
        "mv_gap_m": mv.position_m - mv.length_m - world.ego.position_m if mv else None,
    }


def _lane_here(road, lane: int, position_m: float) -> bool:
    """Whether road lane `lane` exists at road coordinate position_m."""
    if not 0 <= lane < road.n_lanes:
        return False
    low, high = road.lanes[lane]
    return low <= position_m < high
