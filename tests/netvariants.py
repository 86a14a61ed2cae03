"""Variants of a shipped scenario's network, built with the eclipse-sumo wheel's netconvert
from its plain sources (the tests of "any SUMO network", tests/cosim/test_any_network.py).

A variant copies the scenario folder, edits its .nod.xml / .edg.xml / .con.xml / .rou.xml
and drops the .net.xml and .sumocfg, so that the loader builds the net as it does for a
user's plain XML:
- `transform`: every node and shape point through a map of the plane (a rotation and a
  shift; `bend`: the road laid on a circle of radius R, which keeps distances along the
  x axis and turns offsets from it into radial ones); straight edges are densified first
  so that a bent one stays an arc;
- `split`: a straight edge cut into several at given distances from its start, with the
  routes, departPos and stops of the vehicles on it moved onto the pieces;
- `add_lane`: a stretch of an edge with one more lane on the left (added, then dropped).
Vehicles departing off the ego's route (the merger on its ramp) keep the road coordinate
they had (`keep_start`): a bent ramp is longer or shorter than the straight one, and the
equivalence is of the same driving geometry, not of the same ramp length.
"""

from __future__ import annotations

import math
import shutil
import xml.etree.ElementTree as ET
from pathlib import Path
from typing import Callable

DENSIFY_M = 10.0  # shape points this far apart on a straight edge before a bend [m]


def copy_plain(name: str, library: Path, dest: Path) -> Path:
    """The scenario folder with its built net and .sumocfg removed (the loader rebuilds)."""
    folder = dest / name
    shutil.copytree(library / name, folder)
    for p in list(folder.glob("*.net.xml")) + list(folder.glob("*.sumocfg")):
        p.unlink()
    toml = folder / "scenario.toml"
    toml.write_text(
        "\n".join(line for line in toml.read_text().splitlines() if not line.startswith("sumocfg"))
        + "\n"
    )
    return folder


def _one(folder: Path, suffix: str) -> Path | None:
    found = sorted(folder.glob(f"*{suffix}"))
    return found[0] if found else None


def _points(text: str) -> list[tuple[float, float]]:
    return [tuple(float(v) for v in pair.split(",")[:2]) for pair in text.split()]


def _text(points) -> str:
    return " ".join(f"{x:.4f},{y:.4f}" for x, y in points)


def _write(path: Path, root: ET.Element) -> None:
    ET.ElementTree(root).write(path, encoding="UTF-8", xml_declaration=True)


def rotation(angle_deg: float, shift=(0.0, 0.0)) -> Callable:
    c, s = math.cos(math.radians(angle_deg)), math.sin(math.radians(angle_deg))
    return lambda x, y: (c * x - s * y + shift[0], s * x + c * y + shift[1])


def bend(radius_m: float) -> Callable:
    """The x axis onto a circle of radius R curving left from the origin: arc length along
    it is x, an offset y from it becomes the radial offset (R - y)."""
    return lambda x, y: (
        (radius_m - y) * math.sin(x / radius_m),
        radius_m - (radius_m - y) * math.cos(x / radius_m),
    )


