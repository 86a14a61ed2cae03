"""SUMO's own outputs per episode: FCD, SSM (min_ttc_s), tripinfo; sumo_seed; --sumo-args."""

import xml.etree.ElementTree as ET

import pytest

from runners.sweeps.episodes import run_episode
from runners.sweeps.grid import GridError, episode_key, normalize_value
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
    config = {"scenario": "stationary-object", "planner": "mcts-p0", "seed": 1,
              "sensor_range_m": 60.0, "queries": 2000, "sumo_outputs": "fcd,ssm,tripinfo",
              "sumo_output_dir": str(tmp_path)}
    row = run_episode(config)
    key = episode_key(config, identify("stationary-object").hash)
    files = {p.name for p in tmp_path.iterdir()}
    assert files == {f"{key}.fcd.xml", f"{key}.ssm.xml", f"{key}.tripinfo.xml"}
    ttc = min_ttc_s(tmp_path / f"{key}.ssm.xml", "ego")
    assert ttc is not None and row["min_ttc_s"] == pytest.approx(ttc)
    conflicts = list(ET.parse(tmp_path / f"{key}.ssm.xml").getroot().iter("conflict"))
    assert conflicts and all(c.get("ego") == "ego" for c in conflicts)
    ego_points = [v for t in ET.parse(tmp_path / f"{key}.fcd.xml").getroot().iter("timestep")
                  for v in t.iter("vehicle") if v.get("id") == "ego"]
    assert len(ego_points) > 100
    assert isinstance(row["sumo_seed"], int) and row["sumo_seed"] > 0


@pytest.mark.sumo
def test_sumo_rejects_a_bad_option_as_a_bad_input():
    with pytest.raises(ValueError, match="SUMO could not load"):
        run_episode({"scenario": "stationary-object", "planner": "idm", "seed": 0,
                     "sumo_args": "--no-such-option 3"})
