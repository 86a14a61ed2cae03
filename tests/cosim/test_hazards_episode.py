"""The hazard library's occlusion scenarios in SUMO episodes (issue 19, items 3 and 4):
experiment 2's limited view as an embankment (highway-ramp-occluded), a stopped car behind
a curve (hazard-curve), a late merger (hazard-merge-late) and trucks hiding the lanes
beside the ego (hazard-dense-trucks). Each test checks that the occluder, not the range
or a number, decides where the hidden vehicle is first seen; the measured values are in
each scenario's README.md."""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from repo_paths import LIBRARY

from raqmdp.cosim.occluders import scenario_occluders
from raqmdp.cosim.scenario import load_scenario
from runners.sweeps.episodes import run_episode

HAZARDS = ("highway-ramp-occluded", "hazard-curve", "hazard-merge-late", "hazard-dense-trucks")


def _episode(scenario: str, planner: str = "idm"):
    return run_episode({"scenario": scenario, "planner": planner, "seed": 1}, keep_trace=True)


def _first_sight(trace, vehicle: str) -> tuple[float, float]:
    """(time_s, road coordinate s [m]) of the first frame in which `vehicle` is tracked."""
    v = pd.DataFrame(list(trace.vehicles))
    seen = v[(v.id == vehicle) & v.tracked]
    assert len(seen), f"{vehicle} never tracked"
    first = seen.sort_values("time_s").iloc[0]
    return float(first.time_s), float(first.position_m)


def _copy(tmp_path: Path, name: str, file: str, old: str, new: str) -> str:
    """A copy of a library scenario with one text replaced in one of its files."""
    folder = tmp_path / name
    shutil.copytree(LIBRARY / name, folder)
    path = folder / file
    text = path.read_text()
    assert text.count(old) == 1, f"{old!r} in {file}"
    path.write_text(text.replace(old, new))
    return str(folder)


def _without_line_of_sight(tmp_path: Path, name: str) -> str:
    return _copy(tmp_path, name, "scenario.toml", "line_of_sight = true", "line_of_sight = false")


@pytest.mark.parametrize("name", HAZARDS)
def test_every_hazard_loads_with_its_occluders_and_line_of_sight(name):
    scenario = load_scenario(LIBRARY / name)
    assert scenario.sensor["line_of_sight"] is True
    segments = scenario_occluders(LIBRARY / name)
    assert (len(segments) > 0) == (name != "hazard-dense-trucks")  # there: vehicles hide


# ---- highway-ramp-occluded: the same first sight and rows as highway-ramp's number ----


@pytest.mark.parametrize("planner", ["mcts-genie", "mcts-noisy", "ra-qmdp"])
@pytest.mark.sumo
@pytest.mark.filterwarnings("ignore::DeprecationWarning")
def test_the_embankment_gives_highway_ramps_first_sight_and_rows(planner):
    """Seed 1: the merger is first tracked in the same frame at the same s (its start,
    195 m), and the rows agree: crash and end reason exactly, min gap within 0.05 m,
    v_mean within 0.05 m/s (measured: identical but ra-qmdp's v_mean, 0.014 m/s apart)."""
    (number, t_number), (sight, t_sight) = (
        _episode(s, planner) for s in ("highway-ramp", "highway-ramp-occluded")
    )
    assert _first_sight(t_number, "merger") == _first_sight(t_sight, "merger")
    assert _first_sight(t_sight, "merger")[1] == pytest.approx(195.0, abs=0.5)
    assert sight["status"] == number["status"] == "ok"
    assert (sight["crashed"], sight["end_reason"]) == (number["crashed"], number["end_reason"])
    assert sight["min_gap_m"] == pytest.approx(number["min_gap_m"], abs=0.05)
    assert sight["v_mean_mps"] == pytest.approx(number["v_mean_mps"], abs=0.05)


@pytest.mark.sumo
@pytest.mark.filterwarnings("ignore::DeprecationWarning")
def test_a_merger_from_further_up_the_ramp_comes_out_where_the_number_shows_it(tmp_path):
    """The merger started 10.5 m further back (s = 184.5) is hidden by the embankment and
    first seen where its s is 192-195 (the ego then 8 m ahead of it: the README's table),
    by the number at the first frame with s >= 195."""
    old, new = 'departPos="12.54"', 'departPos="2.00"'
    sights = {}
    for name in ("highway-ramp", "highway-ramp-occluded"):
        _, trace = _episode(_copy(tmp_path, name, f"{name}.rou.xml", old, new))
        sights[name] = _first_sight(trace, "merger")
    assert 195.0 <= sights["highway-ramp"][1] < 196.5
    assert 191.5 <= sights["highway-ramp-occluded"][1] <= 195.5
    assert sights["highway-ramp-occluded"][0] > 0.2  # hidden for some frames first


# ---- hazard-curve: the trees on the inside of the curve, not the range, hide the car ----


