"""Line-of-sight geometry (raqmdp.perception.occlusion), worked by hand.

Frame: SUMO's x, y [m], headings clockwise from north. Unless said otherwise the sensor is
at the origin and every vehicle heads north (angle 0), so a vehicle whose front bumper is
at (x, y) spans [x - w/2, x + w/2] x [y - L, y] and shows the sensor its rear edge (at
y - L) and, when it is beside the sensor's line, the side nearer to x = 0.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from raqmdp.perception.occlusion import (
    DEFAULT_SAMPLES_PER_EDGE,
    NO_EGO,
    lane_hidden_from_m,
    outline_segments,
    sensor_point,
    vehicle_outlines,
    visible_shares,
)

CAR_L, CAR_W = 4.5, 1.8
TRUCK_L, TRUCK_W = 12.0, 2.5


def scene(vehicles):
    """Outlines [n, 4, 2] of (x, y, angle, length, width) rows."""
    return vehicle_outlines(*np.array(vehicles, dtype=np.float64).T)


def shares(vehicles, segments=None, sensor=(0.0, 0.0), ego=NO_EGO):
    return visible_shares(sensor, scene(vehicles), segments, ego)


def test_outline_corners_follow_sumo_position_and_heading():
    north = vehicle_outlines(0.0, 0.0, 0.0, 5.0, 2.0)[0]
    np.testing.assert_allclose(north, [[-1, 0], [1, 0], [1, -5], [-1, -5]], atol=1e-12)
    east = vehicle_outlines(10.0, 20.0, 90.0, 5.0, 2.0)[0]  # body to the west of (10, 20)
    np.testing.assert_allclose(east, [[10, 21], [10, 19], [5, 19], [5, 21]], atol=1e-12)
    south_west = vehicle_outlines(0.0, 0.0, 225.0, math.sqrt(2), math.sqrt(2))[0]
    # heading (-1, -1)/sqrt 2, left (1, -1)/sqrt 2: front corners (0.5, -0.5), (-0.5, 0.5)
    np.testing.assert_allclose(
        south_west, [[0.5, -0.5], [-0.5, 0.5], [0.5, 1.5], [1.5, 0.5]], atol=1e-12
    )
    segs = outline_segments(north[None])
    np.testing.assert_allclose(segs[1], [1, 0, 1, -5])
    np.testing.assert_allclose(segs[3], [-1, -5, -1, 0])


def test_sensor_point_is_the_mount_point_in_the_ev_frame():
    assert sensor_point(10.0, 20.0, 90.0, 2.0, 0.5) == pytest.approx((12.0, 20.5))  # left: north
    assert sensor_point(10.0, 20.0, 0.0, 2.0, 0.5) == pytest.approx((9.5, 22.0))
    assert sensor_point(10.0, 20.0, 180.0, -1.0, 0.0) == pytest.approx((10.0, 21.0))


def test_a_car_directly_behind_a_truck_is_hidden():
    # Truck y in [20, 32], car rear at y = 35.5, x in [-0.9, 0.9]: every line from the
    # origin to the rear edge crosses y = 20 at |x| <= 0.9 * 20 / 35.5 = 0.51 < 1.25.
    ego = (0.0, 0.0, 0.0, 5.0, CAR_W)
    out = shares([ego, (0.0, 32.0, 0.0, TRUCK_L, TRUCK_W), (0.0, 40.0, 0.0, CAR_L, CAR_W)], ego=0)
    assert out.tolist() == [1.0, 1.0, 0.0]
    # the same car with the truck gone, or the truck behind it, is fully seen
    assert shares([ego, (0.0, 40.0, 0.0, CAR_L, CAR_W)], ego=0)[1] == 1.0
    assert (
        shares([ego, (0.0, 60.0, 0.0, TRUCK_L, TRUCK_W), (0.0, 40.0, 0.0, CAR_L, CAR_W)], ego=0)[2]
        == 1.0
    )


def test_the_ev_and_the_target_never_hide_the_target():
    # sensor at the EV's front: the EV's own outline lies behind it and must not count;
    # a mount point inside the EV (roof, 1.5 m back) as well
    ego = (0.0, 0.0, 0.0, 5.0, CAR_W)
    car = (0.0, 30.0, 0.0, CAR_L, CAR_W)
    assert shares([ego, car], sensor=sensor_point(0, 0, 0, -1.5, 0.0), ego=0)[1] == 1.0
    # without ego_index the EV's outline blocks the view from inside it
    assert shares([ego, car], sensor=(0.0, -1.5))[1] == 0.0


def test_a_car_half_behind_a_wall_has_share_one_half():
    # Car rear edge y = 30, x in [-0.9, 0.9]; wall from (-5, 15) to (0, 15) ends on the
    # line of the car's centre: the line to a rear point (x, 30) crosses y = 15 at x / 2,
    # blocked iff x < 0. By symmetry the hidden and the seen halves subtend equal angles:
    # share = 0.5 exactly (the pieces' midpoints are symmetric about x = 0).
    car = (0.0, 34.5, 0.0, CAR_L, CAR_W)
    assert shares([car], [[-5.0, 15.0, 0.0, 15.0]])[0] == pytest.approx(0.5, abs=1e-12)
    # Off centre: the wall ends at x = 0.3375, so x < 0.675 is hidden; 0.675 is a piece
    # boundary (8 pieces of 0.225 m from -0.9), so the sampled share is exact:
    # (atan(0.9/30) - atan(0.675/30)) / (2 atan(0.9/30)) = 0.124958...
    expected = (math.atan(0.9 / 30) - math.atan(0.675 / 30)) / (2 * math.atan(0.9 / 30))
    assert expected == pytest.approx(0.12496, abs=1e-5)
    assert shares([car], [[-5.0, 15.0, 0.3375, 15.0]])[0] == pytest.approx(expected, abs=1e-12)


def test_a_wall_beside_the_road_hides_nothing():
    # A wall along x = 5 from y = 0 to 200 and one across the road behind the sensor;
    # every target's corners have 0 < y and x < 4.4 (the third, heading 10 degrees, has
    # corners within x in [2.6, 4.4]), so no line from the origin reaches either wall.
    # The targets are in three lanes and do not hide one another.
    vehicles = [
        (0.0, 40.0, 0.0, CAR_L, CAR_W),
        (-3.5, 80.0, 0.0, TRUCK_L, TRUCK_W),
        (3.5, 25.0, 10.0, CAR_L, CAR_W),
    ]
    assert scene(vehicles)[2, :, 0].max() < 4.4
    walls = [[5.0, 0.0, 5.0, 200.0], [-10.0, -3.0, 10.0, -3.0]]
    assert shares(vehicles, walls).tolist() == [1.0, 1.0, 1.0]
    # a short wall across the first car's lines of sight (they cross y = 20 at
    # |x| <= 0.9 * 20 / 35.5 = 0.51; the truck's at x <= -0.56) hides it alone
    assert shares(vehicles, [[-0.55, 20.0, 0.55, 20.0]]).tolist() == [0.0, 1.0, 1.0]


def test_a_car_in_the_next_lane_beside_a_truck_is_visible():
    # Truck x in [-1.25, 1.25], y in [20, 32]; car in the next lane x in [2.6, 4.4],
    # y in [26, 30.5]. Lines to its facing edges (rear y = 26, left side x = 2.6) pass
    # x = 1.25 at y = 26 * 1.25 / x <= 12.5 (rear) and y * 1.25 / 2.6 <= 14.7 (side),
    # short of the truck's rear at 20: nothing blocks.
    out = shares([(0.0, 32.0, 0.0, TRUCK_L, TRUCK_W), (3.5, 30.5, 0.0, CAR_L, CAR_W)])
    assert out[1] == 1.0


def partly_hidden_scene():
    """A truck in the sensor's lane, a car further ahead in the next lane: x in
    [2.6, 4.4], y in [60, 64.5]. Facing: its rear (y = 60) and its left side (x = 2.6).
    The truck's corner (1.25, 20) is on the line to the rear point x = 60 * 1.25 / 20
    = 3.75: the rear is hidden for x < 3.75, seen beyond; the side's lines cross x = 1.25
    at y in [28.8, 31.0], inside the truck's side: hidden. Seen angle / silhouette angle:
    (atan(4.4/60) - atan(3.75/60)) / (atan(4.4/60) - atan(2.6/64.5)) = 0.3276."""
    return [(0.0, 32.0, 0.0, TRUCK_L, TRUCK_W), (3.5, 64.5, 0.0, CAR_L, CAR_W)]


PARTLY_EXPECTED = (math.atan(4.4 / 60) - math.atan(3.75 / 60)) / (
    math.atan(4.4 / 60) - math.atan(2.6 / 64.5)
)


def test_a_partly_hidden_car_has_its_seen_angular_share():
    assert PARTLY_EXPECTED == pytest.approx(0.3276, abs=1e-4)
    # the sampling decides a piece by its midpoint: within one rear piece (0.225 m at
    # 60 m, 0.00375 rad of a 0.0329 rad silhouette: 0.114) of the exact share
    piece = (math.atan(4.4 / 60) - math.atan(4.175 / 60)) / (
        math.atan(4.4 / 60) - math.atan(2.6 / 64.5)
    )
    share = shares(partly_hidden_scene())[1]
    assert abs(share - PARTLY_EXPECTED) <= piece
    # the boundary 3.75 lies in the piece [3.725, 3.95], whose midpoint 3.8375 is seen
    sampled = (math.atan(4.4 / 60) - math.atan(3.725 / 60)) / (
        math.atan(4.4 / 60) - math.atan(2.6 / 64.5)
    )
    assert share == pytest.approx(sampled, abs=1e-12)
    # finer sampling converges on the exact share
    fine = visible_shares((0.0, 0.0), scene(partly_hidden_scene()), samples_per_edge=400)[1]
    assert fine == pytest.approx(PARTLY_EXPECTED, abs=2e-3)


def test_a_sensor_inside_a_target_sees_it():
    assert shares([(0.0, 2.0, 0.0, CAR_L, CAR_W)], [[-5, 1, 5, 1]])[0] == 1.0


def rotate(vehicles, segments, sensor, angle_deg, shift):
    """The world turned clockwise by angle_deg about the origin, then shifted."""
    a = math.radians(angle_deg)
    c, s = math.cos(a), math.sin(a)

    def turn(x, y):
        return x * c + y * s + shift[0], -x * s + y * c + shift[1]

    moved = [
        (*turn(x, y), (h + angle_deg) % 360.0, length, width) for x, y, h, length, width in vehicles
    ]
    segs = [(*turn(x0, y0), *turn(x1, y1)) for x0, y0, x1, y1 in segments]
    return moved, segs, turn(*sensor)


ROTATION_SCENE = (
    # the EV, the truck and the partly hidden car, a car behind the truck, and a car in
    # the left lane x in [-4.4, -2.6], y in [35.5, 40] behind a wall's end at (-1.9, 20):
    # its rear (y = 35.5) is hidden for x*20/35.5 <= -1.9, x <= -3.3725, its right side
    # (x = -2.6) is seen; seen / silhouette angle = (atan(3.3725/35.5) - atan(2.6/40))
    # / (atan(4.4/35.5) - atan(2.6/40)) = 0.510
    [
        (0.0, 0.0, 0.0, 5.0, CAR_W),
        *partly_hidden_scene(),
        (0.0, 48.0, 0.0, CAR_L, CAR_W),
        (-3.5, 40.0, 0.0, CAR_L, CAR_W),
    ],
    [[-20.0, 20.0, -1.9, 20.0], [-20.0, 20.0, -20.0, 60.0]],
    (0.0, 0.0),
)
LEFT_EXPECTED = (math.atan(3.3725 / 35.5) - math.atan(2.6 / 40)) / (
    math.atan(4.4 / 35.5) - math.atan(2.6 / 40)
)


def test_the_rotation_scene_by_hand():
    vehicles, segments, sensor = ROTATION_SCENE
    base = shares(vehicles, segments, sensor, ego=0)
    sampled = (math.atan(4.4 / 60) - math.atan(3.725 / 60)) / (
        math.atan(4.4 / 60) - math.atan(2.6 / 64.5)
    )
    assert LEFT_EXPECTED == pytest.approx(0.510, abs=1e-3)
    piece = 0.225 / 35.5 / (math.atan(4.4 / 35.5) - math.atan(2.6 / 40))  # 0.108
    assert base[:4].tolist() == [1.0, 1.0, pytest.approx(sampled, abs=1e-12), 0.0]
    assert abs(base[4] - LEFT_EXPECTED) <= piece


@pytest.mark.parametrize("angle_deg", [0.0, 90.0, 180.0, 270.0, 37.3])
def test_the_same_relative_geometry_gives_the_same_shares(angle_deg):
    vehicles, segments, sensor = ROTATION_SCENE
    base = shares(vehicles, segments, sensor, ego=0)
    moved = rotate(vehicles, segments, sensor, angle_deg, (1234.5, -678.9))
    np.testing.assert_allclose(shares(*moved[:2], moved[2], ego=0), base, atol=1e-9)


def reference_shares(sensor, outlines, segments, ego, samples=DEFAULT_SAMPLES_PER_EDGE):
    """Plain NumPy, no culling: every piece against every edge of every other outline
    and every segment; facing by the outward normal (edge midpoint minus centre), the
    piece's angle by arccos."""
    sensor = np.asarray(sensor, dtype=np.float64)
    n = len(outlines)
    edges = [np.column_stack([o, np.roll(o, -1, axis=0)]) for o in outlines]
    out = np.ones(n)
    for t in range(n):
        if t == ego:
            continue
        blockers = [edges[b] for b in range(n) if b not in (t, ego)]
        blockers.append(np.asarray(segments, dtype=np.float64).reshape(-1, 4))
        block = np.vstack(blockers)
        a, b = block[:, :2], block[:, 2:]
        centre = outlines[t].mean(axis=0)
        total = seen = 0.0
        for e in range(4):
            p, q = outlines[t][e], outlines[t][(e + 1) % 4]
            if np.dot((p + q) / 2 - centre, sensor - (p + q) / 2) <= 0:
                continue
            for k in range(samples):
                u0, u1 = p + (q - p) * k / samples, p + (q - p) * (k + 1) / samples
                d0, d1 = u0 - sensor, u1 - sensor
                cos = np.dot(d0, d1) / np.linalg.norm(d0) / np.linalg.norm(d1)
                weight = math.acos(min(1.0, max(-1.0, cos)))
                d = (u0 + u1) / 2 - sensor
                e_ = b - a
                w = a - sensor
                den = d[0] * e_[:, 1] - d[1] * e_[:, 0]
                with np.errstate(divide="ignore", invalid="ignore"):
                    tt = (w[:, 0] * e_[:, 1] - w[:, 1] * e_[:, 0]) / den
                    uu = (w[:, 0] * d[1] - w[:, 1] * d[0]) / den
                hit = (den != 0) & (tt > 0) & (tt < 1) & (uu >= 0) & (uu <= 1)
                total += weight
                seen += 0.0 if hit.any() else weight
        out[t] = 1.0 if total <= 0 else seen / total
    return out