def transform(folder: Path, fn: Callable, densify: bool = False) -> None:
    nod, edg = _one(folder, ".nod.xml"), _one(folder, ".edg.xml")
    nodes = ET.parse(nod).getroot()
    where = {}
    for node in nodes.iter("node"):
        x, y = float(node.get("x")), float(node.get("y"))
        where[node.get("id")] = (x, y)
        nx, ny = fn(x, y)
        node.set("x", f"{nx:.4f}")
        node.set("y", f"{ny:.4f}")
    edges = ET.parse(edg).getroot()
    for edge in edges.iter("edge"):
        pts = (
            _points(edge.get("shape"))
            if edge.get("shape")
            else [where[edge.get("from")], where[edge.get("to")]]
        )
        if densify:
            dense = [pts[0]]
            for (x0, y0), (x1, y1) in zip(pts, pts[1:]):
                n = max(1, int(math.hypot(x1 - x0, y1 - y0) // DENSIFY_M))
                dense += [(x0 + (x1 - x0) * k / n, y0 + (y1 - y0) * k / n) for k in range(1, n + 1)]
            pts = dense
        if edge.get("shape") or densify:
            edge.set("shape", _text(fn(x, y) for x, y in pts))
    _write(nod, nodes)
    _write(edg, edges)


def split(folder: Path, edge_id: str, at_m: list[float]) -> list[str]:
    """Cut straight edge `edge_id` at the given distances from its start; the pieces'
    ids. Routes, vehicles, stops and connections follow."""
    nod, edg, con = _one(folder, ".nod.xml"), _one(folder, ".edg.xml"), _one(folder, ".con.xml")
    nodes = ET.parse(nod).getroot()
    edges = ET.parse(edg).getroot()
    edge = next(e for e in edges.iter("edge") if e.get("id") == edge_id)
    xy = {n.get("id"): (float(n.get("x")), float(n.get("y"))) for n in nodes.iter("node")}
    (x0, y0), (x1, y1) = xy[edge.get("from")], xy[edge.get("to")]
    length = math.hypot(x1 - x0, y1 - y0)
    cuts = [0.0] + list(at_m) + [length]
    ids = [f"{edge_id}_{chr(97 + k)}" for k in range(len(cuts) - 1)]
    ends = [edge.get("from")] + [f"{edge_id}_cut{k}" for k in range(len(at_m))] + [edge.get("to")]
    for k, d in enumerate(at_m):
        ET.SubElement(
            nodes,
            "node",
            {
                "id": ends[k + 1],
                "type": "priority",
                "x": f"{x0 + (x1 - x0) * d / length:.4f}",
                "y": f"{y0 + (y1 - y0) * d / length:.4f}",
            },
        )
    index = list(edges).index(edge)
    edges.remove(edge)
    for k, piece in enumerate(ids):
        attrs = {**edge.attrib, "id": piece, "from": ends[k], "to": ends[k + 1]}
        edges.insert(index + k, ET.Element("edge", attrs))
    _write(nod, nodes)
    _write(edg, edges)
    if con is not None:
        root = ET.parse(con).getroot()
        for c in root.iter("connection"):
            if c.get("from") == edge_id:
                c.set("from", ids[-1])
            if c.get("to") == edge_id:
                c.set("to", ids[0])
        _write(con, root)
    for rou in folder.glob("*.rou.xml"):
        _split_routes(rou, edge_id, ids, cuts)
    return ids


def _split_routes(path: Path, edge_id: str, ids: list[str], cuts: list[float]) -> None:
    root = ET.parse(path).getroot()
    routes = {}
    for r in root.iter("route"):
        edges = r.get("edges").split()
        if edge_id in edges:
            i = edges.index(edge_id)
            r.set("edges", " ".join(edges[:i] + ids + edges[i + 1 :]))
        routes[r.get("id")] = r
    added = []
    for v in list(root.iter("vehicle")):
        route = routes.get(v.get("route"))
        pos = v.get("departPos")
        if route is None or pos is None or route.get("edges").split()[0] != ids[0]:
            continue
        try:
            p = float(pos)
        except ValueError:
            continue
        k = max(i for i in range(len(ids)) if cuts[i] <= p)
        if k > 0:
            edges = route.get("edges").split()
            rid = f"{route.get('id')}@{ids[k]}"
            if rid not in routes:
                routes[rid] = ET.Element("route", {"id": rid, "edges": " ".join(edges[k:])})
                added.append(routes[rid])
            v.set("route", rid)
            v.set("departPos", repr(round(p - cuts[k], 4)))
        for stop in v.iter("stop"):
            lane, end = stop.get("lane"), float(stop.get("endPos"))
            if lane.startswith(edge_id + "_"):
                j = max(i for i in range(len(ids)) if cuts[i] <= end)
                stop.set("lane", f"{ids[j]}_{lane.rsplit('_', 1)[1]}")
                stop.set("endPos", repr(round(end - cuts[j], 4)))
    first = next(i for i, e in enumerate(root) if e.tag in ("vehicle", "flow"))
    for k, r in enumerate(added):
        root.insert(first + k, r)
    _write(path, root)


LANE_WIDTH_M = 3.2  # SUMO's default lane width [m]


def add_lane(
    folder: Path, edge_id: str, from_m: float, to_m: float, side: str = "left"
) -> list[str]:
    """One more lane over [from_m, to_m] of straight edge `edge_id` (split there), on the
    left or the right. SUMO lays an edge's lanes to the right of the line between its
    nodes (spreadType "right"), so a lane added on the left moves that line one lane
    width to the left over the stretch."""
    ids = split(folder, edge_id, [from_m, to_m])
    edg, nod = _one(folder, ".edg.xml"), _one(folder, ".nod.xml")
    edges = ET.parse(edg).getroot()
    xy = {
        n.get("id"): (float(n.get("x")), float(n.get("y")))
        for n in ET.parse(nod).getroot().iter("node")
    }
    for e in edges.iter("edge"):
        if e.get("id") == ids[1]:
            e.set("numLanes", str(int(e.get("numLanes")) + 1))
            if side == "left":
                (x0, y0), (x1, y1) = xy[e.get("from")], xy[e.get("to")]
                n = math.hypot(x1 - x0, y1 - y0)
                lx, ly = -(y1 - y0) / n * LANE_WIDTH_M, (x1 - x0) / n * LANE_WIDTH_M
                e.set("shape", _text([(x0 + lx, y0 + ly), (x1 + lx, y1 + ly)]))
    _write(edg, edges)
    lanes = int(next(e for e in edges.iter("edge") if e.get("id") == ids[0]).get("numLanes"))
    _straight_connections(folder, ids, lanes, side)
    return ids


def _straight_connections(folder: Path, ids: list[str], lanes: int, side: str) -> None:
    """The lanes continue straight through both cuts (netconvert would otherwise guess
    which lane the added one splits from and merges into); the added lane starts from
    and ends into its neighbour."""
    con = _one(folder, ".con.xml")
    if con is None:
        con = folder / f"{folder.name}.con.xml"
        root = ET.Element("connections")
    else:
        root = ET.parse(con).getroot()
    added = lanes if side == "left" else 0  # the added lane's index on the middle piece
    shift = 0 if side == "left" else 1
    for i in range(lanes):
        for a, b, fa, tb in ((ids[0], ids[1], i, i + shift), (ids[1], ids[2], i + shift, i)):
            ET.SubElement(
                root, "connection", {"from": a, "to": b, "fromLane": str(fa), "toLane": str(tb)}
            )
    near = lanes - 1 if side == "left" else 0  # the outer lane next to the added one
    ET.SubElement(
        root,
        "connection",
        {"from": ids[0], "to": ids[1], "fromLane": str(near), "toLane": str(added)},
    )
    ET.SubElement(
        root,
        "connection",
        {"from": ids[1], "to": ids[2], "fromLane": str(added), "toLane": str(near)},
    )
    _write(con, root)


def keep_start(folder: Path, original) -> None:
    """Move every vehicle so that its road coordinate at departure (and that of its
    stops) is the one it has in `original` (a Scenario): a bent ramp is longer or
    shorter than the straight one, and the pieces of a split edge start where
    netconvert's junctions end, not at the cut."""
    from raqmdp.cosim.scenario import load_scenario
    from raqmdp.cosim.scenario_files import vehicle_routes

    variant = load_scenario(folder)
    before, after = original.frame(), variant.frame()
    starts = {}
    for rou in original.routes:
        for v in ET.parse(rou).getroot().iter("vehicle"):
            edges = vehicle_routes(original.routes).get(v.get("id"))
            if edges and v.get("departPos") not in (None, "0"):
                lane = f"{edges[0]}_{v.get('departLane', '0')}"
                starts[v.get("id")] = _s(before, lane, float(v.get("departPos")))
    routes = vehicle_routes(variant.routes)
    for rou in variant.routes:
        root = ET.parse(rou).getroot()
        for v in root.iter("vehicle"):
            vid = v.get("id")
            if vid not in starts or vid not in routes:
                continue
            lane = f"{routes[vid][0]}_{v.get('departLane', '0')}"
            pos = float(v.get("departPos"))
            delta = starts[vid] - _s(after, lane, pos)
            v.set("departPos", repr(round(float(pos + delta), 4)))
            for stop in v.iter("stop"):
                stop.set("endPos", repr(round(float(stop.get("endPos")) + float(delta), 4)))
        _write(rou, root)


def _s(frame, lane: str, pos: float) -> float:
    """Road coordinate of lane position pos (on the route or before its crossing)."""
    f = frame.frame(lane)
    return float(f.offset_m + (f.scale * pos if f.on_route else pos))