@pytest.mark.sumo
@pytest.mark.filterwarnings("ignore::DeprecationWarning")
def test_the_trees_hide_the_car_behind_the_curve_until_about_75_m(tmp_path):
    """idm: the car is first detected at a gap of 60-90 m (the chord sight distance about
    75 m; measured 73 m); without the line of sight in the first frame, at the starting
    gap (223.5 m, inside R = 250 m)."""
    hidden, _ = _episode("hazard-curve")
    open_view, _ = _episode(_without_line_of_sight(tmp_path, "hazard-curve"))
    assert 60.0 < hidden["first_detection_gap_m"] < 90.0
    assert open_view["first_detection_gap_m"] > 200.0
    assert hidden["status"] == open_view["status"] == "ok"


@pytest.mark.sumo
@pytest.mark.filterwarnings("ignore::DeprecationWarning")
def test_ra_qmdp_slows_for_the_hidden_lane_before_it_sees_the_car():
    """Both see the car only through the bend (gap < 90 m); RA-QMDP keeps a prior object
    at the first hidden point of its lane and drives slower before the detection than
    MCTS-P0, which assumes nothing there (measured v_mean 22.2 vs 27.4 m/s)."""
    ra, p0 = (_episode("hazard-curve", p)[0] for p in ("ra-qmdp", "mcts-p0"))
    assert ra["status"] == p0["status"] == "ok"
    assert ra["first_detection_gap_m"] < 90.0 and p0["first_detection_gap_m"] < 90.0
    assert ra["v_mean_mps"] < p0["v_mean_mps"] - 2.0


# ---- hazard-merge-late: the merger comes out from behind the embankment late ----


@pytest.mark.parametrize("planner", ["idm", "ra-qmdp"])
@pytest.mark.sumo
@pytest.mark.filterwarnings("ignore::DeprecationWarning")
def test_the_merger_is_first_seen_about_55_m_before_the_merge(planner):
    """The merger (from s = 195, as in highway-ramp, where it is seen at once) is first
    tracked 45-60 m before the merge point s = 300 (measured 52.8 m, t = 2.45 s)."""
    row, trace = _episode("hazard-merge-late", planner)
    time_s, s_m = _first_sight(trace, "merger")
    assert 45.0 <= 300.0 - s_m <= 60.0
    assert time_s > 2.0
    assert row["status"] == "ok"


@pytest.mark.sumo
@pytest.mark.filterwarnings("ignore::DeprecationWarning")
def test_without_the_line_of_sight_the_merger_is_seen_from_its_start(tmp_path):
    _, trace = _episode(_without_line_of_sight(tmp_path, "hazard-merge-late"))
    time_s, s_m = _first_sight(trace, "merger")
    assert time_s == pytest.approx(0.05) and s_m == pytest.approx(195.0, abs=0.5)


# ---- hazard-dense-trucks: a truck hides the lane the ego would pass it in ----


def _untracked_beside(trace, within_m: float = 150.0) -> int:
    """Frames x vehicles on the right lane (0) within `within_m` (R) of the EV's front,
    not tracked (measured with the line of sight: those 60-150 m ahead, behind the
    trucks; without it: none)."""
    v = pd.DataFrame(list(trace.vehicles))
    ego = pd.DataFrame(list(trace.steps))[["time_s", "ev_position_m"]]
    near = v[v.road_lane == 0].merge(ego, on="time_s")
    near = near[np.abs(near.position_m - near.ev_position_m) < within_m]
    return int((~near.tracked.astype(bool)).sum())


@pytest.mark.sumo
@pytest.mark.filterwarnings("ignore::DeprecationWarning")
def test_the_truck_hides_the_broken_down_car_on_the_passing_lane(tmp_path):
    """idm (it stays behind the truck): the car 80 m ahead on lane 2 is first seen at
    about 60 m, once the truck has moved on (measured t = 1.2 s, 60.0 m); without the line
    of sight in the first frame at 80 m. The trucks on lane 0 hide cars there too."""
    hidden, trace = _episode("hazard-dense-trucks")
    open_view, open_trace = _episode(_without_line_of_sight(tmp_path, "hazard-dense-trucks"))
    assert _first_sight(open_trace, "obstacle")[0] == pytest.approx(0.05)
    assert _first_sight(trace, "obstacle")[0] > 0.5
    assert hidden["first_detection_gap_m"] < open_view["first_detection_gap_m"] - 10.0
    assert _untracked_beside(trace) > 0 == _untracked_beside(open_trace)


@pytest.mark.sumo
@pytest.mark.filterwarnings("ignore::DeprecationWarning")
def test_ra_qmdp_pulls_out_into_the_hidden_lane_and_comes_back():
    """With the line of sight RA-QMDP cannot see the car on lane 2 when it decides to pass
    the truck: it changes lanes, sees the car nearer than the 80 m it had at the start,
    and returns (measured: 2 lane changes, first sight 67 m, min TTC 1.47 s)."""
    row, _ = _episode("hazard-dense-trucks", "ra-qmdp")
    assert row["status"] == "ok" and not row["crashed"]
    assert row["first_detection_gap_m"] < 78.0
    assert row["lane_changes"] >= 2
