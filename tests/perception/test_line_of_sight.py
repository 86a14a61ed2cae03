"""Line of sight in the sensor model (SensorParams.line_of_sight): constructed snapshots.

The road runs north along x = 0 (lanes at x = 0 and 3.5); a vehicle's road coordinate is
its world y + 500 (the two frames differ on purpose). The EV's front bumper is at the
origin unless said otherwise; the geometry is that of tests/perception/test_occlusion.py.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from raqmdp.perception import Perception, SensorParams, perception_rng
from raqmdp.perception.occlusion import known_blockers, snapshot_sight, visible_shares
from raqmdp.world import VehicleTruth, WorldSnapshot

ROAD_OFFSET_M = 500.0


def truth(vid, y, x=0.0, speed=20.0, length=4.5, width=1.8, lane=0, angle=0.0):
    return VehicleTruth(
        vid,
        y + ROAD_OFFSET_M,
        speed,
        0.0,
        length,
        lane,
        "e",
        road_lane=lane,
        x_m=x,
        y_m=y,
        angle_deg=angle,
        width_m=width,
    )


def world(t, *vehicles, ego=None):
    return WorldSnapshot(t, ego or truth("ego", 0.0, length=5.0), tuple(vehicles))


def los(**overrides):
    return SensorParams(**{"range_m": math.inf, "line_of_sight": True, **overrides})


def truck_leaving_frames(n=60, start=10, frames_to_move=20):
    """A truck 20-32 m ahead hides a car (55.5-60 m ahead); from frame `start` it moves
    to the next lane (x 0 -> 3.5) over `frames_to_move` frames. All drive at 20 m/s."""
    out = []
    for k in range(n):
        y = k * 1.0  # 20 m/s, 0.05 s
        shift = min(max(k - start, 0) / frames_to_move, 1.0) * 3.5
        out.append(
            world(
                0.05 * k,
                truth("car", 60.0 + y),
                truth(
                    "truck",
                    32.0 + y,
                    x=shift,
                    length=12.0,
                    width=2.5,
                    lane=0 if shift < 1.75 else 1,
                ),
                ego=truth("ego", y, length=5.0),
            )
        )
    return out


def test_a_car_behind_a_truck_is_first_detected_when_it_becomes_visible():
    frames = truck_leaving_frames()
    perception = Perception(los(), perception_rng(1))
    first = None
    for k, snapshot in enumerate(frames):
        ids = [t.id for t in perception.observe(snapshot)]
        if first is None and "car" in ids:
            first = k
        assert ("car" in ids) == (first is not None)
    # the frame at which the car's share first reaches 0.4, from the geometry alone
    shares = [snapshot_sight(f).shares[0] for f in frames]
    expected = next(k for k, s in enumerate(shares) if s >= 0.4)
    assert shares[0] == 0.0 and shares[-1] == 1.0  # hidden, then fully seen (hand cases)
    assert 10 < expected < 30 and first == expected
    assert perception.tracker.tracks(frames[-1].time_s)[0].first_seen_s == frames[first].time_s


def test_without_line_of_sight_the_geometry_is_ignored():
    frames = truck_leaving_frames(n=5)
    seen = Perception(SensorParams(range_m=math.inf), perception_rng(1))
    assert "car" in [t.id for t in seen.observe(frames[0])]
    nan = [
        WorldSnapshot(
            f.time_s,
            truth_without_geometry(f.ego),
            tuple(truth_without_geometry(v) for v in f.others),
        )
        for f in frames
    ]
    a = Perception(SensorParams(range_m=60.0, speed_white_std_mps=0.5), perception_rng(4))
    b = Perception(SensorParams(range_m=60.0, speed_white_std_mps=0.5), perception_rng(4))
    for with_geometry, without in zip(frames, nan):
        assert a.observe(with_geometry) == b.observe(without)


def truth_without_geometry(v):
    return VehicleTruth(
        v.id,
        v.position_m,
        v.speed_mps,
        v.accel_mps2,
        v.length_m,
        v.lane_index,
        v.edge_id,
        road_lane=v.road_lane,
    )


def test_a_hidden_vehicle_draws_no_detection_number():
    frames = truck_leaving_frames()
    perception = Perception(los(range_m=60.0), perception_rng(2), objects_of_interest={"car"})
    detection_rng = perception.sensor._detection_rng
    before = detection_rng.bit_generator.state
    for snapshot in frames[:10]:  # the truck has not moved: the car is hidden
        perception.observe(snapshot)
    assert detection_rng.bit_generator.state == before
    assert not perception.detected("car")
    for snapshot in frames[10:]:
        perception.observe(snapshot)
    assert detection_rng.bit_generator.state != before  # drawn once it could be seen


def truck_cutting_in_frames(n=260, car_speed=30.0):
    """The car (60 m ahead, 30 m/s) is seen past a truck in the next lane, which moves in
    front of the EV over frames 10-30 and hides it; the car drives away."""
    out = []
    for k in range(n):
        y = k * 1.0
        shift = 3.5 - min(max(k - 10, 0) / 20, 1.0) * 3.5
        out.append(
            world(
                0.05 * k,
                truth("car", 60.0 + car_speed * 0.05 * k, speed=car_speed),
                truth(
                    "truck",
                    32.0 + y,
                    x=shift,
                    length=12.0,
                    width=2.5,
                    lane=1 if shift > 1.75 else 0,
                ),
                ego=truth("ego", y, length=5.0),
            )
        )
    return out


def test_a_hidden_track_coasts_and_is_lost_beyond_the_tracking_range():
    frames = truck_cutting_in_frames()
    params = los(speed_white_std_mps=0.5, tracking_range_m=150.0)
    perception = Perception(params, perception_rng(3), objects_of_interest={"car"})
    history = []
    for snapshot in frames:
        car = [t for t in perception.observe(snapshot) if t.id == "car"]
        history.append(car[0] if car else None)
    shares = [snapshot_sight(f).shares[0] for f in frames]
    hidden_from = next(k for k, s in enumerate(shares) if s < 0.4)
    assert 10 < hidden_from < 30 and all(s < 0.4 for s in shares[hidden_from:])
    seen_last = history[hidden_from - 1]
    assert seen_last.last_seen_s == frames[hidden_from - 1].time_s
    # coasting: no new measurement, the variance grows, the position is extrapolated
    gap = [f.others[0].position_m - f.others[0].length_m - f.ego.position_m for f in frames]
    lost = next(k for k, g in enumerate(gap) if g > 150.0)  # the tracker's rule
    for k in range(hidden_from, lost):
        track = history[k]
        assert track.last_seen_s == seen_last.last_seen_s
        assert track.speed_var_mps2 > history[k - 1].speed_var_mps2 or k == hidden_from
    dt = frames[lost - 1].time_s - seen_last.last_seen_s
    assert history[lost - 1].position_m == pytest.approx(
        seen_last.position_m + seen_last.speed_mps * dt, abs=0.5 * 2.0 * dt * dt + 1e-6
    )
    assert history[lost] is None and all(h is None for h in history[lost:])
    assert not perception.sensor.tracking("car")


def test_a_hidden_track_is_dropped_when_its_vehicle_leaves_the_simulation():
    frames = truck_cutting_in_frames(n=40)
    perception = Perception(los(), perception_rng(3), objects_of_interest={"car"})
    for snapshot in frames:
        perception.observe(snapshot)
    assert [t.id for t in perception.tracker.tracks(frames[-1].time_s)] == ["car", "truck"]
    last = frames[-1]
    gone = WorldSnapshot(last.time_s + 0.05, last.ego, (last.others[1],))
    assert [t.id for t in perception.observe(gone)] == ["truck"]


def test_the_mount_point_is_where_the_sensor_looks_from():
    ego = truth("ego", 10.0, x=2.0, length=5.0, angle=90.0)  # heading east
    snapshot = world(0.0, truth("car", 30.0), ego=ego)
    perception = Perception(los(mount_x_m=-1.5, mount_y_m=0.3), perception_rng(0))
    perception.observe(snapshot)
    sight = perception.sensor.sight
    assert sight.sensor_xy == pytest.approx((0.5, 10.3))  # 1.5 m back (west), 0.3 m north
    expected = visible_shares((0.5, 10.3), sight.outlines, None, ego_index=0)[1:]
    np.testing.assert_array_equal(sight.shares, expected)


def test_line_of_sight_needs_world_frame_geometry():
    snapshot = world(0.0, truth_without_geometry(truth("car", 30.0)))
    with pytest.raises(ValueError, match="'car'"):
        Perception(los(), perception_rng(0)).observe(snapshot)


@pytest.mark.parametrize(
    "field, value",
    [
        ("line_of_sight", 1),
        ("min_visible_share", 0.0),
        ("min_visible_share", 1.5),
        ("mount_x_m", math.inf),
        ("mount_y_m", math.nan),
    ],
)
def test_bad_line_of_sight_fields_are_refused(field, value):
    with pytest.raises(ValueError, match=field):
        SensorParams(range_m=60.0, **{field: value})


def test_the_lanes_are_hidden_only_by_what_the_sensor_sees():
    # Truck x in [-1.25, 1.25], y in [20, 32]; a car in the next lane x in [2.6, 4.4],
    # y in [60, 64.5] shows a share of 0.33 < 0.4 past it (tests/perception/test_occlusion.py): not
    # seen. Lanes x = 0 and 5.6, points every 5 m, s = y + 500. Lane 0: inside the truck
    # from y = 25. Lane x = 5.6: past the truck's corner (1.25, 20) from y = 89.6, so
    # s = 590 (y = 90). The unseen car would hide it from y = 76.4 (the line to (5.6, y)
    # meets its rear y = 60 at x = 5.6 * 60 / y <= 4.4), s = 580, but what the sensor does
    # not see cannot block.
    snapshot = world(
        0.0, truth("truck", 32.0, length=12.0, width=2.5), truth("car", 64.5, x=3.5, lane=1)
    )
    perception = Perception(los(), perception_rng(0))
    perception.observe(snapshot)
    sight = perception.sensor.sight
    assert sight.shares[1] == pytest.approx(0.3, abs=0.05) and sight.shares[0] == 1.0
    blockers = known_blockers(sight, perception.sensor.occluders, 0.4)
    np.testing.assert_array_equal(blockers[:, :2], sight.outlines[1])  # the truck's only
    ys = np.arange(5.0, 151.0, 5.0)
    xy = np.stack([np.column_stack([np.full_like(ys, x), ys]) for x in (0.0, 5.6)])
    s = np.tile(ys + ROAD_OFFSET_M, (2, 1))
    assert perception.lane_hidden_from_m(xy, s).tolist() == [525.0, 590.0]
    with_car = np.vstack(
        [blockers, np.column_stack([sight.outlines[2], np.roll(sight.outlines[2], -1, 0)])]
    )
    from raqmdp.perception.occlusion import lane_hidden_from_m

    assert lane_hidden_from_m(sight.sensor_xy, with_car, xy, s)[1] == 580.0


def test_a_snapshots_outlines_are_vehicle_outlines_and_bad_geometry_is_named():
    from raqmdp.perception.occlusion import vehicle_outlines

    for snapshot in truck_leaving_frames(n=30):
        vehicles = (snapshot.ego, *snapshot.others)
        want = vehicle_outlines(
            *(
                np.array([getattr(v, f) for v in vehicles])
                for f in ("x_m", "y_m", "angle_deg", "length_m", "width_m")
            )
        )
        assert snapshot_sight(snapshot).outlines.tobytes() == want.tobytes()
    with pytest.raises(ValueError, match="'car' has no world-frame geometry"):
        snapshot_sight(world(0.0, truth("car", 30.0, x=math.nan)))
    with pytest.raises(ValueError, match="length_m and width_m must be > 0"):
        snapshot_sight(world(0.0, truth("car", 30.0, length=0.0)))
