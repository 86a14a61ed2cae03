"""Perception: detection curve, sensor noise, seeding, speed tracker, Perception facade."""

from __future__ import annotations

import dataclasses
import math
import subprocess
import sys

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from raqmdp.perception import (
    Perception,
    SensorParams,
    SpeedFilter,
    SpeedNoise,
    TrackerParams,
    detection_probability,
    paper_realization_seed,
    perception_rng,
)
from raqmdp.perception.sensor import Sensor
from raqmdp.perception.speed_noise import DRAW_AHEAD
from raqmdp.world import VehicleTruth, WorldSnapshot

DT = 0.05
NOISY = SensorParams(
    range_m=math.inf, speed_bias_std_mps=1.0, speed_bias_corr_s=2.0, speed_white_std_mps=1.0
)
# the highway-ramp scenario's [sensor] noise: bias std 2.5 -> 0.5 m/s, time constant 2 s
DECAYING = SensorParams(
    range_m=math.inf,
    speed_bias_std_mps=2.5,
    speed_bias_final_std_mps=0.5,
    speed_noise_decay_s=2.0,
    speed_bias_corr_s=1.0,
    speed_white_std_mps=0.5,
)


def vehicle(
    vehicle_id: str, position_m: float, speed_mps: float = 0.0, lane_from_m: float = -math.inf
) -> VehicleTruth:
    return VehicleTruth(vehicle_id, position_m, speed_mps, 0.0, 5.0, 0, "e", lane_from_m)


def snapshot(time_s: float, *others: VehicleTruth, ego_m: float = 0.0) -> WorldSnapshot:
    return WorldSnapshot(time_s, vehicle("ego", ego_m, 20.0), tuple(others))


def idm_free_speeds(v0_mps: float = 20.0, duration_s: float = 10.0) -> np.ndarray:
    """Free-road IDM (Table 1) speeds every frame: 20 -> 25.44 m/s in 4.5 s."""
    speeds = [v0_mps]
    for _ in range(int(round(duration_s / DT))):
        v = speeds[-1]
        speeds.append(v + DT * 2.0 * (1.0 - (v / 29.17) ** 4))
    return np.array(speeds)


