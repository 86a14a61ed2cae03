"""Scenarios: a folder of SUMO XML plus one scenario.toml, loaded and validated before SUMO.

A scenario folder holds either a .sumocfg (with its net and route files) or plain
.nod.xml / .edg.xml (/ .con.xml) sources and .rou.xml files; for the latter the loader runs
the eclipse-sumo wheel's netconvert into a cache directory and writes a .sumocfg there.
`scenario.toml` names the ego, the objects of interest, the merge (ramp scenarios), the
sensor model, the episode limits, the default action space ([planner] actions) and the
generated traffic ([traffic], raqmdp.cosim.traffic) (docs/scenarios.md). What a kind
allows and needs is its registered object's (raqmdp.cosim.kinds). Every problem found raises
`ScenarioError` naming the file, the field and what is allowed; nothing here starts SUMO.
"""

from __future__ import annotations

import dataclasses
import hashlib
import importlib.resources
import logging
import math
import os
import subprocess
import tempfile
import tomllib
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Mapping

from .kinds import KINDS as KIND_REGISTRY
from .roadframe import NetGeometryError, RoadFrame, merge_junction_extent, read_net

logger = logging.getLogger(__name__)

SCENARIO_FILE = "scenario.toml"
KINDS = tuple(KIND_REGISTRY)  # raqmdp.cosim.kinds: one registered object per kind
ROLES = tuple(dict.fromkeys(r for k in KIND_REGISTRY.values() for r in k.roles))
ACTION_SPACES = ("lane-keep", "lane-change")  # [planner] actions: the default action space
NETCONVERT_OPTIONS = ("--offset.disable-normalization", "true")  # keep x as in .nod.xml
_MERGE_TOLERANCE_M = 0.5  # how far x_m may lie outside the merge junction's x extent


class ScenarioError(ValueError):
    """A scenario problem: `path` (file), `field` (what in it) and `message` (what to do)."""

    def __init__(self, path: str | Path, field: str, message: str):
        super().__init__(str(path), field, message)
        self.path = str(path)
        self.field = field
        self.message = message

    def __str__(self) -> str:
        return f"{self.path}: {self.field}: {self.message}"


@dataclass(frozen=True)
class ObjectOfInterest:
    id: str
    role: str  # one of ROLES


@dataclass(frozen=True)
class MergeSpec:
    node: str  # SUMO junction id of the merge
    x_m: float  # merge point, road coordinate [m]
    ramp_edges: tuple[str, ...]  # ramp edges, upstream to downstream
    target_lane: int  # main-road lane index the ramp merges into


@dataclass(frozen=True)
class EpisodeSpec:
    max_time_s: float  # horizon of an episode [s]
    end_after_merge_s: float | None = None  # ramp: stop this long after the merge [s]
    end_x_m: float | None = None  # highway: stop when the EV's front reaches this x [m]


@dataclass(frozen=True)
class TrafficSpec:
    """[traffic]: vehicles generated at episode start (raqmdp.cosim.traffic).

    density_per_km: vehicles per km per lane (0: none; the `traffic_density` key
    overrides it); lanes: the main-road lanes filled; from_m / to_m: the stretch of road
    coordinate they are placed on [m]; vtype: the vType (or vTypeDistribution) id of the
    route files they use; route: the route id; ego_clear_m: no vehicle this close (bumper
    to bumper) to the EV's start in the EV's lane [m]; alongside_lanes: lanes in which a
    vehicle starts next to the EV (same position and speed); seed: None = the episode's
    SUMO seed, else this fixed seed; inflow_speed_mps: > 0 adds a flow per lane from the
    road's start keeping the density at that speed (period 1000 / (density x speed) s),
    0 none.
    """

    density_per_km: float
    lanes: tuple[int, ...]
    from_m: float
    to_m: float
    vtype: str
    route: str
    ego_clear_m: float = 50.0
    alongside_lanes: tuple[int, ...] = ()
    seed: int | None = None
    inflow_speed_mps: float = 0.0


