"""The planner's road model in lanes: where the EV and the other vehicles are, and which
lane changes exist (numba kernels, and the `Road` that describes a road to them).

Lanes are numbered from the right, 0 = rightmost, along the main road's coordinate (the
front bumper's x, `raqmdp.world`). A lane exists from `from_m` to `to_m`. Other vehicles
drive at constant velocity in their lane (paper section 4); a vehicle on a ramp is in the
lane it merges into from its `lane_from` coordinate on (the merge point).

The EV's lateral state is (lane, target, remaining): not changing lanes, target = lane and
remaining = 0; while changing, `remaining` more planner steps of a change of lc_steps,
then lane = target. The EV moves over at a constant lateral speed; a step that starts
before LEAD_SWITCH of the change follows the nearer of the two lanes' leads, a later one
the target lane's (the midpoint, where SUMO moves the vehicle to the new lane); a step
that starts before SOURCE_CLEAR of it can touch vehicles in both lanes, a later one only
in the target lane (a 1.8 m wide car in a 3.2 m lane is over the line from 22% to 78% of
the way; docs/lanes.md). So every check over "the vehicles the EV may touch" runs over
the objects of one or two adjacent lanes. The planner sorts a sample's objects by lane and passes
`lane_start` (int64 [L + 1]: objects of lane l are rows lane_start[l]:lane_start[l + 1]),
so that range is one contiguous slice.

Object rows (float64 [K, 5]): POS (front bumper at the root time), SPEED, LENGTH,
LANE_FROM (road coordinate from which it is in LANE; -BIG: now, +BIG: never), LANE.
Road array (float64 [L + 1, 2]): row 0 = (merge point x, lane merged into; BIG and -1
without a merge), row 1 + l = (from_m, to_m) of lane l.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .jit import BIG, kernel

POS, SPEED, LENGTH, LANE_FROM, LANE = 0, 1, 2, 3, 4
N_COLUMNS = 5
KIND_LANE_KEEP, KIND_LANE_CHANGE, KIND_YIELD = 0, 1, 2  # as raqmdp.actions
LEAD_SWITCH = 0.5  # share of a lane change after which the target lane's lead is followed
SOURCE_CLEAR = 0.75  # share after which the EV no longer touches its old lane
LO, HI, OFFSET, KIND = 0, 1, 2, 3  # columns of an action table (ActionSpace.table)


@dataclass(frozen=True)
class Road:
    """The lanes the planner may use, and the merge into one of them (if any).

    lanes: (from_m, to_m) per lane, rightmost first; +-inf for unbounded ends.
    merge_x_m / merge_lane: a ramp that joins lane `merge_lane` at road coordinate
    merge_x_m (Yield is offered before it), or None.
    """

    lanes: tuple[tuple[float, float], ...] = ((-math.inf, math.inf),)
    merge_x_m: float | None = None
    merge_lane: int = 0

    def __post_init__(self) -> None:
        if not self.lanes:
            raise ValueError("Road needs at least one lane")
        for i, (lo, hi) in enumerate(self.lanes):
            if math.isnan(lo) or math.isnan(hi) or not lo < hi:
                raise ValueError(f"Road.lanes[{i}] = ({lo}, {hi}): needs from_m < to_m")
        if self.merge_x_m is not None:
            if not math.isfinite(self.merge_x_m):
                raise ValueError(f"Road.merge_x_m = {self.merge_x_m!r}: must be finite")
            if not 0 <= self.merge_lane < len(self.lanes):
                raise ValueError(
                    f"Road.merge_lane = {self.merge_lane}: must be a lane "
                    f"index in [0, {len(self.lanes)})"
                )

    @classmethod
    def straight(cls, n_lanes: int) -> Road:
        return cls(((-math.inf, math.inf),) * n_lanes)

    @property
    def n_lanes(self) -> int:
        return len(self.lanes)

    def array(self) -> np.ndarray:
        out = np.empty((self.n_lanes + 1, 2))
        out[0] = (BIG, -1.0) if self.merge_x_m is None else (self.merge_x_m, self.merge_lane)
        out[1:] = np.clip(np.array(self.lanes, dtype=np.float64), -BIG, BIG)
        return out


SINGLE_LANE = Road()


def lane_rows(objects: np.ndarray, n_lanes: int) -> tuple[np.ndarray, np.ndarray]:
    """(objects sorted by lane, stably; lane_start int64 [n_lanes + 1]).

    Rows in a lane outside [0, n_lanes) are dropped: the EV can never occupy it.
    """
    objs = np.asarray(objects, dtype=np.float64).reshape(-1, N_COLUMNS)
    lanes = objs[:, LANE]
    keep = (lanes >= 0) & (lanes < n_lanes)
    objs = objs[keep]
    order = np.argsort(objs[:, LANE], kind="stable")
    objs = np.ascontiguousarray(objs[order])
    counts = np.bincount(objs[:, LANE].astype(np.int64), minlength=n_lanes)[:n_lanes]
    start = np.zeros(n_lanes + 1, dtype=np.int64)
    start[1:] = np.cumsum(counts)
    return objs, start


@kernel(inline="always")
def span_k(lane, target, lane_start):
    """Rows [j0, j1) of the objects in the lanes the EV occupies (lane, and target)."""
    lo = min(lane, target)
    hi = max(lane, target)
    # unsigned rows: the loops over them index without negative-index wraparound
    return np.uint64(lane_start[lo]), np.uint64(lane_start[hi + 1])


@kernel(inline="always")
def lead_k(x, t, objs, j0, j1, virtual):
    """(gap, lead speed) of the nearest object ahead of the EV front at time t.

    Rows j0:j1 are the objects of the lanes the EV occupies; of those only the ones in
    their lane at time t count (a merging vehicle from its merge point on): the motion
    planner's rule (`raqmdp.cosim.episode`), so the behavior planner, not a virtual lead,
    decides whether to yield. virtual (Yield): a vehicle that will merge into the lane
    counts already, at its coordinate. gap >= BIG when there is none.
    """
    best_gap = BIG
    best_v = 0.0
    for j in range(j0, j1):
        lane_from = objs[j, LANE_FROM]
        xj = objs[j, POS] + objs[j, SPEED] * t
        if xj <= x:
            continue
        if xj < lane_from and not (virtual and lane_from < BIG):
            continue
        gap = xj - objs[j, LENGTH] - x
        if gap < best_gap:
            best_gap = gap
            best_v = objs[j, SPEED]
    return best_gap, best_v


@kernel(inline="always")
def lane_exists_k(road, lane, x_from, x_to):
    """Whether lane `lane` exists over the road coordinates [x_from, x_to]."""
    n_lanes = road.shape[0] - 1
    if lane < 0 or lane >= n_lanes:
        return False
    return road[lane + 1, 0] <= x_from and x_to <= road[lane + 1, 1]


@kernel(inline="always")
def available_k(acts, a, x, v, lane, remaining, road, lc_steps, dt):
    """Whether action a is offered at EV state (x, v, lane, remaining).

    LaneKeep: always. LaneChange: not while a change runs, and only into a lane that
    exists from x to where the change ends at the current speed. Yield: while a merge
    into the EV's lane lies ahead.
    """
    kind = int(acts[a, KIND])
    if kind == KIND_LANE_CHANGE:
        if remaining > 0:
            return False
        return lane_exists_k(road, lane + int(acts[a, OFFSET]), x, x + v * lc_steps * dt)
    if kind == KIND_YIELD:
        return int(road[0, 1]) == lane and x < road[0, 0]
    return True


@kernel(inline="always")
def lateral_k(kind, offset, lane, target, remaining, lc_steps):
    """(lane, target, remaining, started) for this step's occupancy, after `kind`.

    A LaneChange starts a change of lc_steps steps (if none runs); otherwise the state
    is kept. The caller advances it with `lateral_end_k` after the step.
    """
    if kind == KIND_LANE_CHANGE and remaining == 0:
        return lane, lane + offset, int(lc_steps), True
    return lane, target, remaining, False


@kernel(inline="always")
def phase_k(remaining, lc_steps):
    """(follows the target lane's lead only, is clear of the old lane) for a step that
    starts with `remaining` steps of the change to go (both False when not changing)."""
    if remaining <= 0:
        return False, False
    done = 1.0 - remaining / lc_steps  # share of the change behind at the step's start
    return done >= LEAD_SWITCH, done >= SOURCE_CLEAR


@kernel(inline="always")
def lateral_end_k(lane, target, remaining):
    """The lateral state after one step of a change (or none)."""
    if remaining > 0:
        remaining -= 1
        if remaining == 0:
            lane = target
    return lane, target, remaining