def random_scene(seed, n_vehicles=12, n_segments=8):
    """A highway stretch: the EV at the origin heading north, vehicles in lanes
    x = -3.5, 0, 3.5 with small heading errors, walls anywhere nearby."""
    rng = np.random.default_rng(seed)
    rows = [(0.0, 0.0, 0.0, 5.0, CAR_W)]
    for _ in range(n_vehicles - 1):
        lane = rng.choice([-3.5, 0.0, 3.5]) + rng.uniform(-0.5, 0.5)
        truck = rng.random() < 0.3
        rows.append(
            (
                lane,
                rng.uniform(-40, 120),
                rng.uniform(-8, 8),
                TRUCK_L if truck else CAR_L,
                TRUCK_W if truck else CAR_W,
            )
        )
    segments = np.column_stack(
        [
            rng.uniform(-20, 20, n_segments),
            rng.uniform(-20, 120, n_segments),
            rng.uniform(-20, 20, n_segments),
            rng.uniform(-20, 120, n_segments),
        ]
    )
    return rows, segments, (rng.uniform(-0.5, 0.5), rng.uniform(-2.0, 0.0))


@pytest.mark.parametrize("seed", range(6))
def test_the_kernel_matches_the_numpy_reference(seed):
    rows, segments, sensor = random_scene(seed)
    outlines = scene(rows)
    got = visible_shares(sensor, outlines, segments, ego_index=0)
    np.testing.assert_allclose(got, reference_shares(sensor, outlines, segments, 0), atol=1e-12)
    assert 0.0 < got[1:].mean() < 1.0  # the scenes do hide something (and not all)


