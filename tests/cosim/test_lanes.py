"""The multi-lane scenarios (issue 12): loading and validation, generated traffic, the
kinds' end rules, the lane metrics on hand-made snapshots, the traffic_density key, and
short SUMO runs with the idm and sumo planners (each in a spawned process)."""

from __future__ import annotations

import math
import multiprocessing
import shutil
import xml.etree.ElementTree as ET
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import pytest
from repo_paths import LIBRARY

from raqmdp.cosim.kinds import KINDS, PASSED_OBJECT_M, scenario_kind
from raqmdp.cosim.metrics import UNSAFE_TTC_S, EpisodeMetrics
from raqmdp.cosim.scenario import ScenarioError, check_route_order, load_scenario, with_overrides
from raqmdp.cosim.traffic import MIN_SPACING_M, place, with_traffic
from raqmdp.tree.models import safe_distance
from raqmdp.world import VehicleTruth, WorldSnapshot

NEW = (
    "stationary-object-lanes",
    "stationary-object-lanes-blocked",
    "dense-highway",
    "highway-ramp-lanes",
)


def _copy(name: str, tmp_path: Path) -> Path:
    folder = tmp_path / name
    shutil.copytree(LIBRARY / name, folder)
    return folder


def _edit(path: Path, old: str, new: str) -> None:
    text = path.read_text()
    assert old in text, f"{old!r} not in {path.name}"
    path.write_text(text.replace(old, new, 1))


# ---------------------------------------------------------------------------- loading


def test_new_scenarios_load_with_lanes_kinds_and_actions():
    got = {n: load_scenario(n) for n in NEW}
    assert {n: (s.kind, s.lanes, s.actions) for n, s in got.items()} == {
        "stationary-object-lanes": ("stationary-object", 3, "lane-change"),
        "stationary-object-lanes-blocked": ("stationary-object", 3, "lane-change"),
        "dense-highway": ("highway", 3, "lane-change"),
        "highway-ramp-lanes": ("highway-ramp", 2, "lane-change"),
    }
    assert got["dense-highway"].episode.end_x_m == 3900.0
    assert got["dense-highway"].traffic.density_per_km == 20.0
    assert got["stationary-object-lanes"].traffic.lanes == (0, 2)
    assert got["highway-ramp-lanes"].traffic is None
    for old in ("stationary-object", "highway-ramp"):  # experiments 1 and 2 unchanged
        s = load_scenario(old)
        assert (s.actions, s.traffic, s.lanes) == ("lane-keep", None, 2)


@pytest.mark.parametrize(
    "name, old, new, field",
    [
        (
            "stationary-object-lanes",
            'actions = "lane-change"',
            'actions = "teleport"',
            "planner.actions",
        ),
        ("stationary-object-lanes", 'actions = "lane-change"', "actions = 3", "planner.actions"),
        (
            "stationary-object-lanes",
            'actions = "lane-change"',
            'action = "lane-change"',
            "planner.action",
        ),
        (
            "stationary-object-lanes",
            "density_per_km = 0.0",
            "density_per_km = -5.0",
            "traffic.density_per_km",
        ),
        (
            "stationary-object-lanes",
            "density_per_km = 0.0",
            'density_per_km = "dense"',
            "traffic.density_per_km",
        ),
        ("stationary-object-lanes", "lanes = [0, 2]", "lanes = [0, 3]", "traffic.lanes"),
        ("stationary-object-lanes", "lanes = [0, 2]", "lanes = [0, 0]", "traffic.lanes"),
        ("stationary-object-lanes", 'vtype = "idm"', 'vtype = "truck"', "traffic.vtype"),
        ("stationary-object-lanes", 'route = "main"', 'route = "side"', "traffic.route"),
        ("stationary-object-lanes", "to_m = 1190.0", "to_m = 5.0", "traffic.to_m"),
        ("stationary-object-lanes", "to_m = 1190.0", "to_m = 1500.0", "traffic.to_m"),
        (
            "stationary-object-lanes",
            "inflow_speed_mps = 29.17",
            "inflow_speed_mps = -1",
            "traffic.inflow_speed_mps",
        ),
        (
            "stationary-object-lanes",
            "max_time_s = 60.0",
            "max_time_s = 60.0\nend_x_m = 900.0",
            "episode.end_x_m",
        ),
        (
            "stationary-object-lanes",
            'role = "stationary-object"',
            'role = "merging-vehicle"',
            "objects[0].role",
        ),
        ("dense-highway", "end_s_m = 3900.0", "", "episode.end_s_m"),
        ("dense-highway", "end_s_m = 3900.0", "end_s_m = -1.0", "episode.end_s_m"),
        ("dense-highway", "end_s_m = 3900.0", "end_x_m = -1.0", "episode.end_x_m"),
        (
            "dense-highway",
            "max_time_s = 240.0",
            "max_time_s = 240.0\nend_after_merge_s = 5.0",
            "episode.end_after_merge_s",
        ),
    ],
)
def test_bad_lane_fields_name_file_and_field(tmp_path, name, old, new, field):
    folder = _copy(name, tmp_path)
    _edit(folder / "scenario.toml", old, new)
    with pytest.raises(ScenarioError) as info:
        load_scenario(folder)
    assert info.value.field == field
    assert info.value.path == str(folder / "scenario.toml")


