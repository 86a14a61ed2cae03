"""The road frame of a SUMO network: lane + lane position -> road coordinate [m].

The main road is straight along +x, so a vehicle on a main-road lane (or on an internal
lane of a main-road junction) has the x of its front bumper as road coordinate. A vehicle
on an on-ramp has the coordinate it will have at the merge point minus its remaining
driving distance to it: the merge point is where the ramp's path into the target lane first
reaches x = x_m (inside the merge junction); from there on the ramp vehicle's x is used,
so the coordinate is continuous along the whole path. Built once per network from the
.net.xml with xml.etree (no libsumo, no sumolib); lookups are dict reads.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

from ..road import Road

_NO_SWITCH = math.inf  # switch_pos_m of a lane that is before the merge point all along


@dataclass(frozen=True)
class _LaneFrame:
    """How one lane maps to the road frame.

    position = offset_m + lane_pos while lane_pos < switch_pos_m, else the x coordinate
    (switch_pos_m = 0: always x). road_lane: the main-road lane index the lane is or
    leads into; None for a lane on the ramp's path before the MV is on the target lane.
    """

    offset_m: float
    switch_pos_m: float
    road_lane: int | None


class NetGeometryError(ValueError):
    """The network does not fit the road frame (raised with a message for the user)."""


@dataclass(frozen=True)
class _Lane:
    id: str
    edge: str
    index: int
    length_m: float
    shape: tuple[tuple[float, float], ...]
    internal: bool


def _parse_shape(text: str) -> tuple[tuple[float, float], ...]:
    points = []
    for pair in text.split():
        x, y = pair.split(",")[:2]
        points.append((float(x), float(y)))
    return tuple(points)


def read_net(net_path: Path) -> tuple[dict[str, _Lane], dict[str, list[str]], set[str]]:
    """Lanes, lane successors (via internal lanes) and junction ids of a .net.xml."""
    root = ET.parse(net_path).getroot()
    lanes: dict[str, _Lane] = {}
    edge_lanes: dict[str, list[str]] = {}
    for edge in root.iter("edge"):
        internal = edge.get("function") == "internal"
        for lane in edge.iter("lane"):
            item = _Lane(lane.get("id"), edge.get("id"), int(lane.get("index")),
                         float(lane.get("length")), _parse_shape(lane.get("shape", "")),
                         internal)
            lanes[item.id] = item
            edge_lanes.setdefault(item.edge, []).append(item.id)
    successors: dict[str, list[str]] = {lane_id: [] for lane_id in lanes}
    for conn in root.iter("connection"):
        from_lane = f"{conn.get('from')}_{conn.get('fromLane')}"
        to_lane = conn.get("via") or f"{conn.get('to')}_{conn.get('toLane')}"
        if from_lane in successors and to_lane in lanes:
            successors[from_lane].append(to_lane)
    junctions = {j.get("id") for j in root.iter("junction")}
    return lanes, successors, junctions


def _crossing_pos(lane: _Lane, x_m: float) -> float | None:
    """Lane position where the lane's shape first reaches x >= x_m, or None."""
    if not lane.shape:
        return None
    if lane.shape[0][0] >= x_m:
        return 0.0
    arc = 0.0
    total = sum(math.dist(a, b) for a, b in zip(lane.shape, lane.shape[1:]))
    scale = lane.length_m / total if total > 0 else 1.0
    for (x0, y0), (x1, y1) in zip(lane.shape, lane.shape[1:]):
        seg = math.hypot(x1 - x0, y1 - y0)
        if x1 >= x_m > x0:
            return (arc + seg * (x_m - x0) / (x1 - x0)) * scale
        arc += seg
    return None


class RoadFrame:
    """Maps (lane id, lane position, x) to the road coordinate; see module docstring."""

    def __init__(self, lanes: dict[str, _LaneFrame], merge_x_m: float | None,
                 target_lane: int | None,
                 lane_extents: dict[int, tuple[float, float]] | None = None):
        self._lanes = lanes
        self.merge_x_m = merge_x_m
        self.target_lane = target_lane
        self.lane_extents = dict(lane_extents or {})  # road lane -> (from x, to x) [m]

    def road(self) -> Road:
        """The planner's `Road`: every main-road lane over the x it spans (its edges'
        lanes of that index, merged), and the merge, if any."""
        if not self.lane_extents:
            return Road()
        n = max(self.lane_extents) + 1
        lanes = tuple(self.lane_extents.get(i, (0.0, 1e-3)) for i in range(n))
        return Road(lanes, self.merge_x_m, self.target_lane or 0)

    @classmethod
    def from_net(cls, net_path: str | Path, merge_x_m: float | None = None,
                 ramp_edges: tuple[str, ...] = (), target_lane: int = 0) -> RoadFrame:
        lanes, successors, _ = read_net(Path(net_path))
        frames: dict[str, _LaneFrame] = {}
        ramp_set = set(ramp_edges)
        if merge_x_m is not None:
            frames.update(_ramp_frames(lanes, successors, ramp_set, merge_x_m, target_lane))
        for lane_id, lane in lanes.items():
            if lane_id in frames:
                continue
            road_lane = lane.index
            if lane.internal:
                road_lane = _leads_into(lane_id, lanes, successors)
            frames[lane_id] = _LaneFrame(0.0, 0.0, road_lane)
        extents: dict[int, tuple[float, float]] = {}
        for lane_id, lane in lanes.items():
            frame = frames[lane_id]
            if lane.internal or frame.road_lane is None or frame.switch_pos_m != 0.0 \
                    or not lane.shape:
                continue
            xs = [x for x, _ in lane.shape]
            lo, hi = extents.get(frame.road_lane, (math.inf, -math.inf))
            extents[frame.road_lane] = (min(lo, min(xs)), max(hi, max(xs)))
        return cls(frames, merge_x_m, target_lane if merge_x_m is not None else None, extents)

    def position_m(self, lane_id: str, lane_pos_m: float, x_m: float) -> float:
        frame = self._lanes[lane_id]
        if lane_pos_m < frame.switch_pos_m:
            return frame.offset_m + lane_pos_m
        return x_m

    def road_lane(self, lane_id: str) -> int | None:
        """Main-road lane index of the lane (None on the ramp before the target lane)."""
        return self._lanes[lane_id].road_lane


