"""The 20 Hz motion planner: the behavior planner's interval -> one EV acceleration.

Rules (paper section 4), in order:

1. a_ref = the lane-keeping model's reference acceleration toward the lead that the
   perception layer reports: IDM/RSS with the comfortable stop behind a (nearly)
   stationary lead (`raqmdp.tree.models.reference_accel_k`, `raqmdp.params.StopParams`). The
   behavior planner's tree calls the same kernel, so what it plans is what runs here.
2. The upper bound of the interval is never exceeded. The lower bound is respected unless
   safety needs more braking (a lead is reported and a_ref is below the bound, or at
   -b_max: an emergency): then a_ref is applied. Without that override the command is \
the tree's: a_ref clipped to the
   interval.
3. Jerk is limited: |a - a_prev| <= comfort_jerk * dt, or emergency_jerk * dt when the
   safety override of rule 2 is active.

Rules 2's override and 3 are what the tree does not model; docs/planner.md measures what
that difference does to the executed step.

The motion planner only knows what perception gives it (the lead's gap and speed).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ..actions import Action
from ..params import IDMParams, StopParams, kernel_params
from ..tree.jit import BIG
from ..tree.models import reference_accel_call


@dataclass(frozen=True)
class MotionConfig:
    step_s: float = 0.05  # motion planner period (20 Hz) [s]
    comfort_jerk_mps3: float = 10.0  # jerk limit in normal driving [m/s^3]
    emergency_jerk_mps3: float = 40.0  # jerk limit while safety overrides the BP [m/s^3]

    def __post_init__(self) -> None:
        for name in ("step_s", "comfort_jerk_mps3", "emergency_jerk_mps3"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"MotionConfig.{name} = {value!r}: must be a finite number > 0")


class MotionPlanner:
    def __init__(
        self,
        idm: IDMParams = IDMParams(),
        config: MotionConfig = MotionConfig(),
        stop: StopParams = StopParams(),
    ):
        self.idm = idm
        self.config = config
        self.stop = stop
        self._kernel_params = kernel_params(idm=idm, stop=stop)  # validates stop vs idm
        self._a_ref = reference_accel_call(self._kernel_params)

    def safety_acceleration(self, speed_mps: float, gap_m: float, lead_speed_mps: float) -> float:
        """Rule 1: a_ref toward the lead (free-road IDM when gap_m is inf): what
        `reference_acceleration` gives, through `reference_accel_call`'s direct call."""
        gap = BIG if not math.isfinite(gap_m) else float(gap_m)
        return float(self._a_ref(float(speed_mps), gap, float(lead_speed_mps), self._kernel_params))

    def command(
        self,
        action: Action,
        speed_mps: float,
        prev_accel_mps2: float,
        gap_m: float = math.inf,
        lead_speed_mps: float = 0.0,
    ) -> float:
        """The acceleration to apply for the next step [m/s^2]."""
        a_safe = self.safety_acceleration(speed_mps, gap_m, lead_speed_mps)
        # Safety overrides the interval when a_ref asks for more braking than its lower
        # bound, or for all there is (a_ref at -b_max: the need may be larger still).
        override = math.isfinite(gap_m) and (
            a_safe < action.accel_min_mps2 or a_safe <= -self.idm.b_max_mps2 + 1e-9
        )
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
