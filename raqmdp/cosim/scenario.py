"""Scenarios: a folder of SUMO XML plus one scenario.toml, loaded and validated before SUMO.

A scenario folder holds either a .sumocfg (with its net and route files) or plain
.nod.xml / .edg.xml (/ .con.xml) sources and .rou.xml files; for the latter the loader runs
the eclipse-sumo wheel's netconvert into a cache directory and writes a .sumocfg there
(raqmdp.cosim.scenario_files). `scenario.toml` names the ego, the objects of interest and
their roles, the end rules and metric window (or a preset kind that gives them,
raqmdp.cosim.kinds), the sensor model, the episode limits, the default action space
([planner] actions) and generated traffic ([traffic], raqmdp.cosim.traffic); every field
and its default is in docs/scenarios.md. The road frame comes from the net and the ego's
route (raqmdp.cosim.roadframe): lanes, lanes added and dropped, and the merge where the
merging vehicle's route joins the ego's. Every problem found is collected and raised
once as a `ScenarioError` naming the file and each field with what is allowed; nothing
here starts SUMO.
"""

from __future__ import annotations

import dataclasses
import importlib.resources
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Mapping

from ..perception.sensor_params import TABLE_DEFAULTS, TABLE_RULES
from ..rules import Rule
from .file_stamps import StampedCache, folder_paths, stamps
from .kinds import CUSTOM, END_RULES, ROLES, WINDOWS, Kind
from .kinds import KINDS as KIND_REGISTRY
from .net import NetGeometryError
from .roadframe import RouteFrame, net_of
from .scenario_files import (
    ScenarioError,
    build_from_sources,  # noqa: F401
    cache_root,
    check_route_order,
    parse_xml,
    read_toml,
)
from .scenario_tables import Problems, as_float, finite_positive

SCENARIO_FILE = "scenario.toml"
KINDS = tuple(KIND_REGISTRY)  # the preset kinds (raqmdp.cosim.kinds)
SCENARIO_ACTION_SPACES = ("lane-keep", "lane-change")  # [planner] actions: the default action space
MERGE_TOLERANCE_M = 0.5  # how far a given merge.x_m may lie from the net's merge point
TOP_TABLES = {
    "scenario",
    "ego",
    "objects",
    "merge",
    "sensor",
    "episode",
    "planner",
    "traffic",
    "intention",
}  # [intention]: raqmdp.cosim.merger_intention
_cache_root = cache_root  # the name other modules import


@dataclass(frozen=True)
class ObjectOfInterest:
    id: str
    role: str  # one of raqmdp.cosim.kinds.ROLES


@dataclass(frozen=True)
class MergeSpec:
    """Where the merging vehicle's route joins the ego's, from the net: the junction, the
    merge point s_m (road coordinate of the junction's centre on the lane it joins) [m],
    the edges of its route before the ego's route, and the road lane it joins."""

    node: str
    x_m: float  # the merge point s_m, road coordinate [m]
    ramp_edges: tuple[str, ...]
    target_lane: int


@dataclass(frozen=True)
class EpisodeSpec:
    max_time_s: float  # horizon of an episode [s]
    end_after_merge_s: float | None = None  # after-merge: stop this long after it [s]
    end_s_m: float | None = None  # ego-reaches: stop when the EV's front reaches s [m]

    @property
    def end_x_m(self) -> float | None:  # the older name of end_s_m
        return self.end_s_m


# [traffic] density_per_km and the episode's `traffic_density` override: one rule (a
# standstill jam holds about 140 vehicles per km and lane)
DENSITY_RULE = Rule(
    "float",
    0,
    200.0,
    unit="vehicles per km per lane",
    help="generated traffic on the scenario's [traffic] lanes (0: none; docs/scenarios.md)",
)