SENSOR_DEFAULTS: dict[str, float] = {  # as raqmdp.perception (docs/sensor_model.md)
    "range_m": math.inf,  # required in scenario.toml; the default serves overrides only
    "detection_width_m": 3.0,
    "position_noise_m": 0.0,
    "visible_from_m": -math.inf,
    "speed_bias_std_mps": 0.0,
    "speed_bias_final_std_mps": 0.0,
    "speed_noise_decay_s": math.inf,
    "speed_bias_corr_s": 2.0,
    "speed_white_std_mps": 0.0,
    "tracking_range_m": math.inf,
}
_SENSOR_RULES = {  # field -> (check, what is allowed)
    "range_m": (lambda v: v > 0, 'a number > 0 or "inf"'),
    "detection_width_m": (lambda v: math.isfinite(v) and v > 0, "a finite number > 0"),
    "position_noise_m": (lambda v: math.isfinite(v) and v >= 0, "a finite number >= 0"),
    "visible_from_m": (lambda v: v < math.inf, 'a number or "-inf"'),
    "speed_bias_std_mps": (lambda v: math.isfinite(v) and v >= 0, "a finite number >= 0"),
    "speed_bias_final_std_mps": (lambda v: math.isfinite(v) and v >= 0,
                                 "a finite number >= 0"),
    "speed_noise_decay_s": (lambda v: v > 0, 'a number > 0 or "inf"'),
    "speed_bias_corr_s": (lambda v: math.isfinite(v) and v > 0, "a finite number > 0"),
    "speed_white_std_mps": (lambda v: math.isfinite(v) and v >= 0, "a finite number >= 0"),
    "tracking_range_m": (lambda v: v > 0, 'a number > 0 or "inf"'),
}


@dataclass(frozen=True)
class Scenario:
    name: str
    folder: Path
    sumocfg: Path  # the folder's .sumocfg, or the one written next to a netconvert build
    net: Path
    routes: tuple[Path, ...]
    kind: str  # one of KINDS
    ego_id: str
    objects: tuple[ObjectOfInterest, ...]
    merge: MergeSpec | None
    sensor: Mapping[str, float]  # the [sensor] fields, floats (+-inf allowed)
    episode: EpisodeSpec
    description: str = ""
    actions: str = "lane-keep"  # [planner] actions: one of ACTION_SPACES
    traffic: TrafficSpec | None = None  # [traffic]: generated vehicles, or none
    lanes: int = 1  # lanes of the main road (the most of any main-road edge)

    def object_with_role(self, role: str) -> ObjectOfInterest | None:
        return next((obj for obj in self.objects if obj.role == role), None)


def scenarios_dir() -> Path:
    """The scenario library: $RAQMDP_SCENARIOS_DIR, else the copy installed with the
    package (raqmdp/sumo_scenarios/ in a wheel), else the source tree's sumo_scenarios/
    (a checkout, installed editable or not)."""
    override = os.environ.get("RAQMDP_SCENARIOS_DIR")
    if override:
        return Path(override)
    installed = importlib.resources.files("raqmdp") / "sumo_scenarios"
    if installed.is_dir():
        return Path(str(installed))
    return Path(__file__).resolve().parents[2] / "sumo_scenarios"