def test_bad_action_space_says_what_is_allowed(tmp_path):
    folder = _copy("stationary-object-lanes", tmp_path)
    _edit(folder / "scenario.toml", 'actions = "lane-change"', 'actions = "lane-swap"')
    with pytest.raises(ScenarioError, match="lane-keep.*lane-change"):
        load_scenario(folder)


def test_every_kind_is_registered_once():
    assert tuple(KINDS) == ("stationary-object", "highway-ramp", "highway")
    with pytest.raises(ValueError, match="not one of"):
        scenario_kind("roundabout")


# ---------------------------------------------------------------------------- traffic


def _dense(density=20.0):
    return with_overrides(load_scenario("dense-highway"), traffic_density=density)


def test_traffic_is_seeded_and_matches_the_density():
    scenario = _dense(20.0)
    a, b, c = place(scenario, 7), place(scenario, 7), place(scenario, 8)
    assert a == b and a != c
    spec = scenario.traffic
    length_km = (spec.to_m - spec.from_m) / 1000.0
    for lane in spec.lanes:
        fronts = sorted(p.pos_m for p in a if p.lane == lane)
        expected = 20.0 * length_km
        clear = (2 * spec.ego_clear_m + 10.0) / ((spec.to_m - spec.from_m) / len(fronts))
        assert expected - 1 - (clear + 1 if lane == 1 else 0) <= len(fronts) <= expected + 1
        assert min(b - a for a, b in zip(fronts, fronts[1:])) >= MIN_SPACING_M - 1e-9
        assert spec.from_m <= fronts[0] and fronts[-1] <= spec.to_m
    ego_lane_fronts = [p.pos_m for p in a if p.lane == 1]  # the ego: lane 1, x = 200
    assert all(abs(x - 200.0) > spec.ego_clear_m for x in ego_lane_fronts)
    assert place(_dense(0.0), 7) == []
    assert with_traffic(_dense(0.0), 7) == _dense(0.0)  # nothing to add: unchanged


def test_traffic_route_file_is_a_sorted_copy(tmp_path):
    scenario = _dense(10.0)
    got = with_traffic(scenario, 3)
    assert got.routes != scenario.routes and got.routes[0].parent != LIBRARY / "dense-highway"
    check_route_order(got.routes[0])  # sorted by depart, as SUMO needs
    root = ET.parse(got.routes[0]).getroot()
    ids = [e.get("id") for e in root if e.tag in ("vehicle", "flow")]
    assert ids[0] == "ego" and sum(i.startswith("traffic.") for i in ids) == len(place(scenario, 3))
    assert {i for i in ids if i.startswith("inflow.")} == {"inflow.0", "inflow.1", "inflow.2"}
    assert with_traffic(scenario, 3).routes == got.routes  # keyed by content
    source = (LIBRARY / "dense-highway" / "dense-highway.rou.xml").read_text()
    assert "traffic.0." not in source  # the user's folder is never written


