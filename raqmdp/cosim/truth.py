"""SUMO's truth of one step as a `WorldSnapshot`, read through variable subscriptions.

`TruthReader.read` is the session's snapshot: every vehicle in the simulation is subscribed
once (when it is first seen) to the variables a snapshot needs, and each step's values
come in one `getAllSubscriptionResults` call instead of seven getter calls per vehicle.
SUMO fills a subscription at the end of each step and at the call that subscribes, so a
vehicle that just departed has its values at once. The values are the same doubles the
getters return (tests/cosim/test_truth.py checks the two snapshots equal on departures,
arrivals, lane changes and a ramp merge); `read_by_getters` is the getter path, kept as
that reference. Length and width are read once per vehicle (getters, cached).

Only this module and `session` touch SUMO's API; neither is imported by the planner.
"""

from __future__ import annotations

import math

from ..perception.frozen import record_maker
from ..world import IN_LANE, NEVER_IN_LANE, VehicleTruth, WorldSnapshot
from .lanegeom import _pos_fast
from .roadframe import NO_LANE, RouteFrame

# TraCI protocol variable ids (libsumo and traci.constants share them)
VAR_SPEED = 0x40
VAR_POSITION = 0x42
VAR_ANGLE = 0x43
VAR_LANE_ID = 0x51
VAR_LANEPOSITION = 0x56
VAR_ACCELERATION = 0x72
SUBSCRIBED = (VAR_POSITION, VAR_LANE_ID, VAR_LANEPOSITION, VAR_SPEED, VAR_ACCELERATION, VAR_ANGLE)
CMD_GET_VEHICLE_VARIABLE = 0xA4  # a context subscription's domain: vehicles
CONTEXT_MARGIN_M = 10.0  # the context's radius beyond truth_range_m [m]: SUMO's own
# distance test then never decides a borderline vehicle, the snapshot's hypot does


