"""The world as the co-simulation reads it from SUMO: ground truth, in the road frame.

Road frame: `position_m` is the front bumper's longitudinal coordinate along the main road
(the scenarios lay it along the x axis); a vehicle on an on-ramp has the coordinate it
will have at the merge point minus its remaining distance to it. `lane_from_m` says from
which road coordinate the vehicle occupies the EV's lane: -inf if it is on it now, the
merge point for a vehicle on a ramp that merges into it, +inf for a vehicle that never
shares it (another lane, as the EV is now).

Lanes: `road_lane` is the main-road lane index (0 = rightmost) a vehicle is on, or, for a
vehicle on a ramp, the lane it merges into; `road_from_m` is the road coordinate from
which it is on that lane (-inf: on it now; the merge point for a ramp vehicle). These two
do not depend on the EV's lane, so a multi-lane model can place every vehicle. These types
carry no libsumo object: perception and the planner read them with libsumo absent.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

IN_LANE = -math.inf  # lane_from_m of a vehicle on the EV's lane
NEVER_IN_LANE = math.inf  # lane_from_m of a vehicle that never shares the EV's lane


@dataclass(frozen=True)
class VehicleTruth:
    """One vehicle's true state at one instant (SI units, road frame)."""

    id: str
    position_m: float  # front bumper, road coordinate [m]
    speed_mps: float  # longitudinal speed [m/s]
    accel_mps2: float  # longitudinal acceleration [m/s^2]
    length_m: float  # [m]
    lane_index: int  # lane index on its current edge (0 = rightmost)
    edge_id: str  # SUMO edge (or internal edge) it is on
    lane_from_m: float = IN_LANE  # see module docstring
    road_lane: int = 0  # main-road lane it is on or merges into (module docstring)
    road_from_m: float = IN_LANE  # road coordinate from which it is on road_lane [m]
    # The sensor's world frame (SUMO's 2D coordinates), where geometry lives (line of
    # sight): the front bumper's centre, SUMO's heading (degrees clockwise from north,
    # vehicle.getAngle) and the outline's width. NaN where the source has no geometry.
    x_m: float = math.nan  # [m]
    y_m: float = math.nan  # [m]
    angle_deg: float = math.nan  # [deg], 0 = north (+y), 90 = east (+x)
    width_m: float = 1.8  # [m]


@dataclass(frozen=True)
class WorldSnapshot:
    """Ground truth of one simulation step: the EV and every other vehicle."""

    time_s: float
    ego: VehicleTruth
    others: tuple[VehicleTruth, ...]

    def other(self, vehicle_id: str) -> VehicleTruth | None:
        for vehicle in self.others:
            if vehicle.id == vehicle_id:
                return vehicle
        return None
