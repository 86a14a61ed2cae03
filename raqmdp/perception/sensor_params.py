"""The sensor model's parameters (`SensorParams`) and the rule of each, declared once.

The scenario file's [sensor] table (`raqmdp.cosim.scenario.validate_sensor`), an
episode's overrides (the grid's and `raqmdp run`'s sensor_range_m, detection_width_m,
speed_noise_mps: runners/sweeps/fields.py) and `SensorParams` itself all check a value by
the rule declared here (`TABLE_RULES`, `TABLE_DEFAULTS`). The model: raqmdp.perception.sensor.

The range R is a number in (0, LENGTH_MAX_M] or inf, wherever it is given: inf is a
scenario's "unlimited range" (detected at the first visible frame, without a draw); a
finite R beyond 10 km is refused because the logistic p(R) and the at-range phantom
overflow there (docs/sensor_model.md).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

from ..rules import Rule, check_fields, default_of, required, ruled, rules_of
from .occlusion import DEFAULT_MIN_VISIBLE_SHARE

# A sensor range or detection width of 10 km is longer than every road of a scenario (at
# that range detection is certain wherever the ego can be); beyond it the logistic
# p(R) and the at-range phantom overflow to inf and the row's metrics come out empty.
LENGTH_MAX_M = 1e4
SPEED_NOISE_MAX_MPS = 100.0  # a speed bias std beyond any road speed

_POSITIVE = Rule("float", 0, low_open=True)  # finite > 0
_NONNEGATIVE = Rule("float", 0)  # finite >= 0
_POSITIVE_OR_INF = Rule("float", 0, low_open=True, inf=True)
_FINITE = Rule("float", unit="m")


@dataclass(frozen=True)
class SensorParams:
    """Sensor model parameters (SI units); the scenario file's [sensor] table.

    range_m: R, sensor range, the gap at which the per-frame detection probability is 0.1.
    detection_width_m: k, width of the logistic detection curve (docs/sensor_model.md).
    speed_bias_std_mps: sigma_0, std of the speed bias at the first measurement.
    speed_bias_final_std_mps / speed_noise_decay_s: sigma_inf and T, the bias std tends to
    sigma_inf with time constant T as the object is tracked (`speed_bias_std_at`);
    T = inf (default) keeps it at sigma_0 (sigma_inf then plays no role).
    speed_bias_corr_s: tau, correlation time of the standardized bias.
    speed_white_std_mps: sigma_w of the white speed noise (does not decay).
    tracking_range_m: a detected vehicle is measured while its bumper gap to the EV
        (ahead or behind) is at most this; beyond it the track is lost and the vehicle
        must be detected again. inf (default): once detected, always measured (the
        paper's experiments). The lane scenarios use 150 m: traffic that drove out of
        sight leaves the belief.
    line_of_sight: hide what the sensor cannot see in the world frame (raqmdp.perception.sensor).
    mount_x_m, mount_y_m: the sensor's mount point, forward and left of the EV's
        front-bumper centre in the EV's frame (line of sight only).
    min_visible_share: a vehicle is visible iff at least this share of its outline's
        angular width is unobstructed (raqmdp.perception.occlusion: why 0.4).
    """

    range_m: float = required(
        Rule(
            "float",
            0,
            LENGTH_MAX_M,
            low_open=True,
            inf=True,
            unit="m",
            help="sensor range R: 10% detection probability (inf: unlimited)",
        )
    )
    detection_width_m: float = ruled(
        3.0,
        Rule(
            "float",
            0,
            LENGTH_MAX_M,
            low_open=True,
            unit="m",
            help="width k of the logistic detection curve",
        ),
    )
    position_noise_m: float = ruled(0.0, _NONNEGATIVE)  # per-frame position noise std [m]
    # objects with road coordinate below it are hidden [m]
    visible_from_m: float = ruled(-math.inf, Rule("float", neg_inf=True, unit="m"))
    speed_bias_std_mps: float = ruled(
        0.0,
        Rule(
            "float",
            0,
            SPEED_NOISE_MAX_MPS,
            unit="m/s",
            help="initial std of the merging vehicle's speed bias",
        ),
    )
    speed_bias_final_std_mps: float = ruled(0.0, _NONNEGATIVE)  # sigma_inf [m/s]
    speed_noise_decay_s: float = ruled(math.inf, _POSITIVE_OR_INF)  # T, inf: no decay [s]
    speed_bias_corr_s: float = ruled(2.0, _POSITIVE)  # tau, bias correlation time [s]
    speed_white_std_mps: float = ruled(0.0, _NONNEGATIVE)  # sigma_w, white noise std [m/s]
    frame_s: float = ruled(0.05, _POSITIVE)  # sensor frame (the 20 Hz simulation step) [s]
    tracking_range_m: float = ruled(math.inf, _POSITIVE_OR_INF)  # measured while |gap| <= [m]
    line_of_sight: bool = ruled(False, Rule("bool"))  # occlusion by outlines and occluders
    mount_x_m: float = ruled(0.0, _FINITE)  # mount point, forward of the bumper centre [m]
    mount_y_m: float = ruled(0.0, _FINITE)  # mount point, left of the bumper centre [m]
    min_visible_share: float = ruled(  # visible iff share >= this [-]
        DEFAULT_MIN_VISIBLE_SHARE, Rule("float", 0, 1, low_open=True)
    )

    def __post_init__(self) -> None:
        check_fields(self)

    @property
    def speed_noise_decays(self) -> bool:
        """True if the bias std changes with the track age (T finite, sigma_inf != sigma_0)."""
        return (
            math.isfinite(self.speed_noise_decay_s)
            and self.speed_bias_final_std_mps != self.speed_bias_std_mps
        )

    def speed_bias_std_at(self, age_s: float) -> float:
        """sigma_b(age) = sigma_inf + (sigma_0 - sigma_inf) exp(-age / T) [m/s]; exactly
        sigma_0 when the noise does not decay. age_s: time since the first measurement."""
        if not self.speed_noise_decays:
            return self.speed_bias_std_mps
        final = self.speed_bias_final_std_mps
        return final + (self.speed_bias_std_mps - final) * math.exp(
            -max(age_s, 0.0) / self.speed_noise_decay_s
        )

    @property
    def d50_m(self) -> float:
        """Gap at which the per-frame detection probability is 0.5: R - k ln 9 [m]."""
        return self.range_m - self.detection_width_m * math.log(9.0)


# The scenario file's [sensor] table: every field but frame_s (the simulation's step).
TABLE_FIELDS = tuple(f.name for f in fields(SensorParams) if f.name != "frame_s")
TABLE_RULES: dict[str, Rule] = {
    k: r for k, r in rules_of(SensorParams).items() if k in TABLE_FIELDS
}
# range_m is required in scenario.toml; its default (unlimited) serves overrides only
TABLE_DEFAULTS: dict[str, float | bool] = {
    name: math.inf if name == "range_m" else default_of(SensorParams, name) for name in TABLE_FIELDS
}