class TruthReader:
    """Builds a session's snapshots: the road frame, the ego's id, the subscriptions made
    and the vehicles' sizes (length, width), read once each."""

    def __init__(self, frame: RouteFrame, ego_id: str):
        self.frame = frame
        self.ego_id = ego_id
        self._sizes: dict[str, tuple[float, float]] = {}  # id -> (length, width) [m]
        self._subscribed: set[str] = set()
        self._context_m: float | None = None  # radius of the ego's context subscription
        self._lanes: dict[str, tuple] = {}  # SUMO lane id -> _lane_info

    def _size(self, vehicle, vid: str) -> tuple[float, float]:
        size = self._sizes.get(vid)
        if size is None:
            size = self._sizes[vid] = (vehicle.getLength(vid), vehicle.getWidth(vid))
        return size

    def _results(self, vehicle, ids, near_m: float) -> dict:
        """id -> {variable: value}: with a finite truth range the ego and the vehicles
        within near_m + CONTEXT_MARGIN_M of it (the ego's context subscription), else every
        vehicle in `ids` (each subscribed when first seen)."""
        if math.isfinite(near_m):
            return self._context(vehicle, near_m)
        subscribed = self._subscribed
        for vid in ids:
            if vid not in subscribed:
                vehicle.subscribe(vid, SUBSCRIBED)
                subscribed.add(vid)
        results = vehicle.getAllSubscriptionResults()
        if len(subscribed) > 2 * len(ids) + 64:  # forget the arrived vehicles now and then
            subscribed.intersection_update(ids)
        return results

    def _context(self, vehicle, near_m: float) -> dict:
        ego = self.ego_id
        radius = near_m + CONTEXT_MARGIN_M
        if self._context_m != radius:
            vehicle.subscribe(ego, SUBSCRIBED)
            vehicle.subscribeContext(ego, CMD_GET_VEHICLE_VARIABLE, radius, SUBSCRIBED)
            self._context_m = radius
        results = dict(vehicle.getContextSubscriptionResults(ego))
        results[ego] = vehicle.getSubscriptionResults(ego)
        return results

    def read(self, vehicle, ids, time_s: float, near_m: float) -> WorldSnapshot:
        """The snapshot of the current step from the subscriptions (`ids`: SUMO's
        vehicle id list, in its order; near_m: the session's truth_range_m)."""
        results = self._results(vehicle, ids, near_m)
        ego_id = self.ego_id
        ego_row = results[ego_id]
        ego_lane = self.frame.road_lane(ego_row[VAR_LANE_ID])
        ego_x, ego_y = ego_row[VAR_POSITION] if math.isfinite(near_m) else (0.0, 0.0)
        truth, hypot = self._truth, math.hypot
        ego = None
        others = []
        for vid in ids:
            row = results.get(vid)
            if row is None:
                continue  # outside the ego's context: beyond truth_range_m
            x, y = row[VAR_POSITION]
            if vid != ego_id and hypot(x - ego_x, y - ego_y) > near_m:
                continue  # beyond truth_range_m: not in the snapshot
            one = truth(
                vehicle,
                vid,
                ego_lane,
                x,
                y,
                row[VAR_LANE_ID],
                row[VAR_LANEPOSITION],
                row[VAR_SPEED],
                row[VAR_ACCELERATION],
                row[VAR_ANGLE],
            )
            if vid == ego_id:
                ego = one
            else:
                others.append(one)
        assert ego is not None  # the ego is in ids (SumoSession.snapshot checks)
        return WorldSnapshot(time_s=time_s, ego=ego, others=tuple(others))

    def read_by_getters(self, vehicle, ids, time_s: float, near_m: float) -> WorldSnapshot:
        """The same snapshot through the per-vehicle getters (the reference of `read`)."""
        ego_lane = self.frame.road_lane(vehicle.getLaneID(self.ego_id))
        ego_x, ego_y = vehicle.getPosition(self.ego_id) if math.isfinite(near_m) else (0.0, 0.0)
        found: list[tuple[str, VehicleTruth]] = []
        for vid in ids:
            x, y = vehicle.getPosition(vid)
            if vid != self.ego_id and math.hypot(x - ego_x, y - ego_y) > near_m:
                continue
            truth = self._truth(
                vehicle,
                vid,
                ego_lane,
                x,
                y,
                vehicle.getLaneID(vid),
                vehicle.getLanePosition(vid),
                vehicle.getSpeed(vid),
                vehicle.getAcceleration(vid),
                vehicle.getAngle(vid),
            )
            found.append((vid, truth))
        return self._snapshot(time_s, found)

    def _snapshot(self, time_s: float, found: list[tuple[str, VehicleTruth]]) -> WorldSnapshot:
        """The snapshot of (id, truth) pairs in SUMO's id order: the ego and the others."""
        ego = next((truth for vid, truth in found if vid == self.ego_id), None)
        assert ego is not None  # the ego is in ids (SumoSession.snapshot checks)
        others = tuple(truth for vid, truth in found if vid != self.ego_id)
        return WorldSnapshot(time_s=time_s, ego=ego, others=others)

    def _truth(
        self,
        vehicle,
        vid: str,
        ego_road_lane: int,
        x: float,
        y: float,
        lane: str,
        lane_pos: float,
        speed: float,
        accel: float,
        angle: float,
    ) -> VehicleTruth:
        """One vehicle in the road frame (raqmdp.world's lane_from_m / road_from_m)."""
        info = self._lanes.get(lane)
        if info is None:
            info = self._lanes[lane] = self._lane_info(lane)
        road_lane, join, lane_index, edge, road_from, route = info
        if vid == self.ego_id:
            lane_from = IN_LANE
        elif road_lane != ego_road_lane or road_lane == NO_LANE:
            lane_from = NEVER_IN_LANE
        else:
            lane_from = IN_LANE if join is None else join
        size = self._sizes.get(vid)
        if size is None:
            size = self._size(vehicle, vid)
        if route is None:
            position = self.frame.position_m(lane, lane_pos, x, y)
        else:  # RouteFrame.position_m of a route lane, its lookups made once per lane
            offset, scale, table = route
            position = float(offset + scale * _pos_fast(table, lane_pos, x, y))
        return _vehicle_truth(
            vid,
            position,
            speed,
            accel,
            size[0],
            lane_index,
            edge,
            lane_from,
            road_lane,
            road_from,
            x,
            y,
            angle,
            size[1],
        )

    def _lane_info(self, lane: str) -> tuple:
        """What a snapshot needs of a SUMO lane, fixed for the session (the road frame's
        lanes never change once made): road lane, merge point, lane index, edge,
        road_from_m and, for a route lane, (offset, scale, position table), else None."""
        frame = self.frame
        road_lane = frame.road_lane(lane)
        join = frame.join_s_m(lane)  # off the route: where it joins road_lane
        net_lane = frame.net.lanes[lane]
        road_from = join if join is not None else IN_LANE if road_lane != NO_LANE else NEVER_IN_LANE
        lane_frame = frame.frame(lane)
        route = None
        if lane_frame.on_route:
            frame.position_m(lane, 0.0, math.nan, math.nan)  # makes its position table
            route = (lane_frame.offset_m, lane_frame.scale, frame._pos_tables[lane])
        return int(road_lane), join, net_lane.index, net_lane.edge, road_from, route


_vehicle_truth = record_maker(VehicleTruth)  # VehicleTruth(*values) without its __init__
