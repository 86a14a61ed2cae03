"""Lane changes planned by RA-QMDP and executed in SUMO (issue 12, "what it must show"):
short episodes of the lane scenarios through the sweep's episode function."""

import pytest

from runners.sweeps.episodes import run_episode

pytestmark = pytest.mark.filterwarnings("ignore::DeprecationWarning")


def episode(scenario, **keys):
    return run_episode({"scenario": scenario, "planner": "ra-qmdp", "seed": 1, **keys})


@pytest.fixture(scope="module")
def free_lanes():
    return {
        actions: episode("stationary-object-lanes", actions=actions)
        for actions in ("lane-change", "lane-keep")
    }


def test_passes_the_object_by_a_lane_change_when_a_lane_is_free(free_lanes):
    row = free_lanes["lane-change"]
    assert row["status"] == "ok" and row["crashed"] is False
    assert row["end_reason"] == "passed the object"
    assert row["lane_changes"] >= 1 and row["unsafe_lane_changes"] == 0
    assert row["aborted_lane_changes"] == 0


def test_lane_changes_buy_speed_over_lane_keeping(free_lanes):
    keep = free_lanes["lane-keep"]
    assert keep["crashed"] is False and keep["lane_changes"] == 0
    assert keep["end_reason"] == "stopped behind the object"
    assert free_lanes["lane-change"]["v_mean_stretch_mps"] > keep["v_mean_stretch_mps"] + 1.0


def test_does_not_change_into_the_vehicles_beside_it():
    row = episode("stationary-object-lanes-blocked")
    assert row["status"] == "ok" and row["crashed"] is False
    assert row["lane_changes"] == 0
    assert row["end_reason"] == "stopped behind the object"
