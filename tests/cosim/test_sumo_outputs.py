"""SUMO's own outputs per episode: FCD, SSM (min_ttc_s), tripinfo; sumo_seed; --sumo-args."""

import xml.etree.ElementTree as ET

import pytest

from runners.sweeps.episodes import run_episode
from runners.sweeps.grid_file import GridError, episode_key, normalize_value
from runners.sweeps.scenarios import identify
from runners.sweeps.sumo_outputs import min_ttc_s


def test_output_and_args_values_are_checked():
    assert normalize_value("sumo_outputs", "ssm, fcd") == "fcd,ssm"  # canonical order
    for bad in ("fcd,video", "", 3):
        with pytest.raises(GridError):
            normalize_value("sumo_outputs", bad)
    assert normalize_value("sumo_args", "--lateral-resolution  0.8") == "--lateral-resolution 0.8"
    with pytest.raises(GridError, match="not SUMO options"):
        normalize_value("sumo_args", "rm -rf /")
    base = {"scenario": "stationary-object", "planner": "idm", "seed": 0, "sumo_outputs": "ssm"}
    assert episode_key(base) == episode_key({**base, "sumo_output_dir": "/elsewhere"})


@pytest.mark.sumo
def test_fcd_and_ssm_are_written_and_parsed_back(tmp_path):
    config = {
        "scenario": "stationary-object",
        "planner": "mcts-p0",
        "seed": 1,
        "sensor_range_m": 60.0,
        "queries": 2000,
        "sumo_outputs": "fcd,ssm,tripinfo",
        "sumo_output_dir": str(tmp_path),
    }
    row = run_episode(config)
    key = episode_key(config, identify("stationary-object").hash)
    files = {p.name for p in tmp_path.iterdir()}
    assert files == {f"{key}.fcd.xml", f"{key}.ssm.xml", f"{key}.tripinfo.xml"}
    ttc = min_ttc_s(tmp_path / f"{key}.ssm.xml", "ego")
    assert ttc is not None and row["min_ttc_s"] == pytest.approx(ttc)
    conflicts = list(ET.parse(tmp_path / f"{key}.ssm.xml").getroot().iter("conflict"))
    assert conflicts and all(c.get("ego") == "ego" for c in conflicts)
    ego_points = [
        v
        for t in ET.parse(tmp_path / f"{key}.fcd.xml").getroot().iter("timestep")
        for v in t.iter("vehicle")
        if v.get("id") == "ego"
    ]
    assert len(ego_points) > 100
    assert isinstance(row["sumo_seed"], int) and row["sumo_seed"] > 0


@pytest.mark.sumo
def test_sumo_rejects_a_bad_option_as_a_bad_input():
    with pytest.raises(ValueError, match="SUMO could not load"):
        run_episode(
            {
                "scenario": "stationary-object",
                "planner": "idm",
                "seed": 0,
                "sumo_args": "--no-such-option 3",
            }
        )


@pytest.mark.sumo
def test_emission_lane_changes_unfinished_trips_and_a_pattern_are_written(tmp_path):
    config = {
        "scenario": "stationary-object-lanes",
        "planner": "sumo",
        "seed": 1,
        "sumo_outputs": "tripinfo,emission,lanechange",
        "sumo_output_dir": str(tmp_path),
        "sumo_args": "--queue-output {episode}.queue.xml",
    }
    row = run_episode(config)
    key = episode_key(config, identify("stationary-object-lanes").hash)
    names = {f"{key}.{n}.xml" for n in ("tripinfo", "emission", "lanechange", "queue")}
    assert {p.name for p in tmp_path.iterdir()} == names
    assert sorted(row["sumo_output_files"].split()) == sorted(str(tmp_path / n) for n in names)
    trips = {
        t.get("id"): t
        for t in ET.parse(tmp_path / f"{key}.tripinfo.xml").getroot().iter("tripinfo")
    }
    assert "ego" in trips  # the episode ended with the ego still driving: written anyway
    emitted = [
        v
        for t in ET.parse(tmp_path / f"{key}.emission.xml").getroot().iter("timestep")
        for v in t.iter("vehicle")
        if v.get("id") == "ego"
    ]
    assert len(emitted) > 100 and float(emitted[-1].get("CO2")) > 0
    changes = [
        c
        for c in ET.parse(tmp_path / f"{key}.lanechange.xml").getroot().iter("change")
        if c.get("id") == "ego"
    ]
    assert changes  # the sumo planner passes the stationary object on the other lane
    assert ET.parse(tmp_path / f"{key}.queue.xml").getroot().tag == "queue-export"


def test_the_pattern_names_the_option_it_follows(tmp_path):
    from runners.sweeps.sumo_outputs import expand_pattern

    words, named = expand_pattern(["--a", "1", "--queue-output", "{episode}.q.xml"], tmp_path / "k")
    assert words == ["--a", "1", "--queue-output", str(tmp_path / "k.q.xml")]
    assert named == {"queue-output": tmp_path / "k.q.xml"}


def test_an_output_in_sumo_args_needs_the_per_episode_name():
    with pytest.raises(GridError, match="--queue-output is one of SUMO's output options"):
        normalize_value("sumo_args", "--queue-output q.xml")
    assert (
        normalize_value("sumo_args", "--queue-output {episode}.q.xml")
        == "--queue-output '{episode}.q.xml'"
    )
    assert normalize_value("sumo_args", "--queue-output={episode}.q.xml")
    with pytest.raises(GridError, match="--seed is one of SUMO's random number"):
        normalize_value("sumo_args", "--seed {episode}")  # only outputs and file names
