"""The planner's road frame, from SUMO's own geometry: distance along the ego's route.

`RouteFrame.from_net(net, route_edges)` lays the road coordinate s [m] along the ego's
route: s = 0 at the start of its first edge, each edge's lanes over [offset, offset +
length], each junction between two route edges over its internal lanes' length (the
median of the straight-through connections'; every internal lane's positions scaled to
it, so s is continuous on every lane). A vehicle on a route lane has as s the projection
of its front bumper (SUMO's x, y) onto its own lane's shape, mapped to that lane's s; on
a straight lane this is offset + lane position, and on a road laid along +x from x = 0 it
is x itself, to the last bit (so the old straight-road episodes are unchanged).

Lanes are indexed across the route (`road lane`, right to left as SUMO counts): edge k's
lane i is road lane i + shift_k, the shifts chosen so that the connections between route
edges keep their road lane (a lane added on the right shifts the others up), the
smallest shift 0. `Road.lanes` gives each road lane the s range over which it exists
(lanes added and dropped come from the lane counts along the route).

A vehicle off the route (on a ramp, or on a road that joins it) has the s it will have
where its path joins the route, minus its remaining driving distance to that point: the
merge point s_m of the junction where it joins (the projection of SUMO's junction centre
onto the road lane it joins), reached where its path's projection first passes s_m; from
there on its own projection onto that road lane is its s. Its road lane is the one it
joins, from s_m on. A vehicle whose path never joins the route (within MAX_PATH_LANES)
has its projection onto the nearest route lane as s and no road lane (-1).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from statistics import median_high

import numpy as np

from ..tree.road import Road
from .lanegeom import _pos_fast, _pos_on, _pos_table, _segments  # noqa: F401 (_pos_on: tests)
from .net import Lane, Net, NetGeometryError, net_of, read_net  # noqa: F401 (net_of: API)

NO_LANE = -1  # road lane of a vehicle that never joins the ego's route
MAX_PATH_LANES = 64  # how far (in lanes) an off-route vehicle's path is followed
_NEVER = math.inf  # switch position of an off-route lane whose whole length lies before s_m


@dataclass(frozen=True)
class LaneFrame:
    """How one lane maps to the road frame. Route lane: s = offset_m + scale x (lane
    position of the projection). Off-route lane: s = offset_m + lane position while it is
    below switch_pos_m, else the projection onto road lane `road_lane` (join_s_m: the
    merge point from which it is on that lane; None for route lanes)."""

    offset_m: float
    scale: float
    road_lane: int
    on_route: bool
    switch_pos_m: float = 0.0
    join_s_m: float | None = None


@dataclass(frozen=True)
class Merge:
    """Where an off-route path joins the route: the junction, its merge point s_m [m],
    the road lane it joins and the s range the junction spans on the route."""

    junction: str
    s_m: float
    road_lane: int
    from_edges: tuple[str, ...]
    junction_s: tuple[float, float]


class RouteFrame:
    """Maps (lane id, lane position, x, y) to (s, road lane); see module docstring."""

    def __init__(self, net: Net, route: tuple[str, ...]):
        self.net = net
        self.route = route
        self._frames: dict[str, LaneFrame] = {}
        self._lane_chain: dict[int, list[tuple[Lane, float, float]]] = {}
        self.edge_offsets: dict[str, float] = {}
        self.edge_shifts: dict[str, int] = {}  # route edge -> road lane of its lane 0
        self.junction_spans: dict[str, tuple[float, float]] = {}  # node -> s range
        self.merge: Merge | None = None
        self._segments: dict[int | None, tuple[np.ndarray, ...]] = {}  # project()'s arrays
        self._pos_tables: dict[str, tuple[list, list]] = {}  # lane id -> _pos_table(lane)
        self._build()

    # ------------------------------------------------------------------ construction

    @classmethod
    def from_net(cls, net_path: str | Path | Net, route_edges: tuple[str, ...]) -> RouteFrame:
        net = net_path if isinstance(net_path, Net) else read_net(net_path)
        return cls(net, tuple(route_edges))

    def _build(self) -> None:
        net, route = self.net, self.route
        if not route:
            raise NetGeometryError("the ego's route has no edges")
        for edge in route:
            if edge not in net.edge_nodes:
                raise NetGeometryError(
                    f"the ego's route edge {edge!r} is not a normal edge of {net.path.name}"
                )
        shifts = self._shifts()
        offset = 0.0
        for k, edge in enumerate(route):
            self.edge_offsets[edge] = offset
            self.edge_shifts[edge] = shifts[k]
            length = 0.0
            for lane_id in net.edges[edge]:
                lane = net.lanes[lane_id]
                self._add_route_lane(lane, offset, 1.0, lane.index + shifts[k])
                length = max(length, lane.length_m)
            end = offset + length
            if k + 1 < len(route):
                span = self._junction(edge, route[k + 1], end, shifts[k], shifts[k + 1])
                self.junction_spans[net.edge_nodes[edge][1]] = (end, end + span)
                offset = end + span
            else:
                offset = end
        self.length_m = offset

    def _shifts(self) -> list[int]:
        """Road lane of lane 0 of each route edge (module docstring): between two route
        edges, the offset d (edge b's lane j continues edge a's lane j + d) that puts
        the lanes' ends and starts closest together (lanes added or dropped on either
        side keep the others' indices), among the offsets the connections use."""
        net, route = self.net, self.route
        shifts = [0]
        for a, b in zip(route, route[1:]):
            diffs = {
                c.from_lane - c.to_lane
                for c in net.connections
                if c.from_edge == a and c.to_edge == b
            }
            if not diffs:
                raise NetGeometryError(
                    f"the ego's route goes from edge {a!r} to {b!r}, but "
                    f"{net.path.name} has no connection between them"
                )
            shifts.append(
                shifts[-1] + min(sorted(diffs), key=lambda d: (self._misalignment(a, b, d), abs(d)))
            )
        low = min(shifts)
        return [s - low for s in shifts]

    def _misalignment(self, a: str, b: str, d: int) -> float:
        """Mean distance from the end of a's lane j + d to the start of b's lane j."""
        ends = [self.net.lanes[i].shape[-1] for i in self.net.edges[a]]
        starts = [self.net.lanes[i].shape[0] for i in self.net.edges[b]]
        pairs = [(ends[j + d], starts[j]) for j in range(len(starts)) if 0 <= j + d < len(ends)]
        if not pairs:
            return math.inf
        return sum(math.dist(e, s) for e, s in pairs) / len(pairs)

    def _junction(self, a: str, b: str, start: float, shift_a: int, shift_b: int) -> float:
        """Lay the internal lanes between route edges a and b from s = start; their span."""
        net = self.net
        conns = [c for c in net.connections if c.from_edge == a and c.to_edge == b]
        chains = [(c, net.via_chain(c)) for c in conns]
        lengths = [sum(net.lanes[i].length_m for i in chain) for _, chain in chains]
        straight = [
            n for (c, _), n in zip(chains, lengths) if c.from_lane + shift_a == c.to_lane + shift_b
        ]
        span = median_high(straight or lengths) if lengths else 0.0
        for (c, chain), total in zip(chains, lengths):
            scale = span / total if total > 0 else 1.0
            at = start
            for lane_id in chain:
                lane = net.lanes[lane_id]
                if lane_id not in self._frames:
                    self._add_route_lane(lane, at, scale, c.to_lane + shift_b)
                at += lane.length_m * scale
        return span

    def _add_route_lane(self, lane: Lane, offset: float, scale: float, road_lane: int) -> None:
        self._frames[lane.id] = LaneFrame(offset, scale, road_lane, True)
        self._lane_chain.setdefault(road_lane, []).append((lane, offset, scale))

    # ------------------------------------------------------------------ lookups

    @property
    def n_lanes(self) -> int:
        return max(self._lane_chain) + 1

    def frame(self, lane_id: str) -> LaneFrame:
        frame = self._frames.get(lane_id)
        if frame is None:
            frame = self._frames[lane_id] = self._off_route(lane_id)
        return frame

    def position_m(self, lane_id: str, lane_pos_m: float, x_m: float, y_m: float) -> float:
        """The road coordinate s of a vehicle's front bumper [m]."""
        frame = self.frame(lane_id)
        if frame.on_route:
            table = self._pos_tables.get(lane_id)
            if table is None:
                table = self._pos_tables[lane_id] = _pos_table(self.net.lanes[lane_id])
            return float(frame.offset_m + frame.scale * _pos_fast(table, lane_pos_m, x_m, y_m))
        if lane_pos_m < frame.switch_pos_m:
            return float(frame.offset_m + lane_pos_m)
        return self.project(x_m, y_m, frame.road_lane)

    def edge_lane_index(self, edge: str, road_lane: int) -> int:
        """SUMO's lane index on `edge` of road lane `road_lane` (an internal edge: that of
        the route edge after its junction)."""
        if edge not in self.edge_shifts:
            lane = self.net.edges.get(edge, [None])[0]
            later = (
                [e for e in self.route if self.edge_offsets[e] >= self.frame(lane).offset_m]
                if lane in self._frames
                else []
            )
            edge = later[0] if later else self.route[-1]
        return road_lane - self.edge_shifts[edge]

    def road_lane(self, lane_id: str) -> int:
        """The road lane a lane is, or joins; NO_LANE for one that never joins the route."""
        return self.frame(lane_id).road_lane

    def join_s_m(self, lane_id: str) -> float | None:
        """Off-route lane: the merge point from which its vehicles are on their road lane."""
        return self.frame(lane_id).join_s_m

    def project(self, x_m: float, y_m: float, road_lane: int | None = None) -> float:
        """s of a world point: its projection onto the nearest route lane of `road_lane`
        (any road lane if None or NO_LANE)."""
        key = road_lane if road_lane is not None and road_lane in self._lane_chain else None
        chain = self._segments.get(key)
        if chain is None:
            chain = self._segments[key] = _segments(
                self._lane_chain[key]
                if key is not None
                else [x for r in sorted(self._lane_chain) for x in self._lane_chain[r]]
            )
        ax, ay, ux, uy, seg, s0, per_m = chain
        along = np.minimum(seg, np.maximum(0.0, (x_m - ax) * ux + (y_m - ay) * uy))
        d2 = (x_m - (ax + along * ux)) ** 2 + (y_m - (ay + along * uy)) ** 2
        i = int(np.argmin(d2))
        return float(s0[i] + per_m[i] * along[i])

    def lane_point(self, road_lane: int, s_m: float) -> tuple[float, float] | None:
        """World x, y of road coordinate s on road lane `road_lane` (None off the lane)."""
        for lane, offset, scale in self._lane_chain.get(road_lane, []):
            pos = (s_m - offset) / scale
            if 0.0 <= pos <= lane.length_m:
                return lane.point_at(pos)
        return None

    def lane_points(self, road_lane: int, s_m: np.ndarray) -> np.ndarray:
        """`lane_point` of each s [n] at once: world x, y [n, 2], NaN off the lane."""
        out = np.full((len(s_m), 2), np.nan)
        todo = np.ones(len(s_m), dtype=bool)
        for lane, offset, scale in self._lane_chain.get(road_lane, []):
            pos = (s_m - offset) / scale
            hit = todo & (pos >= 0.0) & (pos <= lane.length_m)
            if hit.any():
                out[hit] = lane.points_at(pos[hit])
                todo &= ~hit
        return out

    def road(self) -> Road:
        """The planner's Road: each road lane over the s it spans on the route's normal
        edges (first to last; a gap between is not modelled), and the merge, if any."""
        extents = []
        for r in range(self.n_lanes):
            spans = [
                (o, o + s * lane.length_m)
                for lane, o, s in self._lane_chain.get(r, [])
                if not lane.internal
            ]
            extents.append(
                (min(a for a, _ in spans), max(b for _, b in spans)) if spans else (0.0, 1e-3)
            )
        merge = self.merge
        return Road(tuple(extents), merge.s_m if merge else None, merge.road_lane if merge else 0)

    # ------------------------------------------------------------------ off the route

    def _off_route(self, lane_id: str) -> LaneFrame:
        """Frame of a lane not on the route: follow its path to where it joins."""
        net = self.net
        if lane_id not in net.lanes:
            raise NetGeometryError(f"lane {lane_id!r} is not in {net.path.name}")
        path = self._path_to_route(lane_id)
        if path is None:
            return LaneFrame(0.0, 1.0, NO_LANE, False, 0.0, None)
        join_lane = path[-1]
        join = self.frame(join_lane)
        merge = self.merge_of(path)
        s_m = float(merge.s_m)
        # the first point of the path (before the route lane) whose projection passes s_m
        switch = None
        for i, step in enumerate(path[:-1]):
            lane = net.lanes[step]
            cross = self._crossing(lane, s_m, join.road_lane)
            if cross is not None:
                switch = (i, cross)
                break
        if switch is None:
            # never passes s_m before the route lane: join where it enters it
            remaining = sum(net.lanes[p].length_m for p in path[:-1])
            start = self.position_m(join_lane, 0.0, *net.lanes[join_lane].point_at(0.0))
            return LaneFrame(start - remaining, 1.0, join.road_lane, False, _NEVER, s_m)
        index, cross = switch
        if index == 0:  # the lane itself passes s_m
            return LaneFrame(s_m - cross, 1.0, join.road_lane, False, cross, s_m)
        rest = cross + sum(net.lanes[p].length_m for p in path[:index])
        return LaneFrame(s_m - rest, 1.0, join.road_lane, False, _NEVER, s_m)

    def _path_to_route(self, start: str) -> list[str] | None:
        """Lanes from `start` up to and including the first route lane (breadth first)."""
        frontier = [[start]]
        seen = {start}
        while frontier:
            nxt_frontier = []
            for path in frontier:
                if len(path) > MAX_PATH_LANES:
                    continue
                for nxt in self.net.successors.get(path[-1], []):
                    if nxt in self._frames and self._frames[nxt].on_route:
                        return path + [nxt]
                    if nxt not in seen:
                        seen.add(nxt)
                        nxt_frontier.append(path + [nxt])
            frontier = nxt_frontier
        return None

    def merge_of(self, path: list[str]) -> Merge:
        """The merge of a path that joins the route (its last lane a route lane): the
        junction the path passes last before the route lane."""
        net = self.net
        join = self._frames[path[-1]]
        node = None
        for step in reversed(path[:-1]):
            lane = net.lanes[step]
            node = (
                net.junction_of.get(step)
                if lane.internal
                else net.edge_nodes.get(lane.edge, (None, None))[1]
            )
            if node is not None:
                break
        junction = net.junctions.get(node) if node is not None else None
        edges = tuple(
            dict.fromkeys(net.lanes[p].edge for p in path[:-1] if not net.lanes[p].internal)
        )
        if junction is None or not math.isfinite(junction.x_m):
            start = self.position_m(path[-1], 0.0, *net.lanes[path[-1]].point_at(0.0))
            return Merge(node or "", float(start), join.road_lane, edges, (start, start))
        assert node is not None  # a junction was found by its node's id
        s_m = float(self.project(junction.x_m, junction.y_m, join.road_lane))
        span = self.junction_spans.get(node, (s_m, s_m))
        return Merge(node, s_m, join.road_lane, edges, span)

    def merge_from(self, edges: tuple[str, ...]) -> Merge | None:
        """The merge of a vehicle driving `edges` (its route): where its route first
        reaches an edge of the ego's route, from the lane of the edge before; None if its
        route starts on the ego's route or never reaches it."""
        on = [i for i, e in enumerate(edges) if e in self.edge_offsets]
        if not on or on[0] == 0:
            return None
        return self.merge_after(edges[on[0] - 1], edges[on[0]])

    def merge_after(self, feeder: str, join_edge: str | None = None) -> Merge:
        """The merge of the paths from edge `feeder` into the ego's route (into
        `join_edge`, if given)."""
        for lane_id in self.net.edges.get(feeder, []):
            path = self._path_to_route(lane_id)
            if path is not None and join_edge in (None, self.net.lanes[path[-1]].edge):
                return self.merge_of(path)
        raise NetGeometryError(
            f"edge {feeder!r} has no connection into the ego's route "
            f"{'edge ' + repr(join_edge) if join_edge else ''} in "
            f"{self.net.path.name}"
        )

    def _crossing(self, lane: Lane, s_m: float, road_lane: int) -> float | None:
        """Lane position where the lane's shape, projected onto the road lane, first
        reaches s_m (None if it never does)."""
        prev_pos, prev_s = None, None
        for k, (x, y) in enumerate(lane.shape):
            s = self.project(float(x), float(y), road_lane)
            if s >= s_m:
                if prev_pos is None or prev_s is None:  # (set together: the first point)
                    return 0.0
                frac = (s_m - prev_s) / (s - prev_s) if s > prev_s else 1.0
                if frac >= 1.0:
                    return float(lane.cum_m[k])
                return prev_pos + frac * (float(lane.cum_m[k]) - prev_pos)
            prev_pos, prev_s = float(lane.cum_m[k]), s
        return None

    def set_merge(self, merge: Merge | None) -> None:
        self.merge = merge