def test_the_kernel_matches_the_reference_on_the_hand_scenes():
    vehicles, segments, sensor = ROTATION_SCENE
    outlines = scene(vehicles)
    np.testing.assert_allclose(
        visible_shares(sensor, outlines, segments, 0),
        reference_shares(sensor, outlines, segments, 0),
        atol=1e-12,
    )


@settings(max_examples=40, deadline=None)
@given(
    seed=st.integers(0, 2**32 - 1),
    angle_deg=st.floats(0.0, 360.0),
    shift_x=st.floats(-5e3, 5e3),
    shift_y=st.floats(-5e3, 5e3),
)
def test_shares_do_not_change_when_the_world_is_turned_and_moved(seed, angle_deg, shift_x, shift_y):
    rows, segments, sensor = random_scene(seed, n_vehicles=8, n_segments=5)
    base = shares(rows, segments, sensor, ego=0)
    moved = rotate(rows, segments.tolist(), sensor, angle_deg, (shift_x, shift_y))
    np.testing.assert_allclose(shares(*moved[:2], moved[2], ego=0), base, atol=1e-9)


def test_bad_geometry_is_refused():
    with pytest.raises(ValueError, match="x_m"):
        vehicle_outlines(math.nan, 0.0, 0.0, 4.5, 1.8)
    with pytest.raises(ValueError, match="width_m"):
        vehicle_outlines(0.0, 0.0, 0.0, 4.5, 0.0)
    with pytest.raises(ValueError, match="segments"):
        visible_shares((0, 0), scene([(0, 10, 0, CAR_L, CAR_W)]), [[0, 1, math.inf, 1]])
    with pytest.raises(ValueError, match="ego_index"):
        visible_shares((0, 0), scene([(0, 10, 0, CAR_L, CAR_W)]), None, ego_index=1)
    with pytest.raises(ValueError, match="segments"):  # inf and -inf: a NaN sum
        visible_shares((0, 0), scene([(0, 10, 0, CAR_L, CAR_W)]), [[-math.inf, 1, math.inf, 1]])
    huge = [[1e308, 0.0, 1e308, 5.0]]  # finite values whose sum overflows: accepted
    assert visible_shares((0, 0), scene([(0, 10, 0, CAR_L, CAR_W)]), huge).shape == (1,)


