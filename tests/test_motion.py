"""The 20 Hz motion planner: bounds, safety override, comfortable stop, jerk limit."""

import math

import pytest

from raqmdp import LANE_KEEP_FIVE, Action, HighLevel
from raqmdp.cosim.motion import MotionConfig, MotionPlanner
from raqmdp.models import advance, idm_acceleration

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
    assert settle(ACCEL, 10.0) == pytest.approx(idm_acceleration(10.0), abs=1e-9) or \
        settle(ACCEL, 10.0) >= 1.0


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
    with pytest.raises(ValueError, match="stop_gap_m"):
        MotionPlanner(config=MotionConfig(stop_gap_m=1.0))
    with pytest.raises(ValueError, match="comfort_jerk"):
        MotionConfig(comfort_jerk_mps3=-1.0)
    with pytest.raises(ValueError):
        Action(HighLevel.LANE_KEEP, 1.0, -1.0)
