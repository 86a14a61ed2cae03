"""The merging vehicle's intention, estimated from its track: p(yield) (docs/intention.md).

Two hypotheses about the merger (MV), each a prediction of its acceleration from what is
tracked (its speed v and road coordinate x, the EV's position and speed):

- go: it drives its IDM to the merge point ignoring the EV, and follows the EV once the EV
  is past the merge point ahead of it (a_go = IDM(v, gap to the EV's rear, v_EV), else the
  free-road IDM);
- yield: it gives way, i.e. it treats the stop line of the merge junction as a standing
  obstacle (a_yield = min(a_go, IDM(v, x_stop - x, 0)), the way SUMO's minor-link vehicle
  plans to wait at the link).

IDM in SUMO's form (the MV is a SUMO vehicle of the scenario's IDM type; `IntentionModel`
holds that type's values): a = a_max [1 - (v / v0)^delta - (s* / s)^2],
s* = s0 + max(0, v T + v (v - v_lead) / (2 sqrt(a_max b))).

The estimate is a multiple-model filter: one Kalman filter per hypothesis over [v, b]
(the MV's speed and the sensor's speed bias, modelled as the sensor makes it, as in the
tracker), each predicting the speed with its own acceleration, and both fed the raw speed
measurements z = v + b + w of the MV:

    v_k = v_{k-1} + a_h(x_k, v_{k-1}) dt + n_k,   Var n_k = sigma_m^2 tau_m dt,
    b_k = phi (s_k / s_{k-1}) b_{k-1} + e_k       (the tracker's bias model),

n the hypothesis' model error (an acceleration error of std sigma_m and correlation time
tau_m, integrated). The innovations nu_h of one filter are white under its hypothesis, so
the likelihood ratio of the measurements is the product of the per-frame ratios
N(nu_yield; 0, S_yield) / N(nu_go; 0, S_go) (exact for linear-Gaussian models; here the
models are linearised at each filter's own speed). The log-odds l = ln p / (1 - p):

    l <- l_prior + (1 - dt / tau_f) (l - l_prior)
         + ln N(nu_yield; 0, S_yield) - ln N(nu_go; 0, S_go)

relaxing toward the prior with time constant tau_f (a driver's intention can change, and
a stale certainty must not survive a changed situation); |l| <= clip_log_odds.

The estimate stops changing when the MV reaches the stop line or the EV's rear passes the
merge point (the intention is then acted out or moot); before the first observation it
is the prior. Once the EV is through the junction a yielding MV has nothing to give way
to: a_yield = a_go. numpy only, no libsumo.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .sensor import SensorParams


@dataclass(frozen=True)
class IntentionModel:
    """The estimate's model (SI units). IDM values: the scenario's merger vType.

    accel_mps2 (a_max), decel_mps2 (b), min_gap_m (s0), headway_s (T: SUMO's tau default),
    delta, max_speed_mps (v0); ego_length_m: the EV's length (its rear is the MV's lead);
    stop_before_merge_m: the stop line's distance before the merge point x_m (the ramp's
    end: 4 m before x_m in highway-ramp-yield); model_std_mps2: sigma_m and
    correlation_s: tau_m, the hypotheses' acceleration error; forget_s: tau_f;
    clip_log_odds: |l| is kept below this.
    """

    accel_mps2: float = 2.0
    decel_mps2: float = 4.0
    min_gap_m: float = 2.0
    headway_s: float = 1.0
    delta: float = 4.0
    max_speed_mps: float = 29.17
    ego_length_m: float = 5.0
    stop_before_merge_m: float = 4.0
    model_std_mps2: float = 0.5
    correlation_s: float = 1.0
    forget_s: float = 10.0
    clip_log_odds: float = 9.0  # p in [1.2e-4, 1 - 1.2e-4]

    def __post_init__(self) -> None:
        for name in (
            "accel_mps2",
            "decel_mps2",
            "headway_s",
            "delta",
            "max_speed_mps",
            "model_std_mps2",
            "correlation_s",
            "forget_s",
            "clip_log_odds",
        ):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                raise ValueError(f"IntentionModel.{name} = {value!r}: must be a finite number > 0")
        for name in ("min_gap_m", "ego_length_m", "stop_before_merge_m"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value >= 0):
                raise ValueError(f"IntentionModel.{name} = {value!r}: must be a finite number >= 0")


def idm_accel(
    model: IntentionModel, speed_mps: float, gap_m: float, lead_speed_mps: float
) -> float:
    """SUMO-form IDM acceleration [m/s^2]; gap_m = inf: free road."""
    v = max(speed_mps, 0.0)
    free = 1.0 - (v / model.max_speed_mps) ** model.delta
    if not math.isfinite(gap_m):
        return model.accel_mps2 * free
    s_star = model.min_gap_m + max(
        0.0,
        v * model.headway_s
        + v * (v - lead_speed_mps) / (2.0 * math.sqrt(model.accel_mps2 * model.decel_mps2)),
    )
    gap = max(gap_m, 0.1)
    return model.accel_mps2 * (free - (s_star / gap) ** 2)


def hypothesis_accels(
    model: IntentionModel,
    mv_position_m: float,
    mv_speed_mps: float,
    merge_x_m: float,
    ego_position_m: float,
    ego_speed_mps: float,
) -> tuple[float, float]:
    """(a_go, a_yield) predicted for the MV [m/s^2] (module docstring), each clipped to
    [-2 b, a_max] (an IDM with a tiny gap would predict any deceleration)."""
    ego_rear = ego_position_m - model.ego_length_m
    stop_x = merge_x_m - model.stop_before_merge_m
    if ego_position_m >= merge_x_m and ego_rear > mv_position_m:
        # the EV is on the lane the MV merges into, ahead of it: its leader
        a_go = idm_accel(model, mv_speed_mps, ego_rear - mv_position_m, ego_speed_mps)
    else:  # a merger that goes ignores the EV until both are past the junction
        a_go = idm_accel(model, mv_speed_mps, math.inf, 0.0)
    if ego_rear >= stop_x:
        a_yield = a_go  # the EV is through: nothing left to give way to
    else:
        a_yield = min(a_go, idm_accel(model, mv_speed_mps, stop_x - mv_position_m, 0.0))
    low = -2.0 * model.decel_mps2
    return (min(max(a_go, low), model.accel_mps2), min(max(a_yield, low), model.accel_mps2))


# The filters' covariance path by its inputs (P's bytes, dt, the age, whether measured,
# the model): (f_bb, P, S, K) after the step. It depends on the measurement times alone,
# never on a hypothesis' acceleration or a measured value, and every estimator starts from
# the same P0 at the same dt, so a warm sweep's episodes retrace it: made once, read-only.
_PATHS: dict[tuple, tuple] = {}
_MAX_PATHS = 16384


class _HypothesisFilters:
    """The two hypotheses' Kalman filters over [v, b] (speed, sensor bias), each driven by
    its a_h: v_k = v_{k-1} + a_h dt + n, b as the sensor makes it (the tracker's bias
    model), z = v + b + w. Both start from the same P0 and take the same steps, so their
    covariances, innovation variances S and gains are one (made once per input, _PATHS);
    each keeps its own mean. `step` returns each one's ln N(innovation; 0, S)."""

    def __init__(self, z0_mps: float, sensor: SensorParams, model_var_rate: float):
        self.sensor = sensor
        self.q = model_var_rate  # variance added to v per second [(m/s)^2/s]
        self.r = max(sensor.speed_white_std_mps**2, 1e-6)
        s0 = sensor.speed_bias_std_at(0.0)
        # [v, b] of go, of yield
        self.means: tuple[tuple[float, float], ...] = ((z0_mps, 0.0), (z0_mps, 0.0))
        self.cov = np.array([[s0 * s0 + self.r, -s0 * s0], [-s0 * s0, s0 * s0]])
        self.age_s = 0.0
        self._model = (  # every input of the covariance path but P, dt, the age and z
            self.q,
            self.r,
            sensor.speed_bias_corr_s,
            sensor.speed_bias_std_mps,
            sensor.speed_bias_final_std_mps,
            sensor.speed_noise_decay_s,
        )

    def step(
        self, dt_s: float, accels_mps2: tuple[float, float], z_mps: float | None
    ) -> tuple[float, float]:
        key = (self.cov.tobytes(), dt_s, self.age_s, z_mps is not None, self._model)
        path = _PATHS.get(key)
        if path is None:
            if len(_PATHS) >= _MAX_PATHS:
                _PATHS.clear()
            path = _PATHS[key] = self._covariance_path(dt_s, z_mps is not None)
        f_bb, self.cov, s, (k_v, k_b) = path
        self.age_s += dt_s
        # f @ mean + [a dt, 0] with F = diag(1, f_bb): its zero products are exact, so in
        # floats (the + 0.0 too: it makes a -0.0 what numpy's sum makes it, +0.0)
        means = tuple((v + a * dt_s, f_bb * b + 0.0) for (v, b), a in zip(self.means, accels_mps2))
        if z_mps is None:
            self.means = means
            return 0.0, 0.0
        out, updated = [], []
        for v, b in means:
            innovation = z_mps - v - b
            updated.append((v + k_v * innovation, b + k_b * innovation))
            out.append(-0.5 * (math.log(2.0 * math.pi * s) + innovation * innovation / s))
        self.means = tuple(updated)
        return out[0], out[1]

    def _covariance_path(self, dt_s: float, measured: bool) -> tuple:
        """(f_bb, P after the step, S, K as floats); unmeasured: S None, K zeros."""
        phi = math.exp(-dt_s / self.sensor.speed_bias_corr_s)
        s_prev = self.sensor.speed_bias_std_at(self.age_s)
        s_next = self.sensor.speed_bias_std_at(self.age_s + dt_s)
        f_bb, q_bb = (
            (phi * s_next / s_prev, s_next * s_next * (1.0 - phi * phi))
            if s_prev > 0
            else (0.0, s_next * s_next)
        )
        f = np.array([[1.0, 0.0], [0.0, f_bb]])
        cov = f @ self.cov @ f.T + np.diag([self.q * dt_s, q_bb])
        if not measured:
            cov.setflags(write=False)
            return f_bb, cov, None, (0.0, 0.0)
        s = cov[0, 0] + 2.0 * cov[0, 1] + cov[1, 1] + self.r
        gain = (cov @ np.array([1.0, 1.0])) / s
        h = np.array([[1.0, 1.0]])
        i_kh = np.eye(2) - np.outer(gain, h)
        cov = i_kh @ cov @ i_kh.T + self.r * np.outer(gain, gain)
        cov.setflags(write=False)
        return f_bb, cov, float(s), tuple(gain.tolist())