def lanes(xs, ys, s_offset):
    """Centre lines x = const at the given y, as [L, P, 2] and s = y + s_offset [L, P]."""
    ys = np.asarray(ys, dtype=np.float64)
    xy = np.stack([np.column_stack([np.full_like(ys, x), ys]) for x in xs])
    return xy, np.tile(ys + s_offset, (len(xs), 1))


def test_a_lane_is_hidden_from_where_a_truck_or_wall_cuts_the_view():
    # Truck x in [-1.25, 1.25], y in [20, 32], lanes at x = 0, 3.5, -3.5, points every
    # 5 m from 5 to 150, road coordinate s = y + 1000 (s is not y).
    # Lane 0: (0, 20) lies on the truck's rear (not behind it), (0, 25) inside: s = 1025.
    # Lane 1: the line to (3.5, y) meets the truck's corner (1.25, 20) at y = 56: the
    # first point beyond is y = 60, s = 1060; lane 2 likewise by symmetry.
    # A wall from (-10, 80) to (-4.5, 80) beside lane 2: lines to (-3.5, y > 80) cross
    # y = 80 at x = -3.5 * 80 / y > -3.5: it changes nothing.
    truck = outline_segments(scene([(0.0, 32.0, 0.0, TRUCK_L, TRUCK_W)]))
    beside = [[-10.0, 80.0, -4.5, 80.0]]
    xy, s = lanes([0.0, 3.5, -3.5], np.arange(5.0, 151.0, 5.0), 1000.0)
    got = lane_hidden_from_m((0.0, 0.0), np.vstack([truck, beside]), xy, s)
    assert got.tolist() == [1025.0, 1060.0, 1060.0]
    assert lane_hidden_from_m((0.0, 0.0), beside, xy, s).tolist() == [math.inf] * 3
    assert lane_hidden_from_m((0.0, 0.0), None, xy, s).tolist() == [math.inf] * 3
    # the order of the points does not matter; NaN points are padding
    order = np.random.default_rng(3).permutation(s.shape[1])
    xy2, s2 = xy[:, order].copy(), s[:, order].copy()
    s2[1, s2[1] < 1060.0] = np.nan  # lane 1's nearer points missing: same answer
    xy2[0, s2[0] > 1025.0] = np.nan  # lane 0's farther points missing: same answer
    assert lane_hidden_from_m((0.0, 0.0), truck, xy2, s2).tolist() == got.tolist()
    # without the truck, a wall across lane 2 at y = 100 (x in [-6, -2]) hides it from
    # the first point beyond, y = 105 (the line to (-3.5, 105) crosses y = 100 at -3.33)
    across = [[-6.0, 100.0, -2.0, 100.0]]
    assert lane_hidden_from_m((0.0, 0.0), across, xy, s).tolist() == [math.inf, math.inf, 1105.0]
    with pytest.raises(ValueError, match="lane_xy"):
        lane_hidden_from_m((0.0, 0.0), truck, xy[0], s[0])