def test_alongside_lanes_put_a_vehicle_next_to_the_ego(tmp_path):
    folder = _copy("stationary-object-lanes", tmp_path)
    _edit(folder / "scenario.toml", "# alongside_lanes = [2]", "alongside_lanes = [2]")
    scenario = with_overrides(load_scenario(folder), traffic_density=30.0)
    placed = place(scenario, 1)
    side = [p for p in placed if p.id == "alongside.2"]
    assert side and (side[0].lane, side[0].pos_m, side[0].speed) == (2, 100.0, "29.17")
    others = [p.pos_m for p in placed if p.lane == 2 and p.id != "alongside.2"]
    assert all(abs(x - 100.0) >= MIN_SPACING_M for x in others)


def test_traffic_density_errors_name_the_field():
    with pytest.raises(ScenarioError, match="traffic_density") as info:
        with_overrides(load_scenario("dense-highway"), traffic_density=-1.0)
    assert info.value.field == "traffic_density"
    with pytest.raises(ScenarioError, match="no \\[traffic\\] table"):
        with_overrides(load_scenario("stationary-object"), traffic_density=10.0)
    assert with_overrides(load_scenario("stationary-object"), traffic_density=0.0).traffic is None
    with pytest.raises(ScenarioError, match="at most 100"):
        place(_dense(150.0), 1)


def test_traffic_density_key_is_a_checked_config_field():
    from runners.sweeps.episodes import build_config, checked_config, config_columns
    from runners.sweeps.fields import BY_NAME

    assert BY_NAME["traffic_density"].flag == "--traffic-density"
    for bad in (-1.0, "dense", True, math.inf):
        with pytest.raises(ValueError, match="traffic_density"):
            checked_config({"scenario": "dense-highway", "traffic_density": bad})
    episode = build_config({"scenario": "dense-highway", "planner": "idm", "traffic_density": 12.5})
    assert episode.scenario.traffic.density_per_km == 12.5
    assert config_columns(episode)["traffic_density"] == 12.5
    plain = build_config({"scenario": "stationary-object", "planner": "idm"})
    assert config_columns(plain)["traffic_density"] is None


# ---------------------------------------------------------------------------- kinds


def vt(vid, x, v, lane=0, road_from=-math.inf):
    return VehicleTruth(vid, x, v, 0.0, 5.0, lane, "e", -math.inf, lane, road_from)


class _S:  # the few Scenario attributes the kinds read
    def __init__(self, objects=(), **episode):
        from raqmdp.cosim.scenario import EpisodeSpec, ObjectOfInterest

        self.objects = tuple(ObjectOfInterest(i, "stationary-object") for i in objects)
        self.episode = EpisodeSpec(max_time_s=60.0, **episode)


def test_stationary_kind_ends_stopped_for_a_second_or_passed():
    kind = KINDS["stationary-object"]
    end = kind.end_condition(_S(("obj",)))
    m = EpisodeMetrics(0.05, kind=kind)
    obj = vt("obj", 505.0, 0.0, lane=1)
    seen = {"obj": False}
    stopped = lambda t: WorldSnapshot(t, vt("ego", 497.0, 0.0, lane=1), (obj,))  # noqa: E731
    assert end.check(stopped(10.0), m, seen.get) is None  # not detected: no end
    seen["obj"] = True
    assert end.check(stopped(10.05), m, seen.get) is None
    assert end.check(stopped(11.0), m, seen.get) is None  # 0.95 s
    assert end.check(stopped(11.05), m, seen.get) == "stopped behind the object"
    end = kind.end_condition(_S(("obj",)))
    beside = 505.0 + PASSED_OBJECT_M + 5.0  # EV rear exactly PASSED_OBJECT_M beyond
    assert (
        end.check(WorldSnapshot(5.0, vt("ego", beside - 0.01, 20.0, lane=2), (obj,)), m, seen.get)
        is None
    )
    assert (
        end.check(WorldSnapshot(5.05, vt("ego", beside, 20.0, lane=2), (obj,)), m, seen.get)
        == "passed the object"
    )


