"""A SUMO network as the road frame needs it: lanes with their shapes and lengths, the
connections between lanes (through internal lanes), edges and junctions.

Read once per network from the .net.xml with xml.etree: no libsumo (the scenario loader
checks a network before SUMO starts) and no sumolib (its net reader builds every object of
the network, far more than this needs, and its lane lengths are the same attributes read
here). Geometry helpers project a point onto a lane's shape and walk a shape by arc
length; a lane's `length_m` may differ from its shape's geometric length (SUMO scales
lane positions to the shape), so every arc is scaled by `length_m / shape length`.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .file_stamps import StampedCache, stamps


class NetGeometryError(ValueError):
    """The network does not fit the road frame (raised with a message for the user)."""


@dataclass(frozen=True)
class Lane:
    """One lane of the net. shape: (P, 2) world x, y [m]; cum_m: (P,) arc length along
    the shape, scaled to `length_m` (cum_m[-1] == length_m)."""

    id: str
    edge: str
    index: int
    length_m: float
    shape: np.ndarray
    cum_m: np.ndarray
    internal: bool

    def project(self, x_m: float, y_m: float) -> tuple[float, float]:
        """(lane position of the point's projection onto the shape [m], squared
        distance [m^2]): the nearest segment's foot, clamped to the segment."""
        best_pos, best_d2 = 0.0, math.inf
        pts, cum = self.shape, self.cum_m
        for i in range(len(pts) - 1):
            ax, ay = float(pts[i][0]), float(pts[i][1])
            dx, dy = float(pts[i + 1][0]) - ax, float(pts[i + 1][1]) - ay
            seg = math.hypot(dx, dy)
            if seg <= 0.0:
                continue
            # the foot as a distance along the segment: on a segment along an axis this
            # is exactly the coordinate difference (no division and multiplication back)
            along = min(seg, max(0.0, (x_m - ax) * (dx / seg) + (y_m - ay) * (dy / seg)))
            fx, fy = ax + along * (dx / seg), ay + along * (dy / seg)
            d2 = (x_m - fx) ** 2 + (y_m - fy) ** 2
            if d2 < best_d2:
                best_d2 = d2
                best_pos = float(cum[i]) + along * ((cum[i + 1] - cum[i]) / seg)
        return best_pos, best_d2

    def segment_at(self, pos_m: float) -> int:
        """Index of the shape segment holding lane position pos_m."""
        i = int(np.searchsorted(self.cum_m, pos_m, side="right")) - 1
        return min(max(i, 0), len(self.shape) - 2)

    def point_at(self, pos_m: float) -> tuple[float, float]:
        """World x, y of lane position pos_m (clamped to the lane)."""
        i = self.segment_at(pos_m)
        span = self.cum_m[i + 1] - self.cum_m[i]
        t = 0.0 if span <= 0 else min(1.0, max(0.0, (pos_m - self.cum_m[i]) / span))
        a, b = self.shape[i], self.shape[i + 1]
        return float(a[0] + t * (b[0] - a[0])), float(a[1] + t * (b[1] - a[1]))

    def points_at(self, pos_m: np.ndarray) -> np.ndarray:
        """`point_at` of each lane position [n] at once, [n, 2]: the same double
        operations element by element (numpy's ufuncs fuse none), so the same bits."""
        cum, shape = self.cum_m, self.shape
        i = np.clip(np.searchsorted(cum, pos_m, side="right") - 1, 0, len(shape) - 2)
        span = cum[i + 1] - cum[i]
        flat = span <= 0
        t = np.minimum(1.0, np.maximum(0.0, (pos_m - cum[i]) / np.where(flat, 1.0, span)))
        t[flat] = 0.0
        a, b = shape[i], shape[i + 1]
        return a + t[:, None] * (b - a)


@dataclass(frozen=True)
class Connection:
    from_edge: str
    from_lane: int
    to_edge: str
    to_lane: int
    via: str | None  # the internal lane it passes through, if any


@dataclass(frozen=True)
class Junction:
    id: str
    x_m: float
    y_m: float


@dataclass
class Net:
    """lanes by id; edges: edge id -> its lane ids by index (normal edges and internal);
    edge_nodes: normal edge id -> (from node, to node); successors: lane id -> the lanes
    a vehicle reaches next (the internal lane of a connection, or its target lane)."""

    path: Path
    lanes: dict[str, Lane] = field(default_factory=dict)
    edges: dict[str, list[str]] = field(default_factory=dict)
    edge_nodes: dict[str, tuple[str, str]] = field(default_factory=dict)
    connections: list[Connection] = field(default_factory=list)
    successors: dict[str, list[str]] = field(default_factory=dict)
    junctions: dict[str, Junction] = field(default_factory=dict)
    junction_of: dict[str, str] = field(default_factory=dict)  # internal lane -> junction

    def lane(self, edge: str, index: int) -> Lane | None:
        ids = self.edges.get(edge, [])
        return self.lanes[ids[index]] if 0 <= index < len(ids) else None

    def lane_count(self, edge: str) -> int:
        return len(self.edges.get(edge, []))

    def normal_edges(self) -> list[str]:
        return list(self.edge_nodes)

    def via_chain(self, conn: Connection) -> list[str]:
        """The internal lanes a connection passes through, in driving order."""
        chain: list[str] = []
        current = conn.via
        target = f"{conn.to_edge}_{conn.to_lane}"
        while current is not None and current in self.lanes and current not in chain:
            chain.append(current)
            nxt = [n for n in self.successors.get(current, []) if n != target]
            current = nxt[0] if nxt and self.lanes[nxt[0]].internal else None
        return chain


