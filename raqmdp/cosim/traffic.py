"""Generated traffic: a scenario's [traffic] table turned into vehicles in its route file.

`with_traffic(scenario, sumo_seed)` places vehicles on the lanes `traffic.lanes` of the
stretch `from_m .. to_m` at `density_per_km` vehicles per km per lane, all departing at 0
with `departPos` along the road, `departSpeed="max"` (the fastest speed SUMO finds safe,
at most the vType's desired speed) and the vType / route of the table. The vehicles go
into a copy of the route file that defines the route, sorted by depart (they depart at
0, after the file's own vehicles departing at 0), written to the raqmdp cache keyed by
its content; the user's folder is never written. A scenario without [traffic], or with
density 0 and no `alongside_lanes`, is returned unchanged.

Placement, per lane: n = round(density x length / 1000) cells of equal length
L / n >= MIN_SPACING_M; a vehicle's front in each cell, uniformly in the cell's first
L / n - MIN_SPACING_M metres, so neighbours' fronts are at least MIN_SPACING_M apart.
Cells whose vehicle would lie within `ego_clear_m` (bumper to bumper) of the EV's start
in the EV's lane are left empty, so is the cell of each `alongside_lanes` lane at the
EV; a vehicle starts there next to the EV instead (same departPos and departSpeed).
With `inflow_speed_mps` > 0 a flow per lane enters at the road's start (departPos 0,
departSpeed "max") with period 1000 / (density x inflow_speed_mps) s until the episode's
max_time_s, so the density holds behind the vehicles placed at 0 (put from_m at least
MIN_SPACING_M after the start).
Random: `numpy.random.default_rng(traffic.seed if given else the episode's SUMO seed)`,
so the same episode seed gives the same traffic.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .scenario import SCENARIO_FILE, Scenario, ScenarioError, parse_xml
from .variants import _ego_element, tree_root, with_route_file

MIN_SPACING_M = 10.0  # front to front: 5 m vehicle + 2 m minGap + 3 m [m]
ID_PREFIX = "traffic"  # generated ids: traffic.<lane>.<k>, alongside.<lane>


@dataclass(frozen=True)
class Placed:
    id: str
    lane: int
    pos_m: float  # the front bumper's road coordinate s [m] (on the ego's route)
    speed: str  # departSpeed


def _ego_start(scenario: Scenario) -> tuple[int, float, str]:
    """(road lane, road coordinate, departSpeed) of the ego's start."""
    path, _, element = _ego_element(scenario)
    try:
        lane = int(element.get("departLane", "0"))
        pos = float(element.get("departPos", "0"))
    except ValueError:
        raise ScenarioError(
            path,
            f"vehicle {scenario.ego_id!r}",
            "generated traffic needs the ego's departLane and departPos as numbers",
        ) from None
    if scenario.route:  # departLane / departPos are on the ego's first edge
        frame = scenario.frame()
        first = scenario.route[0]
        lane += frame.edge_shifts[first]
        pos += frame.edge_offsets[first]
    return lane, pos, element.get("departSpeed", "0")


def place(scenario: Scenario, seed: int) -> list[Placed]:
    """The generated vehicles of the scenario's [traffic] (module docstring)."""
    spec = scenario.traffic
    if spec is None:
        return []
    where = scenario.folder / SCENARIO_FILE
    ego_lane, ego_pos, ego_speed = _ego_start(scenario)
    rng = np.random.default_rng(spec.seed if spec.seed is not None else seed)
    length = spec.to_m - spec.from_m
    n = int(math.floor(spec.density_per_km * length / 1000.0 + 0.5))
    cell = length / n if n else math.inf
    if n and cell < MIN_SPACING_M:
        most = 1000.0 / MIN_SPACING_M
        raise ScenarioError(
            where,
            "traffic_density",
            f"{spec.density_per_km:g} vehicles per km per lane leaves "
            f"{cell:.1f} m per vehicle, less than {MIN_SPACING_M:g} m: "
            f"allowed at most {most:g}",
        )
    out: list[Placed] = []
    for lane in spec.lanes:
        fronts = (
            spec.from_m
            + np.arange(n) * cell
            + rng.random(n) * (cell - MIN_SPACING_M)
            + MIN_SPACING_M / 2
            if n
            else np.zeros(0)
        )
        for k, front in enumerate(fronts):
            front = float(round(front, 2))
            if (
                lane == ego_lane
                and -spec.ego_clear_m - 5.0 <= front - ego_pos <= spec.ego_clear_m + 5.0
            ):
                continue
            if lane in spec.alongside_lanes and abs(front - ego_pos) < MIN_SPACING_M:
                continue
            out.append(Placed(f"{ID_PREFIX}.{lane}.{k}", lane, front, "max"))
    for lane in spec.alongside_lanes:
        out.append(Placed(f"alongside.{lane}", lane, ego_pos, ego_speed))
    # front to back: SUMO checks a new vehicle against its leader and its follower, and
    # stops inserting on an edge for the step after one failure; inserted from the front,
    # a vehicle has no follower yet, so every one of them departs at 0.
    out.sort(key=lambda p: -p.pos_m)
    return out


