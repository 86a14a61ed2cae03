"""Reading one scenario folder into a `Scenario` (raqmdp.cosim.scenario), every problem
of its scenario.toml collected and reported at once.

Order: the tables that need no files (scenario, ego, objects, episode, sensor, planner),
then the SUMO files (a .sumocfg, or the plain sources netconvert builds), then what needs
the net and the routes: the vehicles' ids, the ego's route and the road frame laid on it,
the merge where the merging vehicle's route joins it, and [traffic].
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Mapping

from .kinds import MERGING, ROLES
from .net import NetGeometryError
from .roadframe import RouteFrame, net_of
from .scenario import (
    DENSITY_RULE,
    MERGE_TOLERANCE_M,
    SCENARIO_ACTION_SPACES,
    TOP_TABLES,
    EpisodeSpec,
    MergeSpec,
    ObjectOfInterest,
    Scenario,
    TrafficSpec,
    check_roles,
    declared_kind,
    validate_sensor,
)
from .scenario_files import (
    ScenarioError,
    additional_files,
    build_from_sources,
    read_sumocfg,
    route_definitions,
    route_ids,
    vehicle_routes,
    warn_if_stale,
)
from .scenario_tables import Problems, as_float, finite_nonnegative, finite_positive

_EPISODE_FIELDS = {"max_time_s", "end_after_merge_s", "end_s_m", "end_x_m", "end", "metric_window"}
_TRAFFIC_FIELDS = {
    "density_per_km",
    "lanes",
    "from_m",
    "to_m",
    "vtype",
    "route",
    "ego_clear_m",
    "alongside_lanes",
    "seed",
    "inflow_speed_mps",
}


def read_scenario(folder: Path, toml_path: Path, config: Mapping) -> Scenario:
    p = Problems(toml_path)
    p.unknown("", config, TOP_TABLES)
    head = p.table(config, "scenario")
    p.unknown("scenario", head, {"name", "description", "sumocfg", "kind"})
    name = p.string(head, "scenario", "name", default=folder.name) or folder.name
    ego_table = p.table(config, "ego")
    p.unknown("ego", ego_table, {"id"})
    ego_id = p.string(ego_table, "ego", "id")
    objects = _objects(p, config)
    episode_table = p.table(config, "episode")
    kind_name, kind = declared_kind(p, head, episode_table, objects)
    check_roles(p, kind, objects)
    episode = _episode(p, episode_table, kind.episode_fields())
    sensor = validate_sensor(toml_path, p.table(config, "sensor"), p)
    actions = _actions(p, config)
    files = _files(p, folder, toml_path, head)
    if files is None:
        p.raise_any()
        raise AssertionError("unreachable: no files without a problem")
    cfg, net, routes = files
    try:
        additional = additional_files(cfg)
    except ScenarioError as exc:
        p.absorb(exc)
        additional = ()
    frame, merge = _road(p, net, routes, ego_id, objects, config.get("merge"))
    traffic = _traffic(p, config.get("traffic"), routes, frame)
    p.raise_any()
    assert ego_id is not None  # a missing [ego] id is a problem: raise_any() raised
    return Scenario(
        name=name,
        folder=folder,
        sumocfg=cfg,
        net=net,
        routes=routes,
        kind=kind_name,
        ego_id=ego_id,
        objects=objects,
        merge=merge,
        sensor=sensor,
        episode=episode,
        description=str(head.get("description", "")),
        actions=actions,
        traffic=traffic,
        lanes=frame.n_lanes if frame else 1,
        route=frame.route if frame else (),
        rules=kind,
        additional=additional,
    )


def _objects(p: Problems, config: Mapping) -> tuple[ObjectOfInterest, ...]:
    entries = config.get("objects", [])
    if not isinstance(entries, list) or not all(isinstance(e, dict) for e in entries):
        p.add("objects", "must be an array of tables [[objects]]")
        return ()
    out = []
    for i, entry in enumerate(entries):
        p.unknown(f"objects[{i}]", entry, {"id", "role"})
        object_id = p.string(entry, f"objects[{i}]", "id")
        role = p.choice(entry, f"objects[{i}]", "role", ROLES)
        if object_id is not None and role is not None:
            out.append(ObjectOfInterest(object_id, role))
    return tuple(out)


def _episode(p: Problems, table: Mapping, needed: dict[str, bool]) -> EpisodeSpec:
    p.unknown("episode", table, _EPISODE_FIELDS)
    names = {"end_after_merge_s": "end_after_merge_s", "end_s_m": "end_s_m"}
    if "end_x_m" in table:  # the older name of end_s_m
        if "end_s_m" in table:
            p.add("episode.end_x_m", "give end_s_m only (end_x_m is its older name)")
        table = {**table, "end_s_m": table["end_x_m"]}
        names["end_s_m"] = "end_x_m"
    max_time = p.number(table, "episode", "max_time_s", finite_positive, "a finite number > 0 [s]")
    values: dict[str, float | None] = {}
    for key, unit, rule in (
        ("end_after_merge_s", "s", "after-merge"),
        ("end_s_m", "m, road coordinate", "ego-reaches"),
    ):
        if key in needed:
            values[key] = p.number(
                {names[key]: table.get(key)},
                "episode",
                names[key],
                finite_positive,
                f"a finite number > 0 [{unit}]",
            )
        elif key in table:
            p.add(
                f"episode.{names[key]}",
                f"no end rule uses it: add {rule!r} to episode.end, or leave it out",
            )
    return EpisodeSpec(max_time_s=max_time or 1.0, **values)


def _actions(p: Problems, config: Mapping) -> str:
    table = p.table(config, "planner")
    p.unknown("planner", table, {"actions"})
    return (
        p.choice(table, "planner", "actions", SCENARIO_ACTION_SPACES, default="lane-keep")
        or "lane-keep"
    )


def _files(
    p: Problems, folder: Path, toml_path: Path, head: Mapping
) -> tuple[Path, Path, tuple[Path, ...]] | None:
    try:
        if "sumocfg" in head:
            cfg_path = folder / str(head["sumocfg"])
            if not cfg_path.is_file():
                p.add("scenario.sumocfg", f"{cfg_path} does not exist: name a .sumocfg in {folder}")
                return None
            net, routes = read_sumocfg(cfg_path)
            warn_if_stale(folder, net)
            return cfg_path, net, routes
        return build_from_sources(folder, toml_path)
    except ScenarioError as exc:
        p.absorb(exc)
        return None


def _road(
    p: Problems,
    net: Path,
    routes: tuple[Path, ...],
    ego_id: str | None,
    objects: tuple[ObjectOfInterest, ...],
    merge_table,
) -> tuple[RouteFrame | None, MergeSpec | None]:
    """The vehicles' ids, the road frame on the ego's route and the merge."""
    try:
        known = route_ids(routes)
        paths = vehicle_routes(routes)
    except ScenarioError as exc:
        p.absorb(exc)
        return None, None
    for field, vid in [("ego.id", ego_id)] + [
        (f"objects[{i}].id", o.id) for i, o in enumerate(objects)
    ]:
        if vid is not None and vid not in known:
            p.add(
                field,
                f"no vehicle {vid!r} in the route files "
                f"{[r.name for r in routes]}; known ids: {sorted(known)}",
            )
    if ego_id in {o.id for o in objects}:
        p.add("objects", f"the ego {ego_id!r} cannot be an object")
    if ego_id is None or ego_id not in known:
        return None, None
    if ego_id not in paths:
        p.add(
            "ego.id",
            f"the ego {ego_id!r} needs a route of edges in the route files "
            f"(a route= reference or a nested <route>), not a trip",
        )
        return None, None
    try:
        frame = RouteFrame.from_net(net_of(net), paths[ego_id])
    except NetGeometryError as exc:
        p.add("ego.route", f"{exc} ({net.name})")
        return None, None
    merger = next((o for o in objects if o.role == MERGING), None)
    merge = None
    if merger is not None and merger.id in known:
        merge = _merge(p, frame, paths.get(merger.id), merger.id)
    _check_merge_table(p, merge_table, merge)
    return frame, merge


def _merge(
    p: Problems, frame: RouteFrame, route: tuple[str, ...] | None, merger_id: str
) -> MergeSpec | None:
    where = f"objects (merging-vehicle {merger_id!r})"
    if route is None:
        p.add(where, "the merging vehicle needs a route of edges in the route files")
        return None
    try:
        found = frame.merge_from(route)
    except NetGeometryError as exc:
        p.add(where, str(exc))
        return None
    if found is None:
        p.add(
            where,
            f"its route {list(route)} never joins the ego's route "
            f"{list(frame.route)} from another edge: a merging vehicle must come "
            f"onto the ego's road",
        )
        return None
    frame.set_merge(found)
    join = next(i for i, e in enumerate(route) if e in frame.edge_offsets)
    return MergeSpec(found.junction, float(found.s_m), tuple(route[:join]), found.road_lane)


def _check_merge_table(p: Problems, table, merge: MergeSpec | None) -> None:
    """[merge] is optional: what it gives must agree with what the net says."""
    if table is None:
        return
    if not isinstance(table, dict):
        p.add("merge", "must be a table [merge]")
        return
    p.unknown("merge", table, {"node", "x_m", "ramp_edges", "target_lane"})
    if merge is None:
        p.add(
            "merge",
            "no merging vehicle joins the ego's route, so there is no merge to "
            "describe: leave [merge] out",
        )
        return
    derived = {
        "node": merge.node,
        "ramp_edges": list(merge.ramp_edges),
        "target_lane": merge.target_lane,
    }
    for key, value in derived.items():
        if key in table and table[key] != value:
            p.add(
                f"merge.{key}",
                f"{table[key]!r} disagrees with the net, which gives "
                f"{value!r} (leave it out: it comes from the net)",
            )
    if "x_m" in table:
        x = as_float(table["x_m"])
        if x is None or not math.isfinite(x) or abs(x - merge.x_m) > MERGE_TOLERANCE_M:
            p.add(
                "merge.x_m",
                f"{table['x_m']!r} is not the net's merge point "
                f"s = {merge.x_m:.2f} m (junction {merge.node!r}); leave it "
                f"out: it comes from the net",
            )


def _traffic(
    p: Problems, table, routes: tuple[Path, ...], frame: RouteFrame | None
) -> TrafficSpec | None:
    if table is None:
        return None
    if not isinstance(table, dict):
        p.add("traffic", "must be a table [traffic]")
        return None
    p.unknown("traffic", table, _TRAFFIC_FIELDS)
    lanes = frame.n_lanes if frame else 1
    density, lane_list, from_m, to_m = _traffic_where(
        p, table, lanes, frame.length_m if frame else math.inf
    )
    vtype, route = _traffic_names(p, table, routes)
    clear = p.number(
        table,
        "traffic",
        "ego_clear_m",
        finite_nonnegative,
        "a finite number >= 0 [m]",
        default=50.0,
    )
    alongside = p.lane_list(table, "traffic", "alongside_lanes", lanes, default=[])
    seed = table.get("seed")
    if seed is not None and (not isinstance(seed, int) or isinstance(seed, bool) or seed < 0):
        p.add(
            "traffic.seed",
            f"{seed!r}: must be an integer >= 0 (or left out: the episode's SUMO seed)",
        )
    inflow = p.number(
        table,
        "traffic",
        "inflow_speed_mps",
        finite_nonnegative,
        "a finite number >= 0 [m/s] (0: no inflow)",
        default=0.0,
    )
    if (
        p
        or density is None
        or lane_list is None
        or vtype is None
        or route is None
        or clear is None
        or alongside is None
        or inflow is None
        or from_m is None
        or to_m is None
    ):
        return None
    return TrafficSpec(
        density + 0.0, lane_list, from_m, to_m, vtype, route, clear, alongside, seed, inflow
    )


def _traffic_where(
    p: Problems, table: dict, lanes: int, length: float
) -> tuple[float | None, tuple[int, ...] | None, float | None, float | None]:
    """[traffic]'s density, lanes and stretch (from_m, to_m) of the ego's route, of
    length `length` [m] (None: a problem, in p)."""
    density = p.number(
        table,
        "traffic",
        "density_per_km",
        DENSITY_RULE.allows,
        f"{DENSITY_RULE.allowed} ({DENSITY_RULE.unit})",
    )
    lane_list = p.lane_list(table, "traffic", "lanes", lanes)
    bounds = [
        p.number(
            table,
            "traffic",
            key,
            lambda v: finite_nonnegative(v) and v <= length,
            f"a finite number >= 0 [m] within the ego's route (0 .. {length:.2f})",
        )
        for key in ("from_m", "to_m")
    ]
    from_m, to_m = bounds
    if from_m is not None and to_m is not None and to_m <= from_m:
        p.add("traffic.to_m", f"{to_m} must be > from_m ({from_m})")
    return density, lane_list, from_m, to_m


def _traffic_names(
    p: Problems, table: dict, routes: tuple[Path, ...]
) -> tuple[str | None, str | None]:
    """[traffic]'s vtype and route, each one the route files define (None: a problem)."""
    vtype = p.string(table, "traffic", "vtype")
    route = p.string(table, "traffic", "route")
    defined = route_definitions(routes)
    for key, value, tags in (
        ("vtype", vtype, ("vType", "vTypeDistribution")),
        ("route", route, ("route",)),
    ):
        known = sorted(i for tag in tags for i in defined.get(tag, ()))
        if value is not None and value not in known:
            p.add(
                f"traffic.{key}",
                f"no {'/'.join(tags)} {value!r} in the route files; known: {known}",
            )
    return vtype, route
