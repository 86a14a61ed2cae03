"""The 20 Hz motion planner: bounds, safety override, comfortable stop, jerk limit."""

import math

import pytest

from raqmdp import LANE_KEEP_FIVE, Action, HighLevel
from raqmdp.cosim.motion import MotionConfig, MotionPlanner
from raqmdp.params import StopParams
from raqmdp.tree.models import (
    advance,
    idm_acceleration,
    lane_keep_acceleration,
    reference_acceleration,
)

MP = MotionPlanner()
BRAKE, GENTLE, COAST, MILD, ACCEL = LANE_KEEP_FIVE.actions


def settle(action, v, gap=math.inf, lead=0.0, steps=40):
    a = 0.0
    for _ in range(steps):
        a = MP.command(action, v, a, gap, lead)
    return a


def test_upper_bound_never_exceeded():
    for action in LANE_KEEP_FIVE.actions:
        for v in (10.0, 20.0, 28.0):  # (a stopped car's effective acceleration is 0)
            assert settle(action, v) <= action.accel_max_mps2 + 1e-12


def test_lower_bound_respected_on_free_road():
    # Free road at 20 m/s: IDM would accelerate; [-8,-2] still brakes at least 2.
    assert settle(BRAKE, 20.0) == pytest.approx(-2.0)
    # [1,2] at 10 m/s: the free-road IDM (1.97) lies inside the interval and is applied.
    assert 1.0 < idm_acceleration(10.0) < 2.0
    assert settle(ACCEL, 10.0) == pytest.approx(idm_acceleration(10.0), abs=1e-9)


@pytest.mark.parametrize(
    "v, gap, lead",
    [
        (20.0, math.inf, 0.0),
        (20.0, 60.0, 0.0),
        (12.0, 30.0, 0.0),
        (25.0, 40.0, 20.0),
        (3.0, 6.0, 0.0),
    ],
)
def test_without_override_the_command_is_the_trees_model(v, gap, lead):
    # One acceleration model for plan and execution: once the jerk limit has settled, the
    # motion planner applies what the tree's LaneKeep [lo, hi] applies, unless the safety
    # override is active (a_ref below the lower bound with a lead reported).
    for action in LANE_KEEP_FIVE.actions:
        lo, hi = action.accel_min_mps2, action.accel_max_mps2
        a_ref = reference_acceleration(v, gap, lead)
        tree = lane_keep_acceleration(v, lo, hi, gap, lead)
        got = settle(action, v, gap, lead)
        if math.isfinite(gap) and a_ref < lo:
            assert got == pytest.approx(a_ref, abs=1e-9)
        else:
            assert got == pytest.approx(tree, abs=1e-9)


def test_safety_overrides_lower_bound():
    # A slow lead close ahead: [1,2] asked, but safety brakes harder than the bound 1.
    a = settle(ACCEL, 25.0, gap=20.0, lead=15.0)
    assert a < 0.0 and a == pytest.approx(idm_acceleration(25.0, 20.0, 15.0), abs=1e-9)


def test_jerk_limited_in_normal_driving():
    cfg = MotionConfig()
    a = MP.command(ACCEL, 10.0, -2.0)
    assert a - (-2.0) <= cfg.comfort_jerk_mps3 * cfg.step_s + 1e-12


def test_comfortable_stop_behind_stationary_object_keeps_s0():
    # Physical test: from 20 m/s, object 80 m ahead, the EV stops smoothly >= s0 behind it.
    x, v, a, obstacle = 0.0, 20.0, 0.0, 80.0
    worst_decel = 0.0
    for _ in range(2000):
        a = MP.command(BRAKE, v, a, obstacle - x, 0.0)
        x, v, a_eff = advance(x, v, a, 0.05)
        a = a_eff
        worst_decel = min(worst_decel, a)
    assert v == 0.0
    assert 2.0 <= obstacle - x <= 5.0
    # No hard brake at the end of the stop (the paper's IDM alone ends at -8 m/s^2): at most
    # b_safe plus what the jerk-limited start of braking costs.
    assert worst_decel >= -4.5


def test_stopped_car_does_not_brake():
    assert MP.command(BRAKE, 0.0, -3.0, 4.0, 0.0) == 0.0


def test_bad_config_rejected():
    with pytest.raises(ValueError, match="gap_m"):
        MotionPlanner(stop=StopParams(gap_m=1.0))  # below s0
    with pytest.raises(ValueError, match="comfort_jerk"):
        MotionConfig(comfort_jerk_mps3=-1.0)
    with pytest.raises(ValueError):
        Action(HighLevel.LANE_KEEP, 1.0, -1.0)


def test_emergency_stop_gets_the_emergency_jerk():
    # v_desired with a stationary object 50 m ahead: stopping needs more than b_max, a_ref
    # saturates at -b_max, and even the widest interval [-8, 2] is overridden: the first
    # step brakes at the emergency jerk (40 m/s^3 x 0.05 s = 2 m/s^2), not the comfort one.
    widest = Action(HighLevel.LANE_KEEP, -8.0, 2.0)
    assert reference_acceleration(29.17, 50.0, 0.0) == pytest.approx(-8.0)
    cfg = MotionConfig()
    a = MP.command(widest, 29.17, 0.0, 50.0, 0.0)
    assert a == pytest.approx(-cfg.emergency_jerk_mps3 * cfg.step_s)


def test_safety_acceleration_calls_the_compiled_kernel_directly_with_its_bits():
    from raqmdp.tree import models

    stop = StopParams(gap_m=5.0)
    planner = MotionPlanner(stop=stop)
    assert planner._a_ref is not models._reference_accel  # the overload, not the dispatcher
    for v in (0.0, 0.3, 12.5, 29.17, 40.0):
        for gap in (math.inf, 1e9, 80.0, 12.0, 2.5, 0.0, -1.0):
            for lead in (0.0, 10.0, 31.0):
                got = planner.safety_acceleration(v, gap, lead)
                want = reference_acceleration(v, gap, lead, stop=stop)
                assert got.hex() == want.hex(), (v, gap, lead)