@dataclass(frozen=True)
class TrafficSpec:
    """[traffic]: vehicles generated at episode start (raqmdp.cosim.traffic).

    density_per_km: vehicles per km per lane (0: none; the `traffic_density` key
    overrides it); lanes: the road lanes filled; from_m / to_m: the stretch of road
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


# The [sensor] table's defaults and rules are SensorParams' own (raqmdp.perception.sensor_params).
SENSOR_DEFAULTS = TABLE_DEFAULTS
_SENSOR_RULES = {  # field -> (check, what is allowed); line_of_sight, a boolean, apart
    name: (rule.allows, rule.allowed) for name, rule in TABLE_RULES.items() if rule.kind != "bool"
}


@dataclass(frozen=True)
class Scenario:
    name: str
    folder: Path
    sumocfg: Path  # the folder's .sumocfg, or the one written next to a netconvert build
    net: Path
    routes: tuple[Path, ...]
    kind: str  # a preset of KINDS, or "custom"
    ego_id: str
    objects: tuple[ObjectOfInterest, ...]
    merge: MergeSpec | None
    sensor: Mapping[str, Any]  # the [sensor] fields: floats (+-inf allowed), one boolean
    episode: EpisodeSpec
    description: str = ""
    actions: str = "lane-keep"  # [planner] actions: one of SCENARIO_ACTION_SPACES
    traffic: TrafficSpec | None = None  # [traffic]: generated vehicles, or none
    lanes: int = 1  # road lanes along the ego's route
    route: tuple[str, ...] = ()  # the ego's route: the edges the road frame is laid on
    rules: Kind | None = None  # roles, end rules, metric window (None: the preset's)
    additional: tuple[Path, ...] = ()  # the .sumocfg's additional files (polygons, ...)

    def object_with_role(self, role: str) -> ObjectOfInterest | None:
        return next((obj for obj in self.objects if obj.role == role), None)

    @property
    def kind_rules(self) -> Kind:
        """The declared kind: roles, end rules, metric window."""
        return self.rules if self.rules is not None else KIND_REGISTRY[self.kind]

    def frame(self) -> RouteFrame:
        """The road frame of the ego's route, with the merge (raqmdp.cosim.roadframe)."""
        return road_frame(self.net, self.route, self.merge)


def road_frame(net: Path, route: tuple[str, ...], merge: MergeSpec | None) -> RouteFrame:
    frame = RouteFrame.from_net(net_of(net), route)
    if merge is not None:
        frame.set_merge(frame.merge_after(merge.ramp_edges[-1]))
    return frame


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


_LOADED = StampedCache()  # (folder, cache dir) -> Scenario, while its files are unchanged


def load_scenario(name_or_path: str | Path) -> Scenario:
    """Load and validate a scenario: a folder name under `scenarios_dir()` or a folder path.
    Every problem of its scenario.toml is reported in one ScenarioError.

    Cached in the process while the folder's files and the files its .sumocfg names keep
    their stamps (raqmdp.cosim.file_stamps; a sweep's worker loads the same scenario for
    every episode): the same Scenario object, shared: treat it as read-only."""
    from .scenario_load import read_scenario

    folder = _find_folder(name_or_path)
    key = (folder, os.environ.get("RAQMDP_CACHE_DIR"), os.environ.get("XDG_CACHE_HOME"))
    cached = _LOADED.get(key)
    if cached is not None:
        return cached
    paths = folder_paths(folder)
    before = stamps(paths)
    scenario = read_scenario(folder, folder / SCENARIO_FILE, read_toml(folder / SCENARIO_FILE))
    named = (scenario.sumocfg, scenario.net, *scenario.routes, *scenario.additional)
    _LOADED.put(key, paths + [p for p in named if p not in paths], before, scenario)
    return scenario


def _find_folder(name_or_path: str | Path) -> Path:
    candidate = Path(name_or_path)
    if not candidate.is_dir():
        library = scenarios_dir()
        candidate = library / str(name_or_path)
        if not candidate.is_dir():
            known = (
                sorted(p.name for p in library.iterdir() if p.is_dir()) if library.is_dir() else []
            )
            raise ScenarioError(
                name_or_path,
                "scenario",
                f"no such scenario folder; give a folder path or one of {known} (under {library})",
            )
    folder = candidate.resolve()
    if not (folder / SCENARIO_FILE).is_file():
        raise ScenarioError(
            folder / SCENARIO_FILE, "file", "missing: a scenario folder needs one scenario.toml"
        )
    return folder


def with_overrides(
    scenario: Scenario,
    *,
    sensor: Mapping[str, Any] | None = None,
    max_time_s: float | None = None,
    end_after_merge_s: float | None = None,
    traffic_density: float | None = None,
) -> Scenario:
    """A copy of the scenario with some sensor / episode / traffic fields replaced
    (validated). traffic_density [vehicles/km/lane] needs a [traffic] table, except 0."""
    where = scenario.folder / SCENARIO_FILE
    if traffic_density is not None:
        density = check_density(where, "traffic_density", traffic_density)
        if scenario.traffic is not None:
            scenario = dataclasses.replace(
                scenario, traffic=dataclasses.replace(scenario.traffic, density_per_km=density)
            )
        elif density != 0.0:
            raise ScenarioError(
                where,
                "traffic_density",
                f"{traffic_density!r}: scenario {scenario.name!r} has no "
                f"[traffic] table to fill; only 0 is allowed for it",
            )
    new_sensor = scenario.sensor
    if sensor:
        new_sensor = validate_sensor(where, {**scenario.sensor, **sensor})
    episode = scenario.episode
    for name, value in (("max_time_s", max_time_s), ("end_after_merge_s", end_after_merge_s)):
        if value is not None:
            v = as_float(value)
            if v is None or not finite_positive(v):
                raise ScenarioError(
                    where,
                    f"episode.{name}",
                    f"{value!r} is not allowed: must be a finite number > 0",
                )
            episode = dataclasses.replace(episode, **{name: v})
    return dataclasses.replace(scenario, sensor=new_sensor, episode=episode)


