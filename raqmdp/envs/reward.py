"""The environments' reward: minus the planner's step cost (`raqmdp.tree.costs`, the same
kernels the tree sums) of what happened over one 0.5 s decision interval, on SUMO's truth.

Per interval: speed (v at its end against v_des), hard braking and jerk of the interval's
effective acceleration a = (v1 - v0) / dt (jerk against the previous interval's), closeness
and crash toward every vehicle in the lanes the EV occupies at its end (their true
positions and speeds), and the lane-change cost when the interval's action started a
change. A collision SUMO reports that the end-of-interval overlap missed adds the crash
cost (w_crash).
"""

from __future__ import annotations

import math

import numpy as np

from ..tree.costs import brake_cost_k, jerk_cost_k, lane_change_cost_k, object_costs_k, speed_cost_k
from ..tree.jit import BIG
from ..tree.road import N_COLUMNS


def vehicle_rows(world, lanes: set[int]) -> np.ndarray:
    """float64 [K, 5] object rows (raqmdp.tree.road) of the true vehicles in `lanes`."""
    rows = [
        (v.position_m, v.speed_mps, v.length_m, min(max(v.road_from_m, -BIG), BIG), v.road_lane)
        for v in world.others
        if v.road_lane in lanes
    ]
    return np.array(rows, dtype=np.float64).reshape(-1, N_COLUMNS)


def interval_cost(
    params,
    v0_mps: float,
    a_prev_mps2: float,
    world,
    lanes: set[int],
    ego_length_m: float,
    started_change: bool,
    collided: bool,
) -> tuple[float, float]:
    """(cost, the interval's effective acceleration [m/s^2]). params: the planner's
    `raqmdp.params.KernelParams` (dt = the decision interval)."""
    ego = world.ego
    v1 = float(ego.speed_mps)
    accel = (v1 - v0_mps) / params.dt
    cost = (
        speed_cost_k(v1, params)
        + brake_cost_k(accel, params)
        + jerk_cost_k(accel, a_prev_mps2, params)
    )
    objs = vehicle_rows(world, lanes)
    x1 = float(ego.position_m)
    cost, _, _, crashed = object_costs_k(
        cost, x1, x1, v1, 0.0, 0.0, objs, 0, len(objs), float(ego_length_m), params
    )
    if collided and not crashed:
        cost += params.w_crash
    if started_change:
        cost += lane_change_cost_k(True, params)
    return float(cost), (accel if math.isfinite(accel) else 0.0)