def load_scenario(name_or_path: str | Path) -> Scenario:
    """Load and validate a scenario: a folder name under `scenarios_dir()` or a folder path."""
    folder = _find_folder(name_or_path)
    toml_path = folder / SCENARIO_FILE
    config = _read_toml(toml_path)
    _reject_unknown(toml_path, "", config, {"scenario", "ego", "objects", "merge", "sensor",
                                            "episode", "planner", "traffic",
                                            "intention"})  # raqmdp.cosim.intention
    head = _table(toml_path, config, "scenario")
    _reject_unknown(toml_path, "scenario", head, {"name", "description", "sumocfg", "kind"})
    name = _string(toml_path, head, "scenario", "name", default=folder.name)
    kind = _string(toml_path, head, "scenario", "kind")
    if kind not in KINDS:
        raise ScenarioError(toml_path, "scenario.kind", f"{kind!r} is not one of {KINDS}")

    if "sumocfg" in head:
        cfg_path = folder / _string(toml_path, head, "scenario", "sumocfg")
        if not cfg_path.is_file():
            raise ScenarioError(toml_path, "scenario.sumocfg",
                                f"{cfg_path} does not exist: name a .sumocfg in {folder}")
        net, routes = _read_sumocfg(cfg_path)
        _warn_if_stale(folder, net)
    else:
        cfg_path, net, routes = _build_from_sources(folder, toml_path)

    ego_table = _table(toml_path, config, "ego")
    _reject_unknown(toml_path, "ego", ego_table, {"id"})
    ego_id = _string(toml_path, ego_table, "ego", "id")
    objects = _read_objects(toml_path, config, kind)
    route_ids = _route_ids(routes)
    for field, vehicle_id in [("ego.id", ego_id)] + [
            (f"objects[{i}].id", obj.id) for i, obj in enumerate(objects)]:
        if vehicle_id not in route_ids:
            raise ScenarioError(toml_path, field,
                                f"no vehicle {vehicle_id!r} in the route files "
                                f"{[p.name for p in routes]}; known ids: {sorted(route_ids)}")
    if ego_id in {obj.id for obj in objects}:
        raise ScenarioError(toml_path, "objects", f"the ego {ego_id!r} cannot be an object")

    merge = _read_merge(toml_path, config, kind, net)
    sensor = validate_sensor(toml_path, _table(toml_path, config, "sensor"))
    episode = _read_episode(toml_path, config, kind)
    actions = _read_actions(toml_path, config)
    lanes = main_road_lanes(net, merge.ramp_edges if merge else ())
    traffic = _read_traffic(toml_path, config, routes, lanes, net)
    return Scenario(name=name, folder=folder, sumocfg=cfg_path, net=net, routes=routes,
                    kind=kind, ego_id=ego_id, objects=objects, merge=merge, sensor=sensor,
                    episode=episode, description=str(head.get("description", "")),
                    actions=actions, traffic=traffic, lanes=lanes)


def with_overrides(scenario: Scenario, *, sensor: Mapping[str, Any] | None = None,
                   max_time_s: float | None = None,
                   end_after_merge_s: float | None = None,
                   traffic_density: float | None = None) -> Scenario:
    """A copy of the scenario with some sensor / episode / traffic fields replaced
    (validated). traffic_density [vehicles/km/lane] needs a [traffic] table, except 0."""
    where = scenario.folder / SCENARIO_FILE
    if traffic_density is not None:
        density = _check_density(where, "traffic_density", traffic_density)
        if scenario.traffic is not None:
            scenario = dataclasses.replace(scenario, traffic=dataclasses.replace(
                scenario.traffic, density_per_km=density))
        elif density != 0.0:
            raise ScenarioError(where, "traffic_density",
                                f"{traffic_density!r}: scenario {scenario.name!r} has no "
                                f"[traffic] table to fill; only 0 is allowed for it")
    new_sensor = scenario.sensor
    if sensor:
        new_sensor = validate_sensor(where, {**scenario.sensor, **sensor})
    episode = scenario.episode
    if max_time_s is not None:
        _check_positive(where, "episode.max_time_s", max_time_s)
        episode = dataclasses.replace(episode, max_time_s=float(max_time_s))
    if end_after_merge_s is not None:
        _check_positive(where, "episode.end_after_merge_s", end_after_merge_s)
        episode = dataclasses.replace(episode, end_after_merge_s=float(end_after_merge_s))
    return dataclasses.replace(scenario, sensor=new_sensor, episode=episode)


