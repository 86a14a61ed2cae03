"""Scenario variants that change the SUMO XML itself, written next to the cache.

`with_ego_start_offset(scenario, offset_m)` moves the ego's `departPos` by offset_m
(positive: further ahead) in a copy of the route files, so a sweep of the start geometry
(the highway-ramp dilemma: how far the merging vehicle starts ahead of the EV) runs the
user's own XML with one attribute changed. The copy lives in the raqmdp cache, keyed by
the content; the user's folder is never written.
"""

from __future__ import annotations

import dataclasses
import hashlib
import math
import os
import xml.etree.ElementTree as ET
from pathlib import Path

from .scenario import Scenario, ScenarioError, parse_xml
from .scenario_files import cache_root as _cache_root


def tree_root(tree: ET.ElementTree) -> ET.Element:
    """The root of a route file's tree (every tree here is read from a file: it has one)."""
    root = tree.getroot()
    assert root is not None
    return root


def _ego_element(scenario: Scenario) -> tuple[Path, ET.ElementTree, ET.Element]:
    for path in scenario.routes:
        root = parse_xml(path)
        tree = ET.ElementTree(root)
        for element in root.iter("vehicle"):
            if element.get("id") == scenario.ego_id:
                return path, tree, element
    raise ScenarioError(
        scenario.routes[0] if scenario.routes else scenario.sumocfg,
        "vehicle.id",
        f"the ego {scenario.ego_id!r} is not in the routes",
    )


def ego_depart_pos(scenario: Scenario) -> float:
    path, _, element = _ego_element(scenario)
    try:
        return float(element.get("departPos", "0"))
    except ValueError:
        raise ScenarioError(
            path, "departPos", "the ego's departPos must be a number of metres to offset it"
        ) from None


def with_ego_start_offset(scenario: Scenario, offset_m: float) -> Scenario:
    """The scenario with the ego departing offset_m further along its first edge."""
    if not math.isfinite(offset_m):
        raise ValueError(f"ego_start_offset_m = {offset_m!r}: must be a finite number")
    if offset_m == 0.0:
        return scenario
    path, tree, element = _ego_element(scenario)
    base = ego_depart_pos(scenario)
    new_pos = base + offset_m
    if new_pos < 0:
        raise ValueError(
            f"ego_start_offset_m = {offset_m}: the ego's departPos would be "
            f"{new_pos:g} m (< 0) in {path}"
        )
    element.set("departPos", repr(round(new_pos, 6)))
    return with_route_file(
        scenario,
        path,
        tree,
        "variants",
        description=f"{scenario.description} (ego start {offset_m:+g} m)",
    )


def with_route_file(
    scenario: Scenario, path: Path, tree: ET.ElementTree, kind: str, **changes
) -> Scenario:
    """The scenario with route file `path` replaced by `tree`, written with a .sumocfg of
    its own into the raqmdp cache (<cache>/<kind>/<hash of path and text>/), never into
    the user's folder; `changes` are further Scenario fields to replace."""
    text = '<?xml version="1.0" encoding="UTF-8"?>\n' + ET.tostring(
        tree_root(tree), encoding="unicode"
    )
    digest = hashlib.sha256((str(path) + text).encode()).hexdigest()[:16]
    folder = _cache_root() / kind / digest
    folder.mkdir(parents=True, exist_ok=True)
    routes = tuple(folder / p.name if p == path else p for p in scenario.routes)
    _write_atomic(folder / path.name, text)
    cfg = folder / scenario.sumocfg.name
    _write_atomic(cfg, _sumocfg(scenario.net, routes, scenario.additional))
    return dataclasses.replace(scenario, sumocfg=cfg, routes=routes, **changes)


def _sumocfg(net: Path, routes: tuple[Path, ...], additional: tuple[Path, ...] = ()) -> str:
    extra = (
        f'    <additional-files value="{",".join(str(a) for a in additional)}"/>\n'
        if additional
        else ""
    )
    return (
        '<?xml version="1.0" encoding="UTF-8"?>\n<configuration>\n  <input>\n'
        f'    <net-file value="{net.resolve()}"/>\n'
        f'    <route-files value="{",".join(str(r.resolve()) for r in routes)}"/>\n'
        f"{extra}  </input>\n</configuration>\n"
    )


def _write_atomic(path: Path, text: str) -> None:
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    tmp.write_text(text)
    os.replace(tmp, path)
