"""Episode metrics on hand-made snapshots."""

import math

import pytest

from raqmdp.cosim.metrics import EpisodeMetrics
from raqmdp.world import IN_LANE, VehicleTruth, WorldSnapshot


def vt(vid, x, v, lane_from=IN_LANE, road_lane=None):
    """A vehicle as the session reports it with the EV on lane 0: lane_from inf means
    another lane (1), a finite lane_from a ramp vehicle merging into lane 0 there."""
    if road_lane is None:
        road_lane = 1 if lane_from == math.inf else 0
    road_from = lane_from if math.isfinite(lane_from) else IN_LANE
    return VehicleTruth(vid, x, v, 0.0, 5.0, road_lane, "e", lane_from, road_lane, road_from)


def test_jerk_at_2hz_and_20hz_and_v_mean_window():
    m = EpisodeMetrics(step_s=0.05)
    accels = [0.0] * 10 + [-2.0] * 10 + [0.0] * 10
    for k, a in enumerate(accels):
        if k % 10 == 0:
            m.on_decision(a)
        m.on_step(WorldSnapshot(k * 0.05, vt("ego", k, 20.0 + k * 0.1), ()), a)
    m.on_detection(0.5, 50.0)
    s = m.summary()
    assert s["max_abs_jerk_mps3"] == pytest.approx(4.0)  # 2 m/s^2 over 0.5 s
    assert s["max_abs_jerk_20hz_mps3"] == pytest.approx(40.0)  # 2 m/s^2 over 0.05 s
    # v_mean over t <= 0.5 s: speeds 20.0 .. 21.0
    assert s["v_mean_mps"] == pytest.approx(20.5)
    assert s["first_detection_gap_m"] == 50.0


def test_gap_headway_and_crash():
    m = EpisodeMetrics(step_s=0.05)
    m.on_step(WorldSnapshot(0.0, vt("ego", 0.0, 20.0), (vt("lead", 30.0, 10.0),)), 0.0)
    s = m.summary()
    assert s["min_gap_m"] == pytest.approx(25.0)
    assert s["min_time_headway_s"] == pytest.approx(25.0 / 20.0)
    assert not s["crashed"]
    m.on_step(WorldSnapshot(0.05, vt("ego", 26.0, 20.0), (vt("lead", 30.0, 10.0),)), 0.0)
    assert m.summary()["crashed"]


def test_other_lane_vehicle_ignored_and_merge_instant():
    m = EpisodeMetrics(step_s=0.05, merge_x_m=100.0, merging_id="mv")
    mv_before = vt("mv", 95.0, 25.0, lane_from=100.0)
    m.on_step(
        WorldSnapshot(0.0, vt("ego", 80.0, 20.0), (mv_before, vt("x", 81.0, 20.0, math.inf))), 0.0
    )
    assert m.summary()["min_gap_m"] is None  # nothing shares the lane yet
    m.on_step(WorldSnapshot(0.05, vt("ego", 90.0, 20.0), (vt("mv", 101.0, 25.4, 100.0),)), 0.0)
    assert m.mv_speed_at_merge_mps == 25.4 and m.merge_instant_s is None
    m.on_step(WorldSnapshot(0.1, vt("ego", 100.5, 19.0), (vt("mv", 126.0, 25.5, 100.0),)), 0.0)
    s = m.summary()
    assert s["gap_at_merge_m"] == pytest.approx(20.5)
    assert s["headway_at_merge_s"] == pytest.approx(20.5 / 19.0)
    assert s["ev_speed_at_merge_mps"] == 19.0 and s["mv_speed_at_merge_mps"] == 25.4