def validate_sensor(path: str | Path, table: Mapping[str, Any]) -> dict[str, float]:
    """The [sensor] table as floats with defaults filled in; raises ScenarioError."""
    _reject_unknown(path, "sensor", table, set(SENSOR_DEFAULTS))
    if "range_m" not in table:
        raise ScenarioError(path, "sensor.range_m", 'missing: must be a number > 0 or "inf"')
    out = dict(SENSOR_DEFAULTS)
    for key, raw in table.items():
        check, allowed = _SENSOR_RULES[key]
        value = _as_float(raw)
        if value is None or math.isnan(value) or not check(value):
            raise ScenarioError(path, f"sensor.{key}", f"{raw!r} is not allowed: must be "
                                                       f"{allowed}")
        out[key] = value
    return out


# ---------------------------------------------------------------------------- files

def _find_folder(name_or_path: str | Path) -> Path:
    candidate = Path(name_or_path)
    if not candidate.is_dir():
        library = scenarios_dir()
        candidate = library / str(name_or_path)
        if not candidate.is_dir():
            known = sorted(p.name for p in library.iterdir() if p.is_dir()) \
                if library.is_dir() else []
            raise ScenarioError(name_or_path, "scenario",
                                f"no such scenario folder; give a folder path or one of "
                                f"{known} (under {library})")
    folder = candidate.resolve()
    if not (folder / SCENARIO_FILE).is_file():
        raise ScenarioError(folder / SCENARIO_FILE, "file",
                            "missing: a scenario folder needs one scenario.toml")
    return folder


def _read_toml(path: Path) -> dict:
    try:
        with path.open("rb") as handle:
            return tomllib.load(handle)
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(path, "toml", f"not valid TOML: {exc}") from None


def parse_xml(path: Path) -> ET.Element:
    """Root element of an XML file; a ParseError becomes a ScenarioError with the line."""
    if not path.is_file():
        raise ScenarioError(path, "file", "does not exist")
    try:
        return ET.parse(path).getroot()
    except ET.ParseError as exc:
        line, column = exc.position
        raise ScenarioError(path, f"line {line}, column {column}",
                            f"malformed XML ({exc}): fix the file") from None


def _read_sumocfg(cfg_path: Path) -> tuple[Path, tuple[Path, ...]]:
    root = parse_xml(cfg_path)

    def option(name: str) -> str | None:
        element = root.find(f".//{name}")
        return None if element is None else element.get("value")

    net_value = option("net-file")
    if not net_value:
        raise ScenarioError(cfg_path, "input.net-file", "missing: name the .net.xml")
    route_value = option("route-files")
    if not route_value:
        raise ScenarioError(cfg_path, "input.route-files", "missing: name the .rou.xml")
    net = (cfg_path.parent / net_value).resolve()
    routes = tuple((cfg_path.parent / item.strip()).resolve()
                   for item in route_value.split(",") if item.strip())
    additional = option("additional-files") or ""
    for item in additional.split(","):
        if item.strip():
            parse_xml((cfg_path.parent / item.strip()).resolve())
    parse_xml(net)
    for route in routes:
        _check_route_order(route)
    return net, routes


def _sources(folder: Path) -> dict[str, list[Path]]:
    return {suffix: sorted(folder.glob(f"*{suffix}"))
            for suffix in (".nod.xml", ".edg.xml", ".con.xml", ".rou.xml")}


def _warn_if_stale(folder: Path, net: Path) -> None:
    sources = [p for suffix in (".nod.xml", ".edg.xml", ".con.xml")
               for p in _sources(folder)[suffix]]
    for source in sources:
        parse_xml(source)
    if net.is_file() and any(p.stat().st_mtime > net.stat().st_mtime + 1.0 for p in sources):
        logger.warning("%s is older than its plain sources in %s: rerun the netconvert "
                       "command in that folder's README.md", net.name, folder)


def _netconvert() -> Path:
    import sumo  # the eclipse-sumo wheel; never the system SUMO

    return Path(sumo.SUMO_HOME) / "bin" / "netconvert"