def _leads_into(lane_id: str, lanes: dict[str, _Lane],
                successors: dict[str, list[str]]) -> int:
    """Index of the first normal lane reached from an internal lane (its own if none)."""
    current = lane_id
    for _ in range(16):
        nexts = successors.get(current, [])
        if not nexts:
            break
        current = nexts[0]
        if not lanes[current].internal:
            return lanes[current].index
    return lanes[lane_id].index


def _ramp_frames(lanes: dict[str, _Lane], successors: dict[str, list[str]],
                 ramp_edges: set[str], merge_x_m: float,
                 target_lane: int) -> dict[str, _LaneFrame]:
    """Frames of the ramp lanes and of the internal lanes on their path into the target."""
    frames: dict[str, _LaneFrame] = {}
    starts = [lane_id for lane_id, lane in lanes.items() if lane.edge in ramp_edges]
    if not starts:
        raise NetGeometryError(f"none of the ramp edges {sorted(ramp_edges)} is in the net")
    for start in starts:
        path = _path_to_target(start, lanes, successors, ramp_edges, target_lane)
        if path is None:
            raise NetGeometryError(
                f"lane {start!r} of the ramp has no connection into lane {target_lane} of "
                f"a main-road edge")
        # remaining distance from the end of path[i] to the merge point, found backwards
        crossing = None
        for i, lane_id in enumerate(path):
            pos = _crossing_pos(lanes[lane_id], merge_x_m)
            if pos is not None:
                crossing = (i, pos)
                break
        if crossing is None:
            raise NetGeometryError(
                f"the ramp's path from {start!r} never reaches x = {merge_x_m} before it "
                f"joins the target lane")
        index, pos = crossing
        rest = pos
        for i in range(index, -1, -1):
            lane_id = path[i]
            if i < index:
                rest += lanes[lane_id].length_m
            if lane_id in frames:
                continue
            if i == index:
                frames[lane_id] = _LaneFrame(merge_x_m - pos, pos, None)
            else:
                frames[lane_id] = _LaneFrame(merge_x_m - rest, _NO_SWITCH, None)
        for lane_id in path[index + 1:]:
            frames.setdefault(lane_id, _LaneFrame(0.0, 0.0, None))
    return frames


def _path_to_target(start: str, lanes: dict[str, _Lane], successors: dict[str, list[str]],
                    ramp_edges: set[str], target_lane: int) -> list[str] | None:
    """Lanes from `start` up to (excluding) the first main-road lane, if it is the target."""
    stack = [[start]]
    while stack:
        path = stack.pop()
        if len(path) > 32:
            continue
        for nxt in successors.get(path[-1], []):
            lane = lanes[nxt]
            if lane.internal or lane.edge in ramp_edges:
                if nxt not in path:
                    stack.append(path + [nxt])
            elif lane.index == target_lane:
                return path
    return None


def merge_junction_extent(net_path: str | Path, ramp_edges: tuple[str, ...],
                          target_lane: int) -> tuple[float, float] | None:
    """x of the end of the last ramp lane and of the start of the target lane, or None."""
    lanes, successors, _ = read_net(Path(net_path))
    ramp_set = set(ramp_edges)
    for lane_id, lane in lanes.items():
        if lane.edge not in ramp_set:
            continue
        path = _path_to_target(lane_id, lanes, successors, ramp_set, target_lane)
        if path is None:
            continue
        last_ramp = [lid for lid in path if not lanes[lid].internal][-1]
        target = next(n for n in successors[path[-1]] if not lanes[n].internal)
        if lanes[last_ramp].shape and lanes[target].shape:
            return lanes[last_ramp].shape[-1][0], lanes[target].shape[0][0]
    return None