def with_traffic(scenario: Scenario, sumo_seed: int) -> Scenario:
    """The scenario with its generated traffic in a cached copy of its route file."""
    spec = scenario.traffic
    if spec is None or (spec.density_per_km == 0.0 and not spec.alongside_lanes):
        return scenario
    placed = place(scenario, sumo_seed)
    path, tree = _route_file(scenario, spec.route)
    root = tree_root(tree)
    children = list(root)
    at = len(children)  # before the first element departing after 0
    for i, element in enumerate(children):
        depart = element.get("depart", element.get("begin"))
        try:
            late = depart is not None and float(depart) > 0.0
        except ValueError:
            late = False
        if late:
            at = i
            break
    frame = scenario.frame()
    edges = _route_edges(root, spec.route)
    elements, routes = [], {}
    for p in placed:
        route, lane, pos = _depart(frame, spec.route, edges, p)
        if route != spec.route and route not in routes:
            start = edges.index(route.rsplit("@", 1)[1])
            routes[route] = ET.Element("route", {"id": route, "edges": " ".join(edges[start:])})
        elements.append(
            ET.Element(
                "vehicle",
                {
                    "id": p.id,
                    "type": spec.vtype,
                    "route": route,
                    "depart": "0",
                    "departLane": str(lane),
                    "departPos": repr(pos),
                    "departSpeed": p.speed,
                },
            )
        )
    if spec.inflow_speed_mps > 0 and spec.density_per_km > 0:
        period = 1000.0 / (spec.density_per_km * spec.inflow_speed_mps)
        elements += [
            ET.Element(
                "flow",
                {
                    "id": f"inflow.{lane}",
                    "type": spec.vtype,
                    "route": spec.route,
                    "begin": "0",
                    "end": repr(float(scenario.episode.max_time_s)),
                    "period": repr(round(period, 6)),
                    "departLane": str(
                        frame.edge_lane_index(edges[0], lane)
                        if edges[0] in frame.edge_shifts
                        else lane
                    ),
                    "departPos": "0",
                    "departSpeed": "max",
                },
            )
            for lane in spec.lanes
        ]
    for offset, element in enumerate(elements):
        element.tail = "\n    "
        root.insert(at + offset, element)
    first_vehicle = next(
        (i for i, e in enumerate(root) if e.tag in ("vehicle", "flow", "trip")), len(root)
    )
    for offset, element in enumerate(routes.values()):  # defined before any vehicle
        element.tail = "\n    "
        root.insert(first_vehicle + offset, element)
    return with_route_file(scenario, path, tree, "traffic")


def _route_edges(root: ET.Element, route_id: str) -> list[str]:
    element = next(e for e in root if e.tag == "route" and e.get("id") == route_id)
    return (element.get("edges") or "").split()


def _depart(frame, route_id: str, edges: list[str], p: Placed) -> tuple[str, int, float]:
    """(route id, departLane, departPos) of a vehicle placed at road coordinate p.pos_m
    on road lane p.lane: on the first edge of the traffic route its own route and
    position as given (the one-edge roads of the shipped scenarios: unchanged); further
    on, a route `traffic.<route>@<edge>` starting at the edge that holds the position."""
    on = [e for e in edges if e in frame.edge_offsets]
    edge = edges[0]
    for e in on:
        if frame.edge_offsets[e] <= p.pos_m:
            edge = e
    if edge == edges[0]:
        offset = frame.edge_offsets.get(edge, 0.0)
        pos = p.pos_m - offset if offset else p.pos_m
        return (
            route_id,
            frame.edge_lane_index(edge, p.lane) if edge in frame.edge_shifts else p.lane,
            pos,
        )
    return (
        f"{ID_PREFIX}.{route_id}@{edge}",
        frame.edge_lane_index(edge, p.lane),
        float(round(p.pos_m - frame.edge_offsets[edge], 2)),
    )


def _route_file(scenario: Scenario, route_id: str) -> tuple[Path, ET.ElementTree]:
    for path in scenario.routes:
        root = parse_xml(path)
        if any(e.tag == "route" and e.get("id") == route_id for e in root):
            return path, ET.ElementTree(root)
    raise ScenarioError(
        scenario.folder / SCENARIO_FILE,
        "traffic.route",
        f"no route {route_id!r} in {[p.name for p in scenario.routes]}",
    )