def _cache_root() -> Path:
    base = os.environ.get("RAQMDP_CACHE_DIR") or os.environ.get("XDG_CACHE_HOME")
    root = Path(base) / "raqmdp" if base else Path.home() / ".cache" / "raqmdp"
    try:
        root.mkdir(parents=True, exist_ok=True)
        if os.access(root, os.W_OK):
            return root
    except OSError:
        pass
    root = Path(tempfile.gettempdir()) / f"raqmdp-{os.getuid()}"
    root.mkdir(parents=True, exist_ok=True)
    return root


def _build_from_sources(folder: Path, toml_path: Path) -> tuple[Path, Path, tuple[Path, ...]]:
    found = _sources(folder)
    for suffix in (".nod.xml", ".edg.xml"):
        if len(found[suffix]) != 1:
            raise ScenarioError(toml_path, "scenario.sumocfg",
                                f"not given, so the folder needs exactly one *{suffix} "
                                f"(found {len(found[suffix])}) to build the net from")
    if len(found[".con.xml"]) > 1:
        raise ScenarioError(folder, "*.con.xml", "at most one connection file is allowed")
    if not found[".rou.xml"]:
        raise ScenarioError(folder, "*.rou.xml", "no route file in the folder")
    inputs = found[".nod.xml"] + found[".edg.xml"] + found[".con.xml"]
    for source in inputs:
        parse_xml(source)
    for route in found[".rou.xml"]:
        _check_route_order(route)
    netconvert = _netconvert()
    digest = hashlib.sha256(str(netconvert).encode())
    for source in inputs:
        digest.update(source.name.encode() + b"\0" + source.read_bytes())
    build = _cache_root() / f"net-{folder.name}-{digest.hexdigest()[:16]}"
    build.mkdir(parents=True, exist_ok=True)
    net = build / f"{folder.name}.net.xml"
    if not net.is_file():
        args = [str(netconvert), "--node-files", str(inputs[0]), "--edge-files",
                str(inputs[1]), *NETCONVERT_OPTIONS]
        if found[".con.xml"]:
            args += ["--connection-files", str(found[".con.xml"][0])]
        partial = build / f"{folder.name}.{os.getpid()}.net.xml"
        import sumo

        env = {**os.environ, "SUMO_HOME": sumo.SUMO_HOME}
        result = subprocess.run(args + ["--output-file", str(partial)], capture_output=True,
                                text=True, env=env, timeout=120)
        if result.returncode != 0:
            raise ScenarioError(folder, "netconvert",
                                f"failed on {[p.name for p in inputs]}: "
                                f"{(result.stderr or result.stdout).strip()}")
        os.replace(partial, net)  # atomic: concurrent loaders never see half a net
    cfg = build / f"{folder.name}.sumocfg"
    route_list = ",".join(str(p) for p in found[".rou.xml"])
    text = (f'<configuration>\n    <input>\n        <net-file value="{net}"/>\n'
            f'        <route-files value="{route_list}"/>\n    </input>\n</configuration>\n')
    if not cfg.is_file() or cfg.read_text() != text:
        partial_cfg = build / f"{folder.name}.{os.getpid()}.sumocfg"
        partial_cfg.write_text(text)
        os.replace(partial_cfg, cfg)
    return cfg, net, tuple(found[".rou.xml"])


# ---------------------------------------------------------------------------- routes

_DEPARTING = ("vehicle", "trip", "flow", "person", "personFlow", "container",
              "containerFlow")


def _depart_of(element: ET.Element) -> float | None:
    raw = element.get("depart") if element.get("depart") is not None else element.get("begin")
    try:
        return float(raw) if raw is not None else None
    except ValueError:
        return None  # "triggered", "now", ...: not a time to order by


def _check_route_order(path: Path) -> None:
    root = parse_xml(path)
    last_time, last_id = -math.inf, None
    for element in root:
        if element.tag not in _DEPARTING:
            continue
        depart = _depart_of(element)
        if depart is None:
            continue
        if depart < last_time:
            raise ScenarioError(path, f"{element.tag} {element.get('id')!r} depart",
                                f"{depart} comes after {last_id!r} departing at {last_time}: "
                                f"SUMO needs route files sorted by depart time")
        last_time, last_id = depart, element.get("id")