def track_speeds(
    params: SensorParams, speeds: np.ndarray, seed: int, tracker: TrackerParams | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """Feed an always-visible MV with these speeds; estimate and variance every frame."""
    perception = Perception(params, perception_rng(seed), {"mv"}, tracker)
    est, var = np.empty(len(speeds)), np.empty(len(speeds))
    x = 100.0
    for k, v in enumerate(speeds):
        (track,) = perception.observe(snapshot(k * DT, vehicle("mv", x, v, 300.0)))
        est[k], var[k] = track.speed_mps, track.speed_var_mps2
        x += v * DT
    return est, var


# --- detection curve -------------------------------------------------------------------


@pytest.mark.parametrize("range_m", [20.0, 60.0, 150.0])
@pytest.mark.parametrize("width_m", [0.5, 3.0, 10.0])
def test_detection_probability_is_one_tenth_at_range(range_m, width_m):
    params = SensorParams(range_m=range_m, detection_width_m=width_m)
    assert detection_probability(range_m, params) == pytest.approx(0.1, abs=1e-12)
    assert detection_probability(params.d50_m, params) == pytest.approx(0.5, abs=1e-12)


def test_detection_probability_limits_and_shape():
    params = SensorParams(range_m=60.0)
    p = detection_probability(np.array([[-1e3, 0.0], [60.0, 1e4]]), params)
    assert p.shape == (2, 2)
    assert p[0, 0] == pytest.approx(1.0) and p[1, 1] == pytest.approx(0.0, abs=1e-300)
    assert p[0, 1] > 0.999
    always = SensorParams(range_m=math.inf)
    assert np.all(detection_probability(np.array([0.0, 1e6]), always) == 1.0)
    assert isinstance(detection_probability(10.0, params), float)


@settings(max_examples=200, deadline=None)
@given(
    range_m=st.floats(1.0, 500.0),
    width_m=st.floats(0.1, 30.0),
    d1=st.floats(-100.0, 1000.0),
    delta=st.floats(1e-3, 100.0),
)
def test_detection_probability_is_monotone_decreasing(range_m, width_m, d1, delta):
    params = SensorParams(range_m=range_m, detection_width_m=width_m)
    p1, p2 = detection_probability([d1, d1 + delta], params)
    assert 0.0 <= p2 <= p1 <= 1.0
    if 1e-6 < p1 < 1.0 - 1e-6:  # strictly, where the change is resolvable in float64
        assert p2 < p1


@pytest.mark.parametrize(
    "field, value",
    [
        ("range_m", 0.0),
        ("range_m", -5.0),
        ("range_m", math.nan),
        ("detection_width_m", 0.0),
        ("position_noise_m", -1.0),
        ("visible_from_m", math.inf),
        ("speed_bias_std_mps", -0.1),
        ("speed_bias_corr_s", 0.0),
        ("speed_white_std_mps", math.inf),
        ("frame_s", 0.0),
        ("speed_bias_final_std_mps", -0.1),
        ("speed_bias_final_std_mps", math.inf),
        ("speed_bias_final_std_mps", math.nan),
        ("speed_noise_decay_s", 0.0),
        ("speed_noise_decay_s", -1.0),
        ("speed_noise_decay_s", math.nan),
    ],
)
def test_sensor_params_reject_bad_values_naming_the_field(field, value):
    kwargs = {"range_m": 60.0, field: value}
    with pytest.raises(ValueError, match=field):
        SensorParams(**kwargs)


def test_sensor_params_accept_infinite_range_and_open_field_of_view():
    params = SensorParams(range_m=math.inf, visible_from_m=-math.inf)
    assert params.range_m == math.inf


def test_bias_std_decays_with_the_track_age():
    p = DECAYING
    assert p.speed_noise_decays
    assert p.speed_bias_std_at(0.0) == 2.5
    assert p.speed_bias_std_at(2.0) == pytest.approx(0.5 + 2.0 * math.exp(-1.0), rel=1e-15)
    assert p.speed_bias_std_at(1e4) == pytest.approx(0.5, rel=1e-15)
    ages = np.linspace(0.0, 20.0, 401)
    assert np.all(np.diff([p.speed_bias_std_at(a) for a in ages]) < 0)
    # defaults (T = inf) and sigma_inf = sigma_0: exactly the constant sigma_0
    for constant in (
        SensorParams(range_m=math.inf, speed_bias_std_mps=2.5),
        SensorParams(range_m=math.inf, speed_bias_std_mps=2.5, speed_bias_final_std_mps=0.5),
        SensorParams(
            range_m=math.inf,
            speed_bias_std_mps=0.3,
            speed_bias_final_std_mps=0.3,
            speed_noise_decay_s=1.0,
        ),
    ):
        assert not constant.speed_noise_decays
        assert all(
            constant.speed_bias_std_at(a) == constant.speed_bias_std_mps for a in (0.0, 1.0, 1e6)
        )
    # a std that grows (sigma_inf > sigma_0) is allowed: the model is the same
    growing = SensorParams(range_m=math.inf, speed_bias_final_std_mps=1.0, speed_noise_decay_s=1.0)
    assert growing.speed_bias_std_at(0.0) == 0.0
    assert growing.speed_bias_std_at(1.0) == pytest.approx(1.0 - math.exp(-1.0))


def test_scenario_sensor_defaults_are_the_sensor_params_defaults():
    from raqmdp.cosim.scenario import SENSOR_DEFAULTS, load_scenario

    defaults = {
        f.name: f.default
        for f in dataclasses.fields(SensorParams)
        if f.name not in ("range_m", "frame_s")
    }
    assert {k: v for k, v in SENSOR_DEFAULTS.items() if k != "range_m"} == defaults
    ramp = SensorParams(**load_scenario("highway-ramp").sensor)
    assert (
        ramp.speed_bias_std_mps,
        ramp.speed_bias_final_std_mps,
        ramp.speed_noise_decay_s,
        ramp.speed_bias_corr_s,
        ramp.speed_white_std_mps,
    ) == (2.5, 0.5, 2.0, 1.0, 0.5)
    assert dataclasses.replace(ramp, visible_from_m=-math.inf) == DECAYING


def test_empirical_detection_frequency_at_range_is_one_tenth():
    params = SensorParams(range_m=60.0, detection_width_m=3.0)
    n = 20_000
    # rear bumper exactly R ahead of the EV's front bumper: position = R + length
    others = tuple(vehicle(f"o{i}", 60.0 + 5.0) for i in range(n))
    sensor = Sensor(params, perception_rng(1))
    detections = sensor.measure(snapshot(0.0, *others))
    frequency = len(detections) / n
    assert frequency == pytest.approx(0.1, abs=4.5 * math.sqrt(0.09 / n))
    # the next frame draws again for the undetected ones only
    assert len(sensor.undetected_objects_of_interest()) == n - len(detections)


# --- noise and seeding -----------------------------------------------------------------


def test_bias_is_a_stationary_ar1_with_the_stated_correlation():
    stream = SpeedNoise(perception_rng(3), corr_s=2.0)
    for _ in range(40_000):
        stream.draw(DT)
    u = np.array(stream.standardized_bias)
    phi = math.exp(-DT / 2.0)
    assert np.std(u) == pytest.approx(1.0, abs=0.1)
    assert np.corrcoef(u[:-1], u[1:])[0, 1] == pytest.approx(phi, abs=0.01)


def test_noise_drawn_ahead_is_what_single_draws_of_three_give():
    n = 3 * DRAW_AHEAD + 5  # across block boundaries
    stream, alone = SpeedNoise(perception_rng(11), corr_s=2.0), perception_rng(11)
    drawn = [stream._three() for _ in range(n)]
    assert drawn == [tuple(alone.standard_normal(3).tolist()) for _ in range(n)]  # bit for bit


def test_speed_measurement_is_truth_plus_scaled_bias_draws():
    params = SensorParams(range_m=math.inf, speed_bias_std_mps=1.5)
    sensor = Sensor(params, perception_rng(5), {"mv"})
    errors = [
        sensor.measure(snapshot(k * DT, vehicle("mv", 50.0, 20.0)))[0].speed_mps - 20.0
        for k in range(30)
    ]
    np.testing.assert_allclose(errors, 1.5 * sensor.standardized_bias_draws("mv"), atol=1e-12)


def test_decaying_bias_is_age_scaled_standardized_draws_also_after_a_hidden_gap():
    params = SensorParams(
        range_m=math.inf,
        visible_from_m=0.0,
        speed_bias_std_mps=2.5,
        speed_bias_final_std_mps=0.5,
        speed_noise_decay_s=2.0,
    )
    sensor = Sensor(params, perception_rng(5), {"mv"})
    ages, errors = [], []
    for k in range(60):
        x = -50.0 if 20 <= k < 40 else 50.0  # hidden from 1 s to 2 s
        for detection in sensor.measure(snapshot(0.5 + k * DT, vehicle("mv", x, 20.0))):
            ages.append(k * DT)  # first measured at 0.5 s: the age counts from there
            errors.append(detection.speed_mps - 20.0)
    u = sensor.standardized_bias_draws("mv")
    assert len(u) == len(errors) == 40
    sigma = np.array([params.speed_bias_std_at(a) for a in ages])
    np.testing.assert_allclose(errors, sigma * u, atol=1e-12)
    # same seed, no decay: the same standardized draws (paper_realization_seed is unchanged)
    flat = Sensor(
        SensorParams(range_m=math.inf, visible_from_m=0.0, speed_bias_std_mps=2.5),
        perception_rng(5),
        {"mv"},
    )
    for k in range(60):
        flat.measure(snapshot(0.5 + k * DT, vehicle("mv", -50.0 if 20 <= k < 40 else 50.0)))
    np.testing.assert_array_equal(flat.standardized_bias_draws("mv"), u)


def test_same_seed_same_episode_different_seed_different_noise():
    params = SensorParams(
        range_m=60.0, position_noise_m=0.3, speed_bias_std_mps=1.0, speed_white_std_mps=0.5
    )

    def run(seed):
        perception = Perception(params, perception_rng(seed), {"obj", "mv"})
        out = []
        for k in range(200):
            world = snapshot(
                k * DT,
                vehicle("obj", 120.0),
                vehicle("mv", 40.0, 20.0),
                vehicle("car", 30.0, 21.0),
                ego_m=k * DT * 20.0,
            )
            out.append(perception.observe(world))
        return out

    assert run(11) == run(11)
    assert run(11) != run(12)


def test_paper_realization_seed_is_the_first_qualifying_seed_of_the_sensor_stream():
    params = NOISY
    seed = paper_realization_seed(params, n_draws=20, threshold=-0.4)

    def first_draws_mean(s):  # through the public Perception, not the helper's code path
        perception = Perception(params, perception_rng(s), {"mv"})
        for k in range(20):
            perception.observe(snapshot(k * DT, vehicle("mv", 50.0, 20.0)))
        return float(np.mean(perception.standardized_bias_draws("mv")[:20]))

    assert first_draws_mean(seed) <= -0.4
    assert all(first_draws_mean(s) > -0.4 for s in range(seed))
    assert paper_realization_seed(params, start_seed=seed + 1) > seed
    with pytest.raises(ValueError, match="no seed"):
        paper_realization_seed(params, threshold=-50.0, max_seed=5)


# --- speed tracker ---------------------------------------------------------------------


def test_tracker_variance_starts_at_measurement_variance_and_falls():
    est, var = track_speeds(NOISY, np.full(101, 20.0), seed=0)
    assert var[0] == pytest.approx(1.0**2 + 1.0**2)
    assert np.all(np.diff(var[:11]) < 0)  # falls over the first half second
    assert np.all(np.diff(var) < 1e-3 * var[0])  # and never rises noticeably
    assert var[20] < 0.6 * var[0] and var[80] < var[20]


def test_tracker_converges_to_a_constant_speed():
    low_noise = SensorParams(range_m=math.inf, speed_bias_std_mps=0.2, speed_white_std_mps=0.5)
    for seed in range(10):
        est, var = track_speeds(low_noise, np.full(101, 22.0), seed)
        assert abs(est[-1] - 22.0) < 0.5  # after 5 s
    # with the experiment-like noise: unbiased, and the reported variance is honest
    errors, sds = [], []
    for seed in range(40):
        est, var = track_speeds(NOISY, np.full(101, 22.0), seed)
        errors.append(est[-1] - 22.0)
        sds.append(math.sqrt(var[-1]))
    errors = np.array(errors)
    assert abs(errors.mean()) < 3 * sds[0] / math.sqrt(len(errors))
    assert 0.6 < math.sqrt(np.mean(errors**2)) / sds[0] < 1.4


def noise_free_lag(speeds, sensor):
    """The filter's error on exact measurements of `speeds`: its lag (the filter is
    linear, so this is its mean error under noise)."""
    flt = SpeedFilter(speeds[0], sensor, TrackerParams())
    lag = [0.0]
    for v in speeds[1:]:
        flt.predict(DT)
        flt.update(v)
        lag.append(flt.mean[0] - v)
    return np.array(lag)


def test_tracker_follows_an_accelerating_idm_vehicle():
    speeds = idm_free_speeds()
    sensor = NOISY
    lag = noise_free_lag(speeds, sensor)
    assert np.all(np.abs(lag[40:]) < 0.3)  # within 0.3 m/s from 2 s on
    assert lag[20] < 0  # lags behind while it learns the acceleration
    for seed in range(10):
        est, var = track_speeds(sensor, speeds[:101], seed)
        assert abs(est[-1] - speeds[100]) < 4 * math.sqrt(var[-1])  # after 5 s
    exact = SensorParams(range_m=math.inf)
    est, _ = track_speeds(exact, speeds[:101], seed=0)
    np.testing.assert_allclose(est, speeds[:101], atol=1e-3)


@pytest.mark.parametrize("bias_std, final_std", [(1.3, 1.3), (1.3, 0.2), (0.0, 1.0)])
def test_filter_initialisation_is_the_diffuse_prior_posterior(bias_std, final_std):
    sensor = SensorParams(
        range_m=math.inf,
        speed_bias_std_mps=bias_std,
        speed_bias_final_std_mps=final_std,
        speed_noise_decay_s=1.5,
        speed_white_std_mps=0.7,
    )
    tp = TrackerParams(initial_accel_std_mps2=1.5)
    z0 = 21.0
    prior_cov = np.diag([1e10, 1.5**2, bias_std**2])  # at age 0 the bias std is sigma_0
    h = np.array([1.0, 0.0, 1.0])
    s = h @ prior_cov @ h + 0.7**2
    gain = prior_cov @ h / s
    mean = gain * z0
    cov = prior_cov - np.outer(gain, h @ prior_cov)
    flt = SpeedFilter(z0, sensor, tp)
    np.testing.assert_allclose(flt.mean, mean, atol=1e-6)
    np.testing.assert_allclose(flt.cov, cov, atol=1e-5)


BATCH_SENSORS = {
    "constant": SensorParams(range_m=math.inf, speed_bias_std_mps=1.0, speed_white_std_mps=0.8),
    "decaying": SensorParams(
        range_m=math.inf,
        speed_bias_std_mps=2.5,
        speed_bias_final_std_mps=0.5,
        speed_noise_decay_s=0.6,
        speed_bias_corr_s=1.0,
        speed_white_std_mps=0.5,
    ),
    "growing from 0": SensorParams(
        range_m=math.inf,
        speed_bias_final_std_mps=1.5,
        speed_noise_decay_s=0.4,
        speed_white_std_mps=0.8,
    ),
}


@pytest.mark.parametrize("name", list(BATCH_SENSORS))
def test_filter_matches_the_batch_gaussian_conditioning(name):
    """Kalman recursion == conditioning the joint Gaussian of the whole trajectory, the
    latter built from the sensor model directly (state [v, a, u], u the standardized AR(1)
    bias, z_k = v_k + sigma_b(age_k) u_k + w_k), not from the filter's F and Q."""
    sensor = BATCH_SENSORS[name]
    tp = TrackerParams(jerk_psd_m2ps5=0.3)
    rng = np.random.default_rng(0)
    n = 12
    dts = rng.uniform(0.03, 0.2, n)
    dts[5] = 1.0  # a coast (object hidden): one long step
    ages = np.concatenate([[0.0], np.cumsum(dts)])
    sig = np.array([sensor.speed_bias_std_at(a) for a in ages])
    z = 20.0 + rng.normal(0.0, 1.0, n + 1)
    flt = SpeedFilter(z[0], sensor, tp)
    # the filter's posterior after z_0 (checked above against the diffuse prior) in u-space
    p0 = flt.cov.copy()
    if sig[0] > 0:
        p0[2, :] /= sig[0]
        p0[:, 2] /= sig[0]
    else:  # b_0 = 0 exactly: u_0 is N(0, 1), independent of z_0
        p0[2, :] = p0[:, 2] = 0.0
        p0[2, 2] = 1.0
    m0 = np.array([flt.mean[0], flt.mean[1], 0.0])
    q, tau = tp.jerk_psd_m2ps5, sensor.speed_bias_corr_s
    blocks_f, blocks_q = [], []
    for dt in dts:
        phi = math.exp(-dt / tau)
        blocks_f.append(np.array([[1.0, dt, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, phi]]))
        blocks_q.append(
            np.array(
                [
                    [q * dt**3 / 3, q * dt**2 / 2, 0.0],
                    [q * dt**2 / 2, q * dt, 0.0],
                    [0.0, 0.0, 1.0 - phi**2],
                ]
            )
        )

    def product(first: int, last: int) -> np.ndarray:  # F_last .. F_first (I if empty)
        m = np.eye(3)
        for i in range(first, last + 1):
            m = blocks_f[i - 1] @ m
        return m

    # x_k = F_k..F_1 x_0 + sum_j F_k..F_{j+1} w_j, k, j = 1..n
    dim = 3 * (n + 1)
    a = np.zeros((3 * n, dim))  # rows: x_1..x_n; columns: x_0, w_1..w_n
    for k in range(1, n + 1):
        a[3 * (k - 1) : 3 * k, 0:3] = product(1, k)
        for j in range(1, k + 1):
            a[3 * (k - 1) : 3 * k, 3 * j : 3 * j + 3] = product(j + 1, k)
    cov_in = np.zeros((dim, dim))
    cov_in[:3, :3] = p0
    for j, qj in enumerate(blocks_q):
        cov_in[3 * (j + 1) : 3 * (j + 2), 3 * (j + 1) : 3 * (j + 2)] = qj
    mean_in = np.concatenate([m0, np.zeros(3 * n)])
    x_mean, x_cov = a @ mean_in, a @ cov_in @ a.T
    h = np.zeros((n, 3 * n))
    for k in range(n):
        h[k, 3 * k], h[k, 3 * k + 2] = 1.0, sig[k + 1]
    r = sensor.speed_white_std_mps**2
    s = h @ x_cov @ h.T + r * np.eye(n)
    gain = x_cov @ h.T @ np.linalg.inv(s)
    post_mean = x_mean + gain @ (z[1:] - h @ x_mean)
    post_cov = x_cov - gain @ h @ x_cov
    to_b = np.diag([1.0, 1.0, sig[-1]])  # b_n = sigma_b(age_n) u_n
    for dt, zk in zip(dts, z[1:]):
        flt.predict(dt)
        flt.update(zk)
    assert flt.age_s == pytest.approx(ages[-1], abs=1e-12)
    np.testing.assert_allclose(flt.mean, to_b @ post_mean[-3:], atol=1e-9)
    np.testing.assert_allclose(flt.cov, to_b @ post_cov[-3:, -3:] @ to_b, atol=1e-9)


def test_filter_steps_compose_exactly():
    """Predicting dt1 then dt2 == predicting dt1 + dt2 (the bias decay telescopes)."""
    tp = TrackerParams()
    one, two = SpeedFilter(20.0, DECAYING, tp), SpeedFilter(20.0, DECAYING, tp)
    one.predict(0.3)
    one.update(21.0)
    two.predict(0.3)
    two.update(21.0)
    one.predict(0.7)
    for _ in range(7):
        two.predict(0.1)
    np.testing.assert_allclose(one.mean, two.mean, atol=1e-12)
    np.testing.assert_allclose(one.cov, two.cov, atol=1e-12)


def test_tracker_variance_falls_with_the_decaying_noise():
    speeds = idm_free_speeds()[:101]
    _, var = track_speeds(DECAYING, speeds, seed=0)
    sd = np.sqrt(var)
    sigma_b = np.array([DECAYING.speed_bias_std_at(k * DT) for k in range(101)])
    assert var[0] == pytest.approx(2.5**2 + 0.5**2)
    assert np.all(np.diff(var) < 0)  # falls at every frame over the first 5 s
    assert sd[20] < 0.7 * sd[0] and sd[40] < 0.5 * sd[0] and sd[100] < 0.3 * sd[0]
    # the bias cannot be told from a speed change: sigma_N follows sigma_b(age) down
    assert np.all(np.abs(sd[10:] / sigma_b[10:] - 1.0) < 0.05)
    # without the decay (T = inf) the same bias keeps sigma_N near sigma_0
    _, flat = track_speeds(
        dataclasses.replace(DECAYING, speed_noise_decay_s=math.inf), speeds, seed=0
    )
    assert math.sqrt(flat[100]) > 2.0


def test_decaying_tracker_reports_an_honest_variance_on_an_idm_vehicle():
    """RMS error over 100 seeds == reported sigma_N, frame by frame; mean error == lag."""
    speeds = idm_free_speeds()[:101]
    errors, var = [], None
    for seed in range(100):
        est, var = track_speeds(DECAYING, speeds, seed)
        errors.append(est - speeds)
    errors = np.array(errors)
    ratio = np.sqrt(np.mean(errors**2, axis=0) / var)
    assert np.all((0.8 < ratio) & (ratio < 1.2)), ratio
    lag = noise_free_lag(speeds, DECAYING)
    for k in (10, 20, 40, 60, 100):  # 0.5, 1, 2, 3, 5 s
        assert abs(errors[:, k].mean() - lag[k]) < 3.5 * math.sqrt(var[k] / 100)
    assert np.all(np.abs(lag) < 0.3)


# --- Perception facade -----------------------------------------------------------------


def test_field_of_view_hides_an_object_until_visible_from():
    params = SensorParams(range_m=math.inf, visible_from_m=0.0)
    perception = Perception(params, perception_rng(0), {"mv"})
    first_seen = None
    for k in range(60):
        x = -50.0 + 20.0 * k * DT
        tracks = perception.observe(snapshot(k * DT, vehicle("mv", x, 20.0, 200.0)))
        if x < 0.0:
            assert tracks == () and not perception.detected("mv")
            assert perception.undetected_objects_of_interest() == ("mv",)
        elif first_seen is None:
            first_seen = k * DT
            assert tracks[0].first_seen_s == pytest.approx(first_seen)
            assert tracks[0].lane_from_m == 200.0
    assert first_seen == pytest.approx(2.5)
    assert perception.undetected_objects_of_interest() == ()


def test_detected_object_stays_tracked_and_coasts_when_hidden():
    params = SensorParams(range_m=math.inf, visible_from_m=10.0, speed_bias_std_mps=1.0)
    perception = Perception(params, perception_rng(0), {"mv"})
    (track,) = perception.observe(snapshot(0.0, vehicle("mv", 20.0, 0.0)))
    var_seen = track.speed_var_mps2
    (track,) = perception.observe(snapshot(1.0, vehicle("mv", 5.0, 0.0)))  # now hidden
    assert track.last_seen_s == 0.0 and track.age_s == 1.0
    assert track.speed_var_mps2 > var_seen
    assert perception.observe(snapshot(1.05)) == ()  # left the simulation: dropped


def test_tracker_coasts_with_the_track_age_of_the_decaying_noise():
    """Hidden for 1 s: the track's filter equals one fed the same measurements and
    predicted frame by frame (the bias std keeps decaying while the object is hidden)."""
    params = dataclasses.replace(DECAYING, visible_from_m=0.0)
    perception = Perception(params, perception_rng(2), {"mv"})
    flt = None
    for k in range(80):
        x = -50.0 if 20 <= k < 40 else 50.0 + k
        (track,) = perception.observe(snapshot(k * DT, vehicle("mv", x, 20.0)))
        if flt is None:
            flt = SpeedFilter(track.measured_speed_mps, params, TrackerParams())
        else:
            flt.predict(DT)
            if track.last_seen_s == pytest.approx(k * DT):
                flt.update(track.measured_speed_mps)
        assert track.age_s == pytest.approx(flt.age_s, abs=1e-12)
        assert track.speed_mps == pytest.approx(flt.mean[0], abs=1e-9)
        assert track.speed_var_mps2 == pytest.approx(flt.cov[0, 0], abs=1e-12)
        if k == 39:
            var_hidden = track.speed_var_mps2
    assert track.speed_var_mps2 < var_hidden


def test_other_vehicles_pass_through_exactly_on_request():
    params = SensorParams(range_m=10.0, speed_bias_std_mps=2.0, position_noise_m=1.0)
    perception = Perception(params, perception_rng(0), {"obj"}, exact_others=True)
    world = snapshot(0.0, vehicle("car", 300.0, 23.0), vehicle("obj", 400.0))
    (car,) = perception.observe(world)
    assert (car.id, car.position_m, car.speed_mps, car.speed_var_mps2) == ("car", 300.0, 23.0, 0.0)
    assert perception.detected("car") and not perception.detected("obj")
    assert perception.undetected_objects_of_interest() == ("obj",)


def test_object_behind_the_ev_is_detected_when_visible():
    perception = Perception(SensorParams(range_m=1.0), perception_rng(0), {"mv"})
    (track,) = perception.observe(snapshot(0.0, vehicle("mv", -3.0, 20.0), ego_m=0.0))
    assert track.id == "mv"


def test_perception_imports_without_libsumo_or_pandas():
    code = (
        "import sys; sys.modules['libsumo'] = None; sys.modules['pandas'] = None; "
        "import raqmdp.perception"
    )
    subprocess.run([sys.executable, "-c", code], check=True)


def test_every_vehicle_goes_through_the_sensor_model():
    """Beyond range a vehicle that is not declared is not seen either; once close it is
    measured with noise; and the declared object's draws do not change when it exists."""
    params = SensorParams(range_m=40.0, speed_bias_std_mps=2.0, position_noise_m=1.0)

    def run(with_car: bool):
        perception = Perception(params, perception_rng(3), {"obj"})
        seen, car_meas = [], []
        for k in range(200):
            t = 0.05 * k
            cars = (vehicle("car", 200.0, 0.0),) if with_car else ()
            tracks = perception.observe(snapshot(t, vehicle("obj", 150.0), *cars, ego_m=1.0 * k))
            seen.append(
                tuple((tr.id, tr.position_m, tr.speed_mps) for tr in tracks if tr.id == "obj")
            )
            car_meas.append(next((tr for tr in tracks if tr.id == "car"), None))
        return seen, car_meas

    alone, _ = run(False)
    together, car = run(True)
    assert alone == together  # the declared object's stream is its own
    assert car[0] is None  # 195 m ahead with R = 40 m: not detected
    first = next(i for i, c in enumerate(car) if c is not None)
    assert 200.0 - 5.0 - 1.0 * first < 70.0  # detected near the range, not at any distance
    assert any(abs(c.position_m - 200.0) > 1e-6 for c in car if c is not None)  # noisy