def _parse_shape(text: str, where: str) -> np.ndarray:
    points = []
    for pair in text.split():
        parts = pair.split(",")
        try:
            points.append((float(parts[0]), float(parts[1])))
        except (ValueError, IndexError):
            raise NetGeometryError(f"{where}: shape {text!r} is not 'x,y x,y ...'") from None
    if len(points) < 2:
        raise NetGeometryError(f"{where}: shape {text!r} needs at least two points")
    return np.array(points, dtype=np.float64)


def _attr(element: ET.Element, name: str) -> str:
    """An attribute SUMO's net.xml always writes (NetGeometryError if it is missing)."""
    value = element.get(name)
    if value is None:
        raise NetGeometryError(f"{element.tag} {element.get('id')!r}: no {name!r} attribute")
    return value


def _lane(element: ET.Element, edge: str, internal: bool) -> Lane:
    lane_id = _attr(element, "id")
    shape = _parse_shape(element.get("shape", ""), f"lane {lane_id!r}")
    try:
        length = float(element.get("length", ""))  # missing: refused as a wrong one is
    except (TypeError, ValueError):
        raise NetGeometryError(
            f"lane {lane_id!r}: length {element.get('length')!r} is not a number"
        ) from None
    seg = np.hypot(np.diff(shape[:, 0]), np.diff(shape[:, 1]))
    total = float(seg.sum())
    scale = length / total if total > 0 else 1.0
    cum = np.concatenate(([0.0], np.cumsum(seg) * scale))
    cum[-1] = length
    shape.setflags(write=False)
    cum.setflags(write=False)
    return Lane(lane_id, edge, int(_attr(element, "index")), length, shape, cum, internal)


def read_net(net_path: str | Path) -> Net:
    """The network of a .net.xml (NetGeometryError for what the frame cannot use)."""
    path = Path(net_path)
    root = ET.parse(path).getroot()
    net = Net(path)
    for edge in root.iter("edge"):
        edge_id = _attr(edge, "id")
        internal = edge.get("function") == "internal"
        if edge.get("function") in ("walkingarea", "crossing"):
            continue
        lanes = sorted(
            (_lane(e, edge_id, internal) for e in edge.iter("lane")), key=lambda lane: lane.index
        )
        for lane in lanes:
            net.lanes[lane.id] = lane
        net.edges[edge_id] = [lane.id for lane in lanes]
        if not internal:
            net.edge_nodes[edge_id] = (_attr(edge, "from"), _attr(edge, "to"))
    net.successors = {lane_id: [] for lane_id in net.lanes}
    for conn in root.iter("connection"):
        c = Connection(
            _attr(conn, "from"),
            int(_attr(conn, "fromLane")),
            _attr(conn, "to"),
            int(_attr(conn, "toLane")),
            conn.get("via"),
        )
        from_lane = f"{c.from_edge}_{c.from_lane}"
        to_lane = c.via or f"{c.to_edge}_{c.to_lane}"
        if from_lane in net.successors and to_lane in net.lanes:
            net.successors[from_lane].append(to_lane)
        if not net.lanes.get(from_lane, None) or not net.lanes[from_lane].internal:
            net.connections.append(c)
    for junction in root.iter("junction"):
        junction_id = _attr(junction, "id")
        net.junctions[junction_id] = Junction(
            junction_id, float(junction.get("x", "nan")), float(junction.get("y", "nan"))
        )
        for lane_id in (junction.get("intLanes") or "").split():
            net.junction_of[lane_id] = junction_id
    return net


_CACHE = StampedCache(max_entries=16)


def net_of(net_path: str | Path) -> Net:
    """read_net, cached in the process while the file keeps its stamp (path, inode, size,
    modification and change time: `file_stamps`; a net written in the last SETTLE_S is
    read every time). A sweep's worker loads the same net for every episode. The Net is
    shared: treat it as read-only."""
    path = Path(net_path).resolve()
    net = _CACHE.get(path)
    if net is None:
        before = stamps((path,))
        net = read_net(path)
        _CACHE.put(path, (path,), before, net)
    return net
