"""The 20 Hz motion planner: the behavior planner's interval -> one EV acceleration.

Rules (paper section 4, DESIGN section 2), in order:

1. a_idm = IDM with the RSS s* toward the lead the perception layer reports.
2. Comfortable stop behind a (nearly) stationary lead: the paper's IDM ends every stop at
   -8 m/s^2 with about 0.5 m left, so when the constant deceleration that stops the EV
   `stop_gap_m` behind the lead is gentler than a_idm and at most b_safe, it is used
   instead (tapered to speed / stop_taper_s near standstill); the stop then ends
   smoothly, at least s0 from the lead. When stopping there needs more than b_safe, the EV
   brakes at least that hard.
3. The upper bound of the interval is never exceeded. The lower bound is respected unless
   safety needs more braking (a lead is reported and the rule above asks for less than
   the bound): then the safety acceleration is applied.
4. Jerk is limited: |a - a_prev| <= comfort_jerk * dt, or emergency_jerk * dt when the
   safety override of rule 3 is active.

The motion planner only knows what perception gives it (the lead's gap and speed).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ..actions import Action
from ..models import idm_acceleration
from ..params import IDMParams


@dataclass(frozen=True)
class MotionConfig:
    step_s: float = 0.05  # motion planner period (20 Hz) [s]
    comfort_jerk_mps3: float = 10.0  # jerk limit in normal driving [m/s^3]
    emergency_jerk_mps3: float = 40.0  # jerk limit while safety overrides the BP [m/s^3]
    stop_gap_m: float = 4.0  # target gap of a comfortable stop (>= s0) [m]
    stationary_lead_mps: float = 1.0  # leads slower than this get the comfortable stop [m/s]
    stop_taper_s: float = 0.5  # near standstill, deceleration <= speed / this [s]

    def __post_init__(self) -> None:
        for name in ("step_s", "comfort_jerk_mps3", "emergency_jerk_mps3", "stop_gap_m",
                     "stop_taper_s"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"MotionConfig.{name} = {value!r}: must be a finite number > 0")


class MotionPlanner:
    def __init__(self, idm: IDMParams = IDMParams(), config: MotionConfig = MotionConfig()):
        if config.stop_gap_m < idm.s0_m:
            raise ValueError("MotionConfig.stop_gap_m must be >= IDMParams.s0_m")
        self.idm = idm
        self.config = config

    def safety_acceleration(self, speed_mps: float, gap_m: float, lead_speed_mps: float) -> float:
        """Rules 1-2: what the lead allows (free-road IDM when gap_m is inf)."""
        a = idm_acceleration(speed_mps, gap_m, lead_speed_mps, self.idm)
        if math.isfinite(gap_m) and lead_speed_mps < self.config.stationary_lead_mps \
                and speed_mps > 0.0:
            room = gap_m - self.config.stop_gap_m
            a_stop = -speed_mps ** 2 / (2.0 * room) if room > 0.0 else -self.idm.b_max_mps2
            if a_stop >= -self.idm.b_safe_mps2:
                # Comfortable stop: the constant deceleration that ends stop_gap_m behind,
                # tapered near standstill so the stop itself has no jerk spike.
                a = max(a, a_stop, -speed_mps / self.config.stop_taper_s)
            else:
                a = min(a, a_stop)  # at least what stopping in the room needs
        return a

    def command(self, action: Action, speed_mps: float, prev_accel_mps2: float,
                gap_m: float = math.inf, lead_speed_mps: float = 0.0) -> float:
        """The acceleration to apply for the next step [m/s^2]."""
        a_safe = self.safety_acceleration(speed_mps, gap_m, lead_speed_mps)
        override = math.isfinite(gap_m) and a_safe < action.accel_min_mps2
        if override:
            a = a_safe
        else:
            a = min(action.accel_max_mps2, max(action.accel_min_mps2, a_safe))
        a = max(a, -self.idm.b_max_mps2)
        jerk = self.config.emergency_jerk_mps3 if override else self.config.comfort_jerk_mps3
        step = jerk * self.config.step_s
        a = min(prev_accel_mps2 + step, max(prev_accel_mps2 - step, a))
        if speed_mps <= 0.0 and a < 0.0:
            a = 0.0  # a stopped car does not brake further (effective acceleration)
        return a