def _route_ids(routes: tuple[Path, ...]) -> set[str]:
    ids: set[str] = set()
    for path in routes:
        for element in parse_xml(path):
            if element.tag in ("vehicle", "trip") and element.get("id"):
                ids.add(element.get("id"))
    return ids


# ---------------------------------------------------------------------------- tables

def _reject_unknown(path, section: str, table: Mapping, allowed: set[str]) -> None:
    for key in table:
        if key not in allowed:
            where = f"{section}.{key}" if section else key
            raise ScenarioError(path, where, f"unknown field; allowed: {sorted(allowed)}")


def _table(path: Path, config: Mapping, name: str) -> Mapping:
    table = config.get(name)
    if not isinstance(table, dict):
        raise ScenarioError(path, name, f"missing table [{name}]")
    return table


def _string(path: Path, table: Mapping, section: str, key: str, default: str | None = None
            ) -> str:
    value = table.get(key, default)
    if not isinstance(value, str) or not value:
        raise ScenarioError(path, f"{section}.{key}", f"{value!r}: must be a non-empty string")
    return value


def _as_float(raw: Any) -> float | None:
    if isinstance(raw, bool):
        return None
    if isinstance(raw, (int, float)):
        return float(raw)
    if isinstance(raw, str) and raw.strip().lower() in ("inf", "+inf", "-inf"):
        return float(raw.strip().lower())
    return None


def _check_positive(path, field: str, raw: Any) -> float:
    value = _as_float(raw)
    if value is None or not math.isfinite(value) or value <= 0:
        raise ScenarioError(path, field, f"{raw!r} is not allowed: must be a finite number > 0")
    return value


def _read_objects(path: Path, config: Mapping, kind: str) -> tuple[ObjectOfInterest, ...]:
    entries = config.get("objects", [])
    if not isinstance(entries, list):
        raise ScenarioError(path, "objects", "must be an array of tables [[objects]]")
    objects = []
    for i, entry in enumerate(entries):
        _reject_unknown(path, f"objects[{i}]", entry, {"id", "role"})
        object_id = _string(path, entry, f"objects[{i}]", "id")
        role = entry.get("role")
        allowed = KIND_REGISTRY[kind].roles
        if role not in allowed:
            raise ScenarioError(path, f"objects[{i}].role",
                                f"{role!r} is not allowed in a {kind} scenario: allowed "
                                f"roles {allowed}")
        objects.append(ObjectOfInterest(object_id, role))
    return tuple(objects)


def _read_merge(path: Path, config: Mapping, kind: str, net: Path) -> MergeSpec | None:
    table = config.get("merge")
    if not KIND_REGISTRY[kind].needs_merge:
        if table is not None:
            with_merge = [k for k, v in KIND_REGISTRY.items() if v.needs_merge]
            raise ScenarioError(path, "merge", f"only a scenario of kind {with_merge} has "
                                               f"[merge], not {kind!r}")
        return None
    if not isinstance(table, dict):
        raise ScenarioError(path, "merge", f"a {kind} scenario needs a [merge] table")
    _reject_unknown(path, "merge", table, {"node", "x_m", "ramp_edges", "target_lane"})
    node = _string(path, table, "merge", "node")
    x_m = _as_float(table.get("x_m"))
    if x_m is None or not math.isfinite(x_m):
        raise ScenarioError(path, "merge.x_m", f"{table.get('x_m')!r}: must be a finite number")
    edges = table.get("ramp_edges")
    if not isinstance(edges, list) or not edges or not all(isinstance(e, str) for e in edges):
        raise ScenarioError(path, "merge.ramp_edges", f"{edges!r}: must be a non-empty list "
                                                      f"of edge ids")
    target = table.get("target_lane", 0)
    if not isinstance(target, int) or isinstance(target, bool) or target < 0:
        raise ScenarioError(path, "merge.target_lane", f"{target!r}: must be an integer >= 0")
    lanes, _, junctions = read_net(net)
    if node not in junctions:
        raise ScenarioError(path, "merge.node", f"no junction {node!r} in {net.name}")
    net_edges = {lane.edge for lane in lanes.values()}
    for edge in edges:
        if edge not in net_edges:
            raise ScenarioError(path, "merge.ramp_edges", f"no edge {edge!r} in {net.name}")
    extent = merge_junction_extent(net, tuple(edges), target)
    if extent is None:
        raise ScenarioError(path, "merge.target_lane",
                            f"the ramp {edges} has no connection into lane {target} of a "
                            f"main-road edge in {net.name}")
    low, high = extent
    if not low - _MERGE_TOLERANCE_M <= x_m <= high + _MERGE_TOLERANCE_M:
        raise ScenarioError(path, "merge.x_m",
                            f"{x_m} is outside the merge junction of {net.name}, which spans "
                            f"x = {low:.2f} .. {high:.2f}: put x_m there")
    try:
        RoadFrame.from_net(net, x_m, tuple(edges), target)
    except NetGeometryError as exc:
        raise ScenarioError(path, "merge", str(exc)) from None
    return MergeSpec(node=node, x_m=x_m, ramp_edges=tuple(edges), target_lane=target)