class IntentionEstimator:
    """p(yield) of one merging vehicle, updated every frame from its track.

    merge_x_m: the merge point x_m. prior: p(yield) before any observation, in (0, 1).
    sensor: the sensor model (its speed-noise model, as the tracker uses it).
    """

    def __init__(
        self,
        merge_x_m: float,
        prior: float = 0.5,
        model: IntentionModel = IntentionModel(),
        sensor: SensorParams | None = None,
    ):
        if not (isinstance(prior, (int, float)) and 0.0 < prior < 1.0):
            raise ValueError(f"intention prior = {prior!r}: must be a number in (0, 1)")
        if not math.isfinite(merge_x_m):
            raise ValueError(f"merge_x_m = {merge_x_m!r}: must be finite")
        self.merge_x_m = float(merge_x_m)
        self.model = model
        self.sensor = sensor if sensor is not None else SensorParams(range_m=math.inf)
        self.prior = float(prior)
        self._prior_log_odds = math.log(prior / (1.0 - prior))
        self.log_odds = self._prior_log_odds
        self._filters: _HypothesisFilters | None = None
        self._last_s: float | None = None
        self.settled = False

    @property
    def p_yield(self) -> float:
        return 1.0 / (1.0 + math.exp(-self.log_odds))

    def update(self, time_s: float, track, ego_position_m: float, ego_speed_mps: float) -> float:
        """Fuse one frame of the MV's track (position_m, measured_speed_mps, last_seen_s);
        returns p(yield)."""
        m = self.model
        if (
            self.settled
            or track.position_m >= self.merge_x_m - m.stop_before_merge_m
            or ego_position_m - m.ego_length_m >= self.merge_x_m
        ):
            self.settled = True
            return self.p_yield
        fresh = abs(track.last_seen_s - time_s) < 1e-9 and math.isfinite(track.measured_speed_mps)
        if self._filters is None:
            if not fresh:
                return self.p_yield
            rate = m.model_std_mps2**2 * m.correlation_s
            self._filters = _HypothesisFilters(track.measured_speed_mps, self.sensor, rate)
            self._last_s = time_s
            return self.p_yield
        assert self._last_s is not None  # set with the filters
        dt = time_s - self._last_s
        if dt <= 0:
            return self.p_yield
        self._last_s = time_s
        z = track.measured_speed_mps if fresh else None
        (v_go, _), (v_yield, _) = self._filters.means
        a_go, _ = hypothesis_accels(
            m, track.position_m, float(v_go), self.merge_x_m, ego_position_m, ego_speed_mps
        )
        _, a_yield = hypothesis_accels(
            m, track.position_m, float(v_yield), self.merge_x_m, ego_position_m, ego_speed_mps
        )
        go, stay = self._filters.step(dt, (a_go, a_yield), z)
        evidence = stay - go
        relax = max(0.0, 1.0 - dt / m.forget_s)
        log_odds = self._prior_log_odds + relax * (self.log_odds - self._prior_log_odds) + evidence
        self.log_odds = min(max(log_odds, -m.clip_log_odds), m.clip_log_odds)
        return self.p_yield
