"""A user's own network, from scratch (issue 18): nodes, edges, routes and a scenario.toml
that declares its roles and end rules, run by `raqmdp run FOLDER` with no Python; and one
message for every problem of a scenario.toml."""

from __future__ import annotations

import csv
import subprocess
import sys
from pathlib import Path

import pytest
from repo_paths import REPO

from raqmdp.cosim.scenario import ScenarioError, load_scenario

NODES = """<nodes>
    <node id="west" x="-250.0" y="400.0"/>
    <node id="bend" x="150.0" y="700.0"/>
    <node id="east" x="900.0" y="900.0"/>
</nodes>
"""
# two edges, the first curved (a shape), running north-east: nothing along +x from 0
EDGES = """<edges>
    <edge id="approach" from="west" to="bend" numLanes="2" speed="33.33"
          shape="-250.0,400.0 -100.0,560.0 50.0,660.0 150.0,700.0"/>
    <edge id="onward" from="bend" to="east" numLanes="2" speed="33.33"/>
</edges>
"""
ROUTES = """<routes>
    <vType id="car" length="5" width="1.8" minGap="2" carFollowModel="IDM" accel="2"
           decel="4" emergencyDecel="8" maxSpeed="29.17" speedDev="0"/>
    <vType id="egotype" length="5" width="1.8" accel="10" decel="10" emergencyDecel="10"
           maxSpeed="40" speedDev="0"/>
    <route id="r" edges="approach onward"/>
    <vehicle id="me" type="egotype" route="r" depart="0" departLane="0" departPos="20"
             departSpeed="25"/>
    <vehicle id="broken-down" type="car" depart="0" departLane="0" departPos="130"
             departSpeed="0">
        <route edges="onward"/>
        <stop lane="onward_0" endPos="130" duration="10000"/>
    </vehicle>
</routes>
"""
SCENARIO = """[scenario]
name = "my-road"
description = "a broken-down car beyond a bend, on a road running north-east"

[ego]
id = "me"

[[objects]]
id = "broken-down"
role = "stationary-object"

[sensor]
range_m = 80.0

[episode]
max_time_s = 40.0
end = ["stopped-behind-object", "passed-object"]
metric_window = "before-detection"
"""


def _folder(tmp_path: Path, scenario: str = SCENARIO) -> Path:
    folder = tmp_path / "my-road"
    folder.mkdir()
    for name, text in (
        ("my.nod.xml", NODES),
        ("my.edg.xml", EDGES),
        ("my.rou.xml", ROUTES),
        ("scenario.toml", scenario),
    ):
        (folder / name).write_text(text)
    return folder


def test_a_network_from_scratch_loads_as_declared(tmp_path, monkeypatch):
    monkeypatch.setenv("RAQMDP_CACHE_DIR", str(tmp_path / "cache"))
    scenario = load_scenario(_folder(tmp_path))
    assert scenario.kind == "custom" and scenario.route == ("approach", "onward")
    assert scenario.kind_rules.end == ("stopped-behind-object", "passed-object")
    frame = scenario.frame()
    onward = frame.edge_offsets["onward"]
    assert onward > 400.0  # the curved first edge, longer than its chord
    obstacle = frame.position_m("onward_0", 130.0, *frame.net.lanes["onward_0"].point_at(130.0))
    assert obstacle == pytest.approx(onward + 130.0, abs=1e-6)


@pytest.mark.sumo
def test_a_network_from_scratch_runs_with_no_python(tmp_path):
    folder = _folder(tmp_path)
    out = tmp_path / "rows.csv"
    done = subprocess.run(
        [
            sys.executable,
            "-m",
            "runners.cli",
            "run",
            str(folder),
            "--planner",
            "ra-qmdp",
            "--seed",
            "1",
            "--out",
            str(out),
        ],
        capture_output=True,
        text=True,
        timeout=300,
        env={"RAQMDP_CACHE_DIR": str(tmp_path / "cache"), "PATH": "/usr/bin:/bin"},
        cwd=REPO,
    )
    assert done.returncode == 0, done.stderr
    with open(out, newline="") as handle:
        (row,) = list(csv.DictReader(handle))
    assert row["status"] == "ok" and row["crashed"] == "False"
    assert row["end_reason"] == "stopped behind the object"
    assert float(row["first_detection_gap_m"]) > 0.0 and float(row["final_gap_m"]) < 20.0


def test_three_missing_fields_are_named_in_one_message(tmp_path):
    text = (
        SCENARIO.replace('id = "me"\n', "")
        .replace("range_m = 80.0\n", "")
        .replace("max_time_s = 40.0\n", "")
    )
    with pytest.raises(ScenarioError) as info:
        load_scenario(_folder(tmp_path, text))
    fields = [field for field, _ in info.value.problems]
    assert fields == ["ego.id", "episode.max_time_s", "sensor.range_m"]
    message = str(info.value)
    assert message.startswith(str(tmp_path / "my-road" / "scenario.toml"))
    assert "3 problems" in message and all(f in message for f in fields)
    assert message.split("scenario.toml: ", 1)[1].count("missing") == 3


def test_missing_tables_report_their_fields(tmp_path):
    text = SCENARIO.split("[sensor]")[0]  # no [sensor], no [episode]
    with pytest.raises(ScenarioError) as info:
        load_scenario(_folder(tmp_path, text))
    assert [f for f, _ in info.value.problems] == ["episode.max_time_s", "sensor.range_m"]


def test_the_cli_prints_every_problem_on_one_line_and_exits_2(tmp_path):
    text = SCENARIO.replace("range_m = 80.0\n", "range_m = -1\n").replace(
        'end = ["stopped-behind-object", "passed-object"]', 'end = ["after-merge"]'
    )
    folder = _folder(tmp_path, text)
    done = subprocess.run(
        [sys.executable, "-m", "runners.cli", "run", str(folder), "--planner", "idm"],
        capture_output=True,
        text=True,
        timeout=120,
        cwd=REPO,
    )
    assert done.returncode == 2
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in done.stderr
    assert "sensor.range_m" in lines[0] and "episode.end" in lines[0]
    assert "end_after_merge_s" in lines[0]  # the rule needs its field


def test_a_custom_kind_needs_the_role_its_rule_needs(tmp_path):
    text = SCENARIO.replace('role = "stationary-object"', 'role = "merging-vehicle"')
    with pytest.raises(ScenarioError, match="episode.end.*stationary-object"):
        load_scenario(_folder(tmp_path, text))