def test_highway_kind_ends_at_the_end_of_the_stretch_and_ramp_after_the_merge():
    end = KINDS["highway"].end_condition(_S(end_s_m=900.0))
    m = EpisodeMetrics(0.05, kind=KINDS["highway"])
    assert end.check(WorldSnapshot(1.0, vt("ego", 899.9, 25.0), ()), m, None) is None
    assert (
        end.check(WorldSnapshot(1.05, vt("ego", 900.0, 25.0), ()), m, None)
        == "reached the end of the stretch"
    )
    ramp = KINDS["highway-ramp"]
    end = ramp.end_condition(_S(end_after_merge_s=2.0))
    m = EpisodeMetrics(0.05, kind=ramp, merge_x_m=100.0, merging_id="mv")
    for t, ego_x, mv_x in ((0.0, 90.0, 99.0), (0.05, 101.0, 110.0)):
        m.on_step(WorldSnapshot(t, vt("ego", ego_x, 20.0), (vt("mv", mv_x, 20.0, 0, 100.0),)), 0.0)
    assert m.merge_instant_s == 0.05
    assert end.check(WorldSnapshot(2.0, vt("ego", 140.0, 20.0), ()), m, None) is None
    assert end.check(WorldSnapshot(2.1, vt("ego", 141.0, 20.0), ()), m, None) == "after the merge"


# ---------------------------------------------------------------------------- metrics


def test_lane_change_time_per_lane_and_gap_in_the_current_lane_only():
    m = EpisodeMetrics(0.05, kind=KINDS["highway"])
    slow_left = vt("left", 130.0, 20.0, lane=2)  # 25 m bumper gap ahead once the EV is there
    for k in range(4):  # 4 steps on lane 1, nobody there
        m.on_step(WorldSnapshot(k * 0.05, vt("ego", 100.0 + k, 25.0, lane=1), (slow_left,)), 0.0)
    assert m.summary()["min_gap_m"] is None  # the vehicle on lane 2 does not count
    for k in range(4, 10):  # 6 steps on lane 2, behind it
        m.on_step(WorldSnapshot(k * 0.05, vt("ego", 100.0, 25.0, lane=2), (slow_left,)), 0.0)
    s = m.summary()
    assert s["lane_changes"] == 1 and s["aborted_lane_changes"] == 0
    assert (s["time_lane0_s"], s["time_lane1_s"], s["time_lane2_s"]) == (0.0, 0.2, 0.3)
    assert s["min_gap_m"] == pytest.approx(25.0)
    assert s["min_ttc_lane_s"] == pytest.approx(25.0 / 5.0)  # closing at 25 - 20 m/s
    # 25 m < s*(25, 20) (about 60 m): the change into that gap is unsafe
    assert safe_distance(25.0, 20.0) > 25.0 and s["unsafe_lane_changes"] == 1
    assert s["v_mean_stretch_mps"] == pytest.approx(25.0)


def test_unsafe_by_ttc_and_safe_change_and_follower_ttc():
    m = EpisodeMetrics(0.05, kind=KINDS["highway"])
    far_ahead = vt("a", 400.0, 30.0, lane=1)  # leader faster: never closing
    follower = vt("f", 85.0, 30.0, lane=1)  # 110 m behind the EV's rear, 10 m/s faster
    m.on_step(WorldSnapshot(0.0, vt("ego", 200.0, 20.0, lane=0), (far_ahead, follower)), 0.0)
    m.on_step(WorldSnapshot(0.05, vt("ego", 200.0, 20.0, lane=1), (far_ahead, follower)), 0.0)
    s = m.summary()
    gap = 200.0 - 5.0 - 85.0
    assert gap >= safe_distance(30.0, 20.0)  # the gap is RSS-safe ...
    assert gap / 10.0 > UNSAFE_TTC_S  # ... and the TTC 11 s
    assert s["lane_changes"] == 1 and s["unsafe_lane_changes"] == 0
    assert s["min_ttc_lane_s"] == pytest.approx(11.0)
    m2 = EpisodeMetrics(0.05, kind=KINDS["highway"])
    fast = vt("f", 40.0, 60.0, lane=1)  # gap 55 m, closing 40 m/s: TTC 1.375 s
    m2.on_step(WorldSnapshot(0.0, vt("ego", 100.0, 20.0, lane=0), (fast,)), 0.0)
    m2.on_step(WorldSnapshot(0.05, vt("ego", 100.0, 20.0, lane=1), (fast,)), 0.0)
    assert m2.summary()["unsafe_lane_changes"] == 1
    assert "follower" in m2.lane_change_log[0][3]