def _read_episode(path: Path, config: Mapping, kind: str) -> EpisodeSpec:
    table = _table(path, config, "episode")
    _reject_unknown(path, "episode", table, {"max_time_s", "end_after_merge_s", "end_x_m"})
    max_time = _check_positive(path, "episode.max_time_s", table.get("max_time_s"))
    fields = KIND_REGISTRY[kind].episode_fields
    values: dict[str, float | None] = {}
    for name in ("end_after_merge_s", "end_x_m"):
        if name in fields and (fields[name] or name in table):
            values[name] = _check_positive(path, f"episode.{name}", table.get(name))
        elif name in table:
            owners = [k for k, v in KIND_REGISTRY.items() if name in v.episode_fields]
            raise ScenarioError(path, f"episode.{name}",
                                f"only a scenario of kind {owners} has it, not {kind!r}")
    return EpisodeSpec(max_time_s=max_time, **values)


def _read_actions(path: Path, config: Mapping) -> str:
    table = config.get("planner", {})
    if not isinstance(table, dict):
        raise ScenarioError(path, "planner", "must be a table [planner]")
    _reject_unknown(path, "planner", table, {"actions"})
    actions = table.get("actions", "lane-keep")
    if actions not in ACTION_SPACES:
        raise ScenarioError(path, "planner.actions",
                            f"{actions!r} is not one of {ACTION_SPACES}")
    return actions


def main_road_lanes(net: Path, ramp_edges: tuple[str, ...] = ()) -> int:
    """The most lanes of any main-road (non-internal, non-ramp) edge of the net."""
    lanes, _, _ = read_net(net)
    counts: dict[str, int] = {}
    for lane in lanes.values():
        if not lane.internal and lane.edge not in ramp_edges:
            counts[lane.edge] = max(counts.get(lane.edge, 0), lane.index + 1)
    return max(counts.values(), default=1)


def _check_density(path, field: str, raw: Any) -> float:
    value = _as_float(raw)
    if value is None or not math.isfinite(value) or value < 0:
        raise ScenarioError(path, field, f"{raw!r} is not allowed: must be a finite number "
                                         f">= 0 (vehicles per km per lane)")
    return value + 0.0


def _lane_list(path, field: str, raw: Any, lanes: int) -> tuple[int, ...]:
    if not isinstance(raw, list) or not all(
            isinstance(i, int) and not isinstance(i, bool) and 0 <= i < lanes for i in raw) \
            or len(set(raw)) != len(raw):
        raise ScenarioError(path, field, f"{raw!r}: must be a list of distinct main-road "
                                         f"lane indices in 0 .. {lanes - 1}")
    return tuple(raw)


