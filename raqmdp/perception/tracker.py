"""Tracker: detections -> tracks, with a Kalman filter over each object's speed.

Association is by the object's id (SUMO vehicle ids): there is no data-association
problem in this testbed. A track exists from an object's first detection on; while the
object is hidden (field of view) its track coasts on the filter's prediction; it is dropped
when the vehicle leaves the simulation.

Speed filter (one per object of interest), state x = [v, a, b]: speed, acceleration and
the sensor's speed bias, the bias modelled exactly as the sensor makes it (colored-noise
state augmentation): b_k = sigma_b(age_k) u_k with u the standardized AR(1), so over a
step from age_{k-1} to age_k = age_{k-1} + dt, with s_k = sigma_b(age_k)
(`SensorParams.speed_bias_std_at`), b_k = phi (s_k / s_{k-1}) b_{k-1} + s_k sqrt(1 - phi^2) e_k.
Only speed measurements feed it (the paper's experiment 2 has noise on the MV's velocity
only; positions are not differentiated):

    x_k = F x_{k-1} + w_k,  F = [[1, dt, 0], [0, 1, 0], [0, 0, phi s_k / s_{k-1}]]
    Q = q [[dt^3/3, dt^2/2, 0], [dt^2/2, dt, 0], [0, 0, 0]] + s_k^2 (1 - phi^2) e_b e_b^T
    z_k = H x_k + w,  H = [1, 0, 1],  R = max(sigma_w^2, r_min),  phi = exp(-dt / tau)

(s_{k-1} = 0, possible only at age 0 with sigma_0 = 0: b_{k-1} = 0 carries no information
on u, so F_bb = 0 and Q_bb = s_k^2.) q is the spectral density of a white jerk
(`TrackerParams.jerk_psd_m2ps5`). The filter starts at the first measurement z_0 (age 0,
s_0 = sigma_0) with a diffuse prior on v, b ~ N(0, s_0^2) and a ~ N(0, sigma_a0^2): mean
[z_0, 0, 0], Var v = s_0^2 + R, Cov(v, b) = -s_0^2 (since v - z_0 = -b - w), Var b = s_0^2,
Var a = sigma_a0^2. The reported sigma_N^2(t) = P_vv starts at sigma_0^2 + sigma_w^2 and
falls as the object is tracked (and with the bias std when that decays).
Positions are the latest measurement (extrapolated with the filter while coasting).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .filter_steps import EYE, H, predict_many, read_only, state_of, step_many
from .frozen import record_maker
from .sensor import Detection, SensorParams

# F, Q and their bytes by (dt, the age if the bias std ages, the filter's model): the very
# arrays `SpeedFilter.transition` builds of those inputs, made once and read-only
_TRANSITIONS: dict[tuple, tuple[np.ndarray, np.ndarray, bytes, tuple]] = {}
_MAX_TRANSITIONS = 4096


@dataclass(frozen=True)
class TrackerParams:
    """Speed-filter tuning (SI units); see docs/sensor_model.md for the choice.

    jerk_psd_m2ps5: q, spectral density of the white jerk driving the acceleration state.
    initial_accel_std_mps2: sigma_a0, prior std of an object's acceleration at first sight.
    min_measurement_var_mps2: r_min, floor on R so a noise-free sensor stays well-posed.
    """

    jerk_psd_m2ps5: float = 0.2  # q [m^2/s^5]
    initial_accel_std_mps2: float = 2.0  # sigma_a0 (= a_max of Table 1) [m/s^2]
    min_measurement_var_mps2: float = 1e-6  # r_min [(m/s)^2]

    def __post_init__(self) -> None:
        for name in ("jerk_psd_m2ps5", "initial_accel_std_mps2", "min_measurement_var_mps2"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                raise ValueError(f"TrackerParams.{name} = {value!r}: must be a finite number > 0")


@dataclass(frozen=True)
class Track:
    """What the planner knows of one object (road frame, SI units).

    speed_var_mps2 is sigma_N^2(t) of the paper (0 for exactly measured vehicles).
    """

    id: str
    position_m: float  # front bumper road coordinate [m]
    speed_mps: float  # estimated longitudinal speed [m/s]
    speed_var_mps2: float  # sigma_N^2, variance of the speed estimate [(m/s)^2]
    length_m: float  # [m]
    lane_from_m: float  # see raqmdp.world [m]
    first_seen_s: float  # time of first detection [s]
    age_s: float  # time since first detection [s]
    last_seen_s: float  # time of the latest measurement [s]
    measured_speed_mps: float = math.nan  # latest raw speed measurement, for traces [m/s]
    lane: int = 0  # main-road lane it is on or merges into (raqmdp.world.road_lane)
    road_from_m: float | None = None  # from where it is on that lane (None: lane_from_m) [m]


_track = record_maker(Track)  # Track(*values) without the frozen dataclass's __init__


class SpeedFilter:
    """Kalman filter over [v, a, b] (see module docstring). mean: [3], cov: [3, 3].

    age_s: time since the first measurement z0 (the track age the sensor's bias std
    depends on); `predict(dt_s)` advances it.
    """

    def __init__(self, z0_mps: float, sensor: SensorParams, params: TrackerParams):
        self._sensor = sensor
        self._tau = sensor.speed_bias_corr_s
        self._q = params.jerk_psd_m2ps5
        self.r = max(sensor.speed_white_std_mps**2, params.min_measurement_var_mps2)
        self.age_s = 0.0
        self._ages = sensor.speed_noise_decays  # whether F, Q depend on the age (or dt only)
        # every input of `transition` but dt and the age: the key of _TRANSITIONS
        self._model = (
            self._tau,
            self._q,
            sensor.speed_bias_std_mps,
            sensor.speed_bias_final_std_mps,
            sensor.speed_noise_decay_s,
        )
        self._fq_dt = math.nan  # the last dt of `_fq` when F, Q depend on dt alone
        self._fq_last: tuple | None = None
        bias_var = sensor.speed_bias_std_at(0.0) ** 2
        self._m = (float(z0_mps), 0.0, 0.0)  # the mean [v, a, b] as floats
        self._state = state_of(
            np.array(
                [
                    [bias_var + self.r, 0.0, -bias_var],
                    [0.0, params.initial_accel_std_mps2**2, 0.0],
                    [-bias_var, 0.0, bias_var],
                ]
            )
        )

    @property
    def mean(self) -> np.ndarray:
        """[v, a, b], a new array (the filter keeps floats)."""
        return np.array(self._m)

    @mean.setter
    def mean(self, value) -> None:
        self._m = tuple(np.asarray(value, dtype=np.float64).tolist())

    @property
    def cov(self) -> np.ndarray:
        """[3, 3], read-only: the interned covariance (raqmdp.perception.filter_steps)."""
        return self._state.cov

    @cov.setter
    def cov(self, value) -> None:
        self._state = state_of(value)

    def transition(self, dt_s: float, age_s: float | None = None) -> tuple[np.ndarray, np.ndarray]:
        """F and Q over dt_s from track age age_s (default: the filter's current age)."""
        age_s = self.age_s if age_s is None else age_s
        phi = math.exp(-dt_s / self._tau)
        s_prev = self._sensor.speed_bias_std_at(age_s)
        s_next = self._sensor.speed_bias_std_at(age_s + dt_s)
        if s_prev > 0:
            f_bb, q_bb = phi * (s_next / s_prev), s_next * s_next * (1.0 - phi * phi)
        else:  # b_prev = 0 says nothing about u_prev ~ N(0, 1): b_next ~ N(0, s_next^2)
            f_bb, q_bb = 0.0, s_next * s_next
        f = np.array([[1.0, dt_s, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, f_bb]])
        q = np.zeros((3, 3))
        q[0, 0] = self._q * dt_s**3 / 3.0
        q[0, 1] = q[1, 0] = self._q * dt_s**2 / 2.0
        q[1, 1] = self._q * dt_s
        q[2, 2] = q_bb
        return f, q

    def predict(self, dt_s: float) -> None:
        predict_many([self], [dt_s])

    def _fq(self, dt_s: float) -> tuple[np.ndarray, np.ndarray, bytes, tuple]:
        """(F, Q, their bytes, F's entries as floats) of `transition(dt_s)`, made once per
        input: a sweep's frames share dt, and every track's ages run through the same
        doubles. Without the bias decay the last dt's are kept on the filter too."""
        if dt_s == self._fq_dt:
            assert self._fq_last is not None  # set with _fq_dt below
            return self._fq_last
        key = (dt_s, self.age_s if self._ages else 0.0, self._model)
        cached = _TRANSITIONS.get(key)
        if cached is None:
            if len(_TRANSITIONS) >= _MAX_TRANSITIONS:
                _TRANSITIONS.clear()
            f, q = self.transition(dt_s)
            entries = tuple(f.ravel().tolist())
            cached = (read_only(f), read_only(q), f.tobytes() + q.tobytes(), entries)
            _TRANSITIONS[key] = cached
        if not self._ages:
            self._fq_dt, self._fq_last = dt_s, cached
        return cached

    def update(self, z_mps: float) -> None:
        s = H @ self.cov @ H + self.r
        gain = self.cov @ H / s
        self.mean = self.mean + gain * (z_mps - H @ self.mean)
        i_kh = EYE - gain[:, None] * H  # np.outer(gain, H), the same product
        self.cov = i_kh @ self.cov @ i_kh.T + self.r * (gain[:, None] * gain)  # Joseph form


@dataclass
class _TrackState:
    first_seen_s: float
    last_seen_s: float
    time_s: float  # time the state refers to
    position_m: float
    length_m: float
    lane_from_m: float
    measured_speed_mps: float
    speed_filter: SpeedFilter | None  # None: exactly measured vehicle
    lane: int = 0
    road_from_m: float | None = None


class Tracker:
    """Tracks keyed by object id; `update` once per frame with that frame's detections."""

    def __init__(self, sensor: SensorParams, params: TrackerParams = TrackerParams()):
        self.sensor = sensor
        self.params = params
        self._tracks: dict[str, _TrackState] = {}

    def update(
        self,
        time_s: float,
        detections: tuple[Detection, ...],
        present_ids: set[str] | frozenset[str] | None = None,
    ) -> tuple[Track, ...]:
        """Advance every track to time_s, fuse the detections and return the tracks sorted
        by id. present_ids: vehicles still in the simulation (others' tracks are dropped);
        None keeps all. Exactly measured vehicles not detected this frame are dropped."""
        measured = {d.id: d for d in detections}
        for vehicle_id in list(self._tracks):
            state = self._tracks[vehicle_id]
            gone = present_ids is not None and vehicle_id not in present_ids
            if gone or (state.speed_filter is None and vehicle_id not in measured):
                del self._tracks[vehicle_id]
        coasting: tuple[list, list] = ([], [])  # (filters, dt): predicted only
        measured_steps: tuple[list, list, list] = ([], [], [])  # (filters, dt, z)
        for vehicle_id, state in self._tracks.items():
            if vehicle_id not in measured:
                self._coast(state, time_s, coasting)
        for detection in detections:
            self._fuse(detection, measured_steps)
        predict_many(*coasting)
        step_many(*measured_steps)
        return self.tracks(time_s)

    def tracks(self, time_s: float) -> tuple[Track, ...]:
        out = []
        tracks = self._tracks
        for vehicle_id in sorted(tracks):
            state = tracks[vehicle_id]
            flt = state.speed_filter
            if flt is None:
                speed, var = state.measured_speed_mps, 0.0
            else:
                speed, var = flt._m[0], flt._state.var_v
            out.append(
                _track(
                    vehicle_id,
                    state.position_m,
                    speed,
                    var,
                    state.length_m,
                    state.lane_from_m,
                    state.first_seen_s,
                    time_s - state.first_seen_s,
                    state.last_seen_s,
                    state.measured_speed_mps,
                    state.lane,
                    state.road_from_m,
                )
            )
        return tuple(out)

    def _coast(self, state: _TrackState, time_s: float, predicted: tuple[list, list]) -> None:
        dt_s = time_s - state.time_s
        if state.speed_filter is not None and dt_s > 0:
            v, a, _ = state.speed_filter._m
            state.position_m += v * dt_s + 0.5 * a * dt_s * dt_s
            predicted[0].append(state.speed_filter)
            predicted[1].append(dt_s)
        state.time_s = time_s

    def _fuse(self, d: Detection, steps: tuple[list, list, list]) -> None:
        """A detection into its track; its filter's predict and update are queued."""
        state = self._tracks.get(d.id)
        if state is None:
            flt = None if d.exact else SpeedFilter(d.speed_mps, self.sensor, self.params)
            self._tracks[d.id] = _TrackState(
                d.time_s,
                d.time_s,
                d.time_s,
                d.position_m,
                d.length_m,
                d.lane_from_m,
                d.speed_mps,
                flt,
                d.lane,
                d.road_from_m,
            )
            return
        if state.speed_filter is not None:
            steps[0].append(state.speed_filter)
            steps[1].append(d.time_s - state.time_s)
            steps[2].append(d.speed_mps)
        state.time_s = state.last_seen_s = d.time_s
        state.position_m = d.position_m
        state.length_m = d.length_m
        state.lane_from_m = d.lane_from_m
        state.lane, state.road_from_m = d.lane, d.road_from_m
        state.measured_speed_mps = d.speed_mps