def test_aborted_lane_change_is_a_command_not_completed_in_time():
    m = EpisodeMetrics(0.05, kind=KINDS["highway"])
    m.on_lane_change_command(0.0, 1, 2, duration_s=2.0)
    m.on_lane_change_command(0.5, 1, 2, duration_s=2.0)  # the same change, repeated
    t = 0.0
    while t <= 3.05:  # deadline 2 + 1 s: passes, still on lane 1
        m.on_step(WorldSnapshot(t, vt("ego", 100.0 + t, 20.0, lane=1), ()), 0.0)
        t = round(t + 0.05, 2)
    assert m.summary()["aborted_lane_changes"] == 1
    m.on_lane_change_command(3.1, 1, 0, duration_s=2.0)  # completed after 1 s
    for t in (3.2, 4.1):
        m.on_step(WorldSnapshot(t, vt("ego", 104.0, 20.0, lane=0 if t > 4 else 1), ()), 0.0)
    s = m.summary()
    assert (s["aborted_lane_changes"], s["lane_changes"]) == (1, 1)


def test_merge_gap_only_when_the_ev_is_on_the_mvs_lane():
    m = EpisodeMetrics(0.05, kind=KINDS["highway-ramp"], merge_x_m=100.0, merging_id="mv")
    m.on_step(
        WorldSnapshot(0.0, vt("ego", 101.0, 20.0, lane=1), (vt("mv", 102.0, 22.0, 0, 100.0),)), 0.0
    )
    s = m.summary()
    assert m.merged and s["gap_at_merge_m"] is None and s["ev_speed_at_merge_mps"] == 20.0
    assert s["min_gap_m"] is None  # the MV beside the EV, on lane 0, does not count


# ---------------------------------------------------------------------------- SUMO


def _in_own_process(function, *args):
    with ProcessPoolExecutor(1, mp_context=multiprocessing.get_context("spawn")) as pool:
        return pool.submit(function, *args).result(timeout=240)


def _short_runs(names, planners, seconds, density):
    from raqmdp.cosim.episode import EpisodeConfig, run_episode

    out = {}
    for name in names:
        scenario = with_overrides(load_scenario(name), max_time_s=seconds)
        if density is not None and scenario.traffic is not None:
            scenario = with_overrides(scenario, traffic_density=density)
        for planner in planners:
            result = run_episode(EpisodeConfig(scenario, planner, seed=1))
            out[name, planner] = (result.status, result.end_reason, result.metrics)
    return out


def test_each_new_scenario_runs_with_idm_and_sumo():
    got = _in_own_process(_short_runs, NEW, ("idm", "sumo"), 3.0, 10.0)
    for (name, planner), (status, reason, metrics) in got.items():
        assert status == "ok" and reason == "time limit", (name, planner, reason)
        assert not metrics["crashed"], (name, planner)
        assert 2.9 <= metrics["sim_time_s"] <= 3.1
        assert sum(metrics[f"time_lane{i}_s"] for i in range(3)) == pytest.approx(
            metrics["sim_time_s"] + 0.05
        )
        assert metrics["v_mean_stretch_mps"] > 5.0  # moving (idm yields hard to the MV)
    # the idm planner keeps its lane; the SUMO-driven one is free to change
    assert all(m["lane_changes"] == 0 for (_, p), (_, _, m) in got.items() if p == "idm")


def _dense_lane_changes(seeds):
    from raqmdp.cosim.episode import EpisodeConfig, run_episode

    scenario = with_overrides(load_scenario("dense-highway"), max_time_s=12.0, traffic_density=10.0)
    return [run_episode(EpisodeConfig(scenario, "sumo", seed=s)).metrics for s in seeds]


def test_sumo_planner_changes_lanes_on_dense_highway():
    runs = _in_own_process(_dense_lane_changes, (1, 2, 3))
    assert any(m["lane_changes"] >= 1 for m in runs), [m["lane_changes"] for m in runs]
    assert not any(m["crashed"] for m in runs)


