"""Line of sight in SUMO episodes (issue 19): a truck hides a car that the sensor first
sees when the truck leaves the lane (sumo_scenarios/hazard-cut-out), and the belief's
prior over what the truck may hide makes RA-QMDP keep back where MCTS-P0 does not."""

from __future__ import annotations

import shutil

import pandas as pd
import pytest
from repo_paths import LIBRARY

from runners.sweeps.episodes import run_episode

pytestmark = [pytest.mark.sumo, pytest.mark.filterwarnings("ignore::DeprecationWarning")]


def _episode(scenario: str, planner: str = "idm"):
    return run_episode({"scenario": scenario, "planner": planner, "seed": 1}, keep_trace=True)


@pytest.fixture(scope="module")
def hidden():
    return _episode("hazard-cut-out")


def test_the_car_behind_the_truck_is_first_seen_when_the_truck_leaves_the_lane(hidden):
    row, trace = hidden
    v = pd.DataFrame(list(trace.vehicles))
    truck, car = v[v.id == "truck"], v[v.id == "stopped"]
    leaves = truck[truck.road_lane == 1].time_s.min()  # SUMO: on lane 1 from this step
    first_seen = car[car.tracked].time_s.min()
    assert not car[car.time_s < leaves].tracked.any()  # hidden all along before
    assert leaves <= first_seen <= leaves + 0.5  # seen within a few frames after
    assert 80.0 < row["first_detection_gap_m"] < 130.0  # about 100 m: the reveal
    assert row["status"] == "ok" and not row["crashed"]


def test_without_line_of_sight_the_car_is_seen_at_the_range(tmp_path, hidden):
    folder = tmp_path / "hazard-cut-out"
    shutil.copytree(LIBRARY / "hazard-cut-out", folder)
    toml = folder / "scenario.toml"
    toml.write_text(toml.read_text().replace("line_of_sight = true", "line_of_sight = false"))
    row, _ = _episode(str(folder))
    assert row["first_detection_gap_m"] > 240.0  # R = 250 m: the range, not the truck
    assert row["first_detection_gap_m"] > hidden[0]["first_detection_gap_m"] + 100.0


def test_ra_qmdp_keeps_back_from_what_the_truck_may_hide():
    """A prior object just beyond the truck's front, where the lane is hidden (p = 0.1 as
    at the range): RA-QMDP drives slower before the reveal than MCTS-P0, which assumes
    nothing there, and sees the car from farther back; MCTS-P1 (p = 1) slower still.
    (Measured: v_mean 20.5 / 21.7 / 14.8 m/s, first sight at 130 / 103 / 189 m.)"""
    ra, p0, p1 = (_episode("hazard-cut-out", p)[0] for p in ("ra-qmdp", "mcts-p0", "mcts-p1"))
    assert ra["status"] == p0["status"] == p1["status"] == "ok"
    assert p1["v_mean_mps"] < ra["v_mean_mps"] < p0["v_mean_mps"] - 0.8
    assert ra["first_detection_gap_m"] > p0["first_detection_gap_m"] + 15.0
