"""Scenario loading and validation (no SUMO started; netconvert runs once)."""

from __future__ import annotations

import math
import pickle
import re
import shutil
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest
from repo_paths import LIBRARY

from raqmdp.cosim.scenario import ScenarioError, load_scenario, scenarios_dir, with_overrides


def _copy(name: str, tmp_path: Path) -> Path:
    folder = tmp_path / name
    shutil.copytree(LIBRARY / name, folder)
    return folder


def _edit(path: Path, old: str, new: str) -> None:
    text = path.read_text()
    assert old in text, f"{old!r} not in {path.name}"
    path.write_text(text.replace(old, new, 1))


def test_stationary_object_loads():
    scenario = load_scenario("stationary-object")
    assert scenario.kind == "stationary-object"
    assert scenario.ego_id == "ego"
    assert scenario.object_with_role("stationary-object").id == "obstacle"
    assert scenario.merge is None
    assert scenario.sensor["range_m"] == 60.0
    assert scenario.sensor["detection_width_m"] == 3.0
    assert scenario.sensor["position_noise_m"] == 0.5
    assert scenario.sensor["visible_from_m"] == -math.inf
    assert scenario.episode.max_time_s == 60.0 and scenario.episode.end_after_merge_s is None
    assert scenario.net.is_file() and all(p.is_file() for p in scenario.routes)


def test_highway_ramp_loads():
    scenario = load_scenario("highway-ramp")
    assert scenario.kind == "highway-ramp"
    assert scenario.object_with_role("merging-vehicle").id == "merger"
    assert scenario.merge.node == "M" and scenario.merge.x_m == 300.0
    assert scenario.merge.ramp_edges == ("ramp",) and scenario.merge.target_lane == 0
    assert scenario.sensor["range_m"] == math.inf
    assert scenario.sensor["visible_from_m"] == pytest.approx(300.0 - 105.0)
    assert scenario.sensor["speed_bias_std_mps"] == 2.5
    assert scenario.episode.end_after_merge_s > 0


def test_load_by_path_and_env_override(tmp_path, monkeypatch):
    folder = _copy("stationary-object", tmp_path)
    assert load_scenario(folder).folder == folder.resolve()
    monkeypatch.setenv("RAQMDP_SCENARIOS_DIR", str(tmp_path))
    assert scenarios_dir() == tmp_path
    assert load_scenario("stationary-object").folder == folder.resolve()


def test_unknown_scenario_name_lists_known():
    with pytest.raises(ScenarioError, match="highway-ramp"):
        load_scenario("no-such-scenario")


def test_ramp_geometry_in_road_frame():
    """MV 105 m of driving before the merge point, EV 3 m behind it (the dilemma)."""
    scenario = load_scenario("highway-ramp")
    frame = scenario.frame()
    routes = ET.parse(scenario.routes[0]).getroot()
    depart = {v.get("id"): float(v.get("departPos")) for v in routes.iter("vehicle")}
    mv_start = frame.position_m("ramp_0", depart["merger"], math.nan, math.nan)
    assert mv_start == pytest.approx(300.0 - 105.0, abs=0.01)
    assert depart["ego"] == pytest.approx(mv_start - 3.0, abs=0.01)  # main lane: s = pos
    # continuous from the ramp into the junction and from there into main lane 0
    ramp_end = frame.position_m("ramp_0", 113.12, math.nan, math.nan)
    assert frame.position_m(":M_0_0", 0.0, 296.0, -8.04) == pytest.approx(ramp_end, abs=1e-9)
    assert frame.road_lane("ramp_0") == 0 and frame.join_s_m("ramp_0") == 300.0
    assert frame.road_lane("main_out_0") == 0 and frame.road_lane(":M_1_1") == 1
    assert frame.join_s_m("main_out_0") is None
    # the merge comes from the net: junction M's centre, the ramp's edge, lane 0
    assert scenario.merge.node == "M" and scenario.merge.x_m == 300.0
    assert scenario.merge.ramp_edges == ("ramp",) and scenario.merge.target_lane == 0


def test_plain_sources_are_built_like_the_readme_says(tmp_path, monkeypatch):
    """Without a .sumocfg the loader runs netconvert; same net as the committed one."""
    monkeypatch.setenv("RAQMDP_CACHE_DIR", str(tmp_path / "cache"))
    folder = _copy("highway-ramp", tmp_path)
    for name in ("highway-ramp.sumocfg", "highway-ramp.net.xml"):
        (folder / name).unlink()
    _edit(folder / "scenario.toml", 'sumocfg = "highway-ramp.sumocfg"\n', "")
    built = load_scenario(folder)
    assert built.net.is_file() and tmp_path / "cache" in built.net.parents
    assert built.sumocfg.is_file()

    def lanes(net: Path) -> dict[str, tuple[str, str]]:
        return {
            lane.get("id"): (lane.get("length"), lane.get("shape"))
            for lane in ET.parse(net).getroot().iter("lane")
        }

    assert lanes(built.net) == lanes(load_scenario("highway-ramp").net)