def _inserted_and_limits(density, seed):
    from raqmdp.cosim.session import SUMO_EGO_TYPE, SumoSession
    from raqmdp.params import IDMParams

    scenario = with_traffic(
        with_overrides(load_scenario("dense-highway"), traffic_density=density), seed
    )
    with SumoSession(scenario, seed=seed) as sim:
        sim.step()
        present = len(sim.snapshot().others)
        sim.let_sumo_drive_ego(IDMParams())
        vehicle = sim._sim().vehicle
        limits = (
            vehicle.getTypeID("ego"),
            vehicle.getAccel("ego"),
            vehicle.getDecel("ego"),
            vehicle.getEmergencyDecel("ego"),
            vehicle.getMaxSpeed("ego"),
        )
        return present, len(place(scenario, seed)), limits, SUMO_EGO_TYPE


def test_generated_traffic_is_all_inserted_at_once_and_sumo_ego_has_table_1_limits():
    present, placed, limits, ego_type = _in_own_process(_inserted_and_limits, 20.0, 5)
    assert placed > 200
    assert present == placed + 3  # and the first vehicle of each lane's inflow
    assert limits == (ego_type, 2.0, 4.0, 8.0, 29.17)


def _lanes_of_others(name, density, seconds):
    from raqmdp.cosim.session import SumoSession

    scenario = with_traffic(with_overrides(load_scenario(name), traffic_density=density), 2)
    lanes: dict[str, set[int]] = {}
    with SumoSession(scenario, seed=2) as sim:
        sim.step()
        first = {v.id for v in sim.snapshot().others}
        sim.take_control_of_ego()
        while sim.time_s < seconds:
            sim.apply_ego_acceleration(-1.0)  # the ego slows: the traffic passes it
            sim.step()
            for v in sim.snapshot().others:
                lanes.setdefault(v.id, set()).add(v.road_lane)
    return first, lanes


@pytest.mark.parametrize("name", ["stationary-object-lanes", "stationary-object-lanes-blocked"])
def test_stationary_lanes_traffic_keeps_its_lane(name):
    first, lanes = _in_own_process(_lanes_of_others, name, 20.0, 15.0)
    assert all(len(seen) == 1 for seen in lanes.values()), {
        v: s for v, s in lanes.items() if len(s) > 1
    }
    assert all(seen <= {0, 2} for v, seen in lanes.items() if v != "obstacle")
    queue = {v for v in first if v.startswith("queue.")}
    assert len(queue) == (42 if name.endswith("blocked") else 0)  # all standing at once
    assert any(v.startswith("traffic.") for v in first)


def test_the_new_followers_braking_after_a_lane_change():
    """max_follower_brake_mps2: the hardest braking of the vehicle behind the EV in its
    new lane within FOLLOWER_WATCH_S of the change; empty without a change."""
    from dataclasses import replace

    from raqmdp.cosim.metrics import FOLLOWER_WATCH_S

    m = EpisodeMetrics(0.05, kind=KINDS["highway"])
    m.on_step(WorldSnapshot(0.0, vt("ego", 100.0, 25.0, lane=1), ()), 0.0)
    assert m.summary()["max_follower_brake_mps2"] is None
    behind = vt("behind", 80.0, 27.0, lane=2)
    far_behind = vt("far", 40.0, 27.0, lane=2)  # not the new follower: never counted
    for k, (a_near, a_far) in enumerate([(0.0, -6.0), (-2.5, -6.0), (-4.0, -6.0)]):
        t = 0.05 * (k + 1)
        m.on_step(
            WorldSnapshot(
                t,
                vt("ego", 101.0 + k, 25.0, lane=2),
                (replace(behind, accel_mps2=a_near), replace(far_behind, accel_mps2=a_far)),
            ),
            0.0,
        )
    assert m.summary()["max_follower_brake_mps2"] == 4.0
    late = FOLLOWER_WATCH_S + 1.0  # after the watch: its braking no longer counts
    m.on_step(
        WorldSnapshot(late, vt("ego", 120.0, 25.0, lane=2), (replace(behind, accel_mps2=-7.0),)),
        0.0,
    )
    m.on_step(
        WorldSnapshot(
            late + 0.05, vt("ego", 121.0, 25.0, lane=2), (replace(behind, accel_mps2=-7.0),)
        ),
        0.0,
    )
    assert m.summary()["max_follower_brake_mps2"] == 4.0