def _read_traffic(path: Path, config: Mapping, routes: tuple[Path, ...], lanes: int,
                  net: Path) -> TrafficSpec | None:
    table = config.get("traffic")
    if table is None:
        return None
    if not isinstance(table, dict):
        raise ScenarioError(path, "traffic", "must be a table [traffic]")
    _reject_unknown(path, "traffic", table, {"density_per_km", "lanes", "from_m", "to_m",
                                             "vtype", "route", "ego_clear_m",
                                             "alongside_lanes", "seed",
                                             "inflow_speed_mps"})
    density = _check_density(path, "traffic.density_per_km", table.get("density_per_km"))
    lane_list = _lane_list(path, "traffic.lanes", table.get("lanes"), lanes)
    bounds = []
    for name in ("from_m", "to_m"):
        value = _as_float(table.get(name))
        if value is None or not math.isfinite(value) or value < 0:
            raise ScenarioError(path, f"traffic.{name}", f"{table.get(name)!r}: must be a "
                                                         f"finite number >= 0 [m]")
        bounds.append(value)
    if bounds[1] <= bounds[0]:
        raise ScenarioError(path, "traffic.to_m", f"{bounds[1]} must be > from_m "
                                                  f"({bounds[0]})")
    vtype = _string(path, table, "traffic", "vtype")
    route = _string(path, table, "traffic", "route")
    defined = _route_definitions(routes)
    for name, value, tags in (("vtype", vtype, ("vType", "vTypeDistribution")),
                              ("route", route, ("route",))):
        known = sorted(i for tag in tags for i in defined.get(tag, ()))
        if value not in known:
            raise ScenarioError(path, f"traffic.{name}", f"no {'/'.join(tags)} {value!r} in "
                                                         f"the route files; known: {known}")
    clear = _as_float(table.get("ego_clear_m", 50.0))
    if clear is None or not math.isfinite(clear) or clear < 0:
        raise ScenarioError(path, "traffic.ego_clear_m", f"{table.get('ego_clear_m')!r}: "
                                                         f"must be a finite number >= 0 [m]")
    alongside = _lane_list(path, "traffic.alongside_lanes", table.get("alongside_lanes", []),
                           lanes)
    seed = table.get("seed")
    if seed is not None and (not isinstance(seed, int) or isinstance(seed, bool) or seed < 0):
        raise ScenarioError(path, "traffic.seed", f"{seed!r}: must be an integer >= 0 (or "
                                                  f"left out: the episode's SUMO seed)")
    inflow = _as_float(table.get("inflow_speed_mps", 0.0))
    if inflow is None or not math.isfinite(inflow) or inflow < 0:
        raise ScenarioError(path, "traffic.inflow_speed_mps",
                            f"{table.get('inflow_speed_mps')!r}: must be a finite number >= 0 "
                            f"[m/s] (0: no inflow)")
    first_edge = _route_first_edge(routes, route)
    edge_lengths = {lane.edge: lane.length_m for lane in read_net(net)[0].values()}
    if first_edge in edge_lengths and bounds[1] > edge_lengths[first_edge]:
        raise ScenarioError(path, "traffic.to_m",
                            f"{bounds[1]} is beyond the end of the route's first edge "
                            f"{first_edge!r} ({edge_lengths[first_edge]:.2f} m): departPos "
                            f"is along that edge")
    return TrafficSpec(density, lane_list, bounds[0], bounds[1], vtype, route, clear,
                       alongside, seed, inflow)


def _route_first_edge(routes: tuple[Path, ...], route_id: str) -> str | None:
    for path in routes:
        for element in parse_xml(path):
            if element.tag == "route" and element.get("id") == route_id:
                edges = (element.get("edges") or "").split()
                return edges[0] if edges else None
    return None


def _route_definitions(routes: tuple[Path, ...]) -> dict[str, set[str]]:
    out: dict[str, set[str]] = {}
    for path in routes:
        for element in parse_xml(path):
            if element.get("id"):
                out.setdefault(element.tag, set()).add(element.get("id"))
    return out