@pytest.mark.parametrize(
    "file_name",
    [
        "stationary-object.rou.xml",
        "stationary-object.net.xml",
        "stationary-object.edg.xml",
        "stationary-object.sumocfg",
    ],
)
def test_malformed_xml_names_the_file(tmp_path, file_name):
    folder = _copy("stationary-object", tmp_path)
    path = folder / file_name
    head, _, tail = path.read_text().rpartition("</")  # unclose the root element
    path.write_text(head + "<" + tail)
    with pytest.raises(ScenarioError) as info:
        load_scenario(folder)
    assert file_name in str(info.value) and "line" in str(info.value)


def test_unsorted_routes_refused(tmp_path):
    folder = _copy("highway-ramp", tmp_path)
    _edit(
        folder / "highway-ramp.rou.xml",
        'id="ego" type="ego" route="main" depart="0"',
        'id="ego" type="ego" route="main" depart="5"',
    )
    with pytest.raises(ScenarioError, match=r"highway-ramp\.rou\.xml.*merger.*sorted"):
        load_scenario(folder)


def test_unknown_ego_refused(tmp_path):
    folder = _copy("stationary-object", tmp_path)
    _edit(folder / "scenario.toml", 'id = "ego"', 'id = "hero"')
    with pytest.raises(ScenarioError, match=r"scenario\.toml: ego\.id: .*'hero'"):
        load_scenario(folder)


def test_unknown_object_refused(tmp_path):
    folder = _copy("highway-ramp", tmp_path)
    _edit(folder / "scenario.toml", 'id = "merger"', 'id = "mergr"')
    with pytest.raises(ScenarioError, match=r"objects\[0\]\.id"):
        load_scenario(folder)


@pytest.mark.parametrize(
    "old, new, field",
    [
        ("range_m = 60.0", "range_m = -1.0", "sensor.range_m"),
        ("range_m = 60.0", 'range_m = "far"', "sensor.range_m"),
        ("detection_width_m = 3.0", "detection_width_m = 0.0", "sensor.detection_width_m"),
        ("position_noise_m = 0.5", "position_noise_m = -0.1", "sensor.position_noise_m"),
        ("speed_bias_corr_s = 2.0", "speed_bias_corr_s = 0", "sensor.speed_bias_corr_s"),
        ("range_m = 60.0", "", "sensor.range_m"),
        ('visible_from_m = "-inf"', 'visible_from_m = "inf"', "sensor.visible_from_m"),
        ("speed_white_std_mps = 0.0", "speed_white_stdev = 0.0", "sensor.speed_white_stdev"),
        ("max_time_s = 60.0", "max_time_s = 0.0", "episode.max_time_s"),
        ('kind = "stationary-object"', 'kind = "roundabout"', "scenario.kind"),
    ],
)
def test_bad_value_names_the_field(tmp_path, old, new, field):
    folder = _copy("stationary-object", tmp_path)
    _edit(folder / "scenario.toml", old, new)
    with pytest.raises(ScenarioError) as info:
        load_scenario(folder)
    assert info.value.field == field
    assert str(info.value).startswith(str(folder / "scenario.toml"))
    assert re.search("must be|allowed|not one of", str(info.value))


@pytest.mark.parametrize(
    "merge, field",
    [
        ('node = "N"', "merge.node"),
        ("x_m = 250.0", "merge.x_m"),
        ('ramp_edges = ["slip"]', "merge.ramp_edges"),
        ("target_lane = 1", "merge.target_lane"),
        ("turn = 1", "merge.turn"),
    ],
)
def test_a_merge_table_must_agree_with_the_net(tmp_path, merge, field):
    """[merge] is optional (the merge comes from the net and the merger's route); what
    it gives is checked against the net."""
    folder = _copy("highway-ramp", tmp_path)
    with (folder / "scenario.toml").open("a") as f:
        f.write(f"\n[merge]\n{merge}\n")
    with pytest.raises(ScenarioError) as info:
        load_scenario(folder)
    assert info.value.field == field


def test_a_merge_table_that_agrees_is_accepted(tmp_path):
    folder = _copy("highway-ramp", tmp_path)
    with (folder / "scenario.toml").open("a") as f:
        f.write('\n[merge]\nnode = "M"\nx_m = 300.2\nramp_edges = ["ramp"]\ntarget_lane = 0\n')
    assert load_scenario(folder).merge.x_m == 300.0  # the net's, within the tolerance


def test_bad_end_after_merge_names_the_field(tmp_path):
    folder = _copy("highway-ramp", tmp_path)
    _edit(folder / "scenario.toml", "end_after_merge_s = 10.0", "end_after_merge_s = -1.0")
    with pytest.raises(ScenarioError) as info:
        load_scenario(folder)
    assert info.value.field == "episode.end_after_merge_s"


def test_error_is_a_picklable_value_error():
    error = ScenarioError("a/scenario.toml", "sensor.range_m", "must be > 0")
    assert isinstance(error, ValueError)
    again = pickle.loads(pickle.dumps(error))
    assert str(again) == "a/scenario.toml: sensor.range_m: must be > 0"


def test_with_overrides_validates():
    scenario = load_scenario("stationary-object")
    near = with_overrides(scenario, sensor={"range_m": 40.0}, max_time_s=20.0)
    assert near.sensor["range_m"] == 40.0 and near.episode.max_time_s == 20.0
    assert scenario.sensor["range_m"] == 60.0
    with pytest.raises(ScenarioError, match="sensor.range_m"):
        with_overrides(scenario, sensor={"range_m": 0.0})