def validate_sensor(
    path: str | Path, table: Mapping[str, Any], problems: Problems | None = None
) -> dict[str, float]:
    """The [sensor] table as floats with defaults filled in; raises ScenarioError (or
    records into `problems`)."""
    own = problems is None
    problems = Problems(path) if problems is None else problems
    problems.unknown("sensor", table, set(SENSOR_DEFAULTS))
    out = dict(SENSOR_DEFAULTS)
    if "line_of_sight" in table:
        if isinstance(table["line_of_sight"], bool):
            out["line_of_sight"] = table["line_of_sight"]
        else:
            problems.add(
                "sensor.line_of_sight", f"{table['line_of_sight']!r}: must be true or false"
            )
    for key, (check, allowed) in _SENSOR_RULES.items():
        if key != "range_m" and key not in table:
            continue
        value = problems.number(table, "sensor", key, check, allowed)
        if value is not None:
            out[key] = value
    if own:
        problems.raise_any()
    return out


def check_density(path, field: str, raw: Any) -> float:
    value = as_float(raw)
    if value is None or not DENSITY_RULE.allows(value):
        raise ScenarioError(
            path,
            field,
            f"{raw!r} is not allowed: must be {DENSITY_RULE.allowed} ({DENSITY_RULE.unit})",
        )
    return value + 0.0


def declared_kind(
    problems: Problems, head: Mapping, episode: Mapping, objects: tuple[ObjectOfInterest, ...]
) -> tuple[str, Kind]:
    """(kind name, Kind): the preset named by [scenario] kind with the [episode] end /
    metric_window it declares instead, or a custom kind from those declarations."""
    name = head.get("kind", CUSTOM)
    if name != CUSTOM and name not in KIND_REGISTRY:
        problems.add(
            "scenario.kind",
            f"{name!r} is not one of {KINDS + (CUSTOM,)} (leave it out and declare [episode] end)",
        )
        name = CUSTOM
    preset = KIND_REGISTRY.get(name)
    end = episode.get("end", list(preset.end) if preset else [])
    if not isinstance(end, list) or not all(r in END_RULES for r in end):
        problems.add("episode.end", f"{end!r}: must be a list of end rules from {tuple(END_RULES)}")
        end = list(preset.end) if preset else []
    window = (
        problems.choice(
            episode,
            "episode",
            "metric_window",
            tuple(WINDOWS),
            default=preset.window if preset else "whole-episode",
        )
        or "whole-episode"
    )
    roles = preset.roles if preset else tuple(dict.fromkeys(o.role for o in objects))
    return name, Kind(name, roles, tuple(end), window, preset.description if preset else "")


def check_roles(problems: Problems, kind: Kind, objects: tuple[ObjectOfInterest, ...]) -> None:
    """Each object's role allowed by the kind, and each end rule's and the window's role
    played by an object."""
    for i, obj in enumerate(objects):
        if obj.role not in kind.roles:
            problems.add(
                f"objects[{i}].role",
                f"{obj.role!r} is not allowed in a {kind.name} "
                f"scenario: allowed roles {kind.roles}",
            )
    present = {o.role for o in objects}
    for rule in kind.end:
        role, _ = END_RULES[rule]
        if role is not None and role not in present:
            problems.add(
                "episode.end", f"rule {rule!r} needs an [[objects]] entry with role {role!r}"
            )
    role = WINDOWS[kind.window]
    if role is not None and role not in present:
        problems.add("episode.metric_window", f"{kind.window!r} needs an object with role {role!r}")


__all__ = [
    "SCENARIO_ACTION_SPACES",
    "EpisodeSpec",
    "KINDS",
    "MergeSpec",
    "ObjectOfInterest",
    "ROLES",
    "SCENARIO_FILE",
    "Scenario",
    "ScenarioError",
    "TrafficSpec",
    "load_scenario",
    "parse_xml",
    "scenarios_dir",
    "validate_sensor",
    "with_overrides",
    "NetGeometryError",
    "check_route_order",
]
