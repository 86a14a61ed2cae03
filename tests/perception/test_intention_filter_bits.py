"""The intention filter's shared covariance path and float means change no bit: p(yield)
frame by frame equals the two separate numpy filters it replaced (a copy of them here)."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest

from raqmdp.perception import SensorParams
from raqmdp.perception import intention_filter as module
from raqmdp.perception.intention_filter import IntentionEstimator, hypothesis_accels

MERGE_X = 300.0


class _ReferenceFilter:
    """One hypothesis' filter as it was: its own covariance, every product in numpy."""

    def __init__(self, z0_mps, sensor, model_var_rate):
        self.sensor, self.q = sensor, model_var_rate
        self.r = max(sensor.speed_white_std_mps**2, 1e-6)
        s0 = sensor.speed_bias_std_at(0.0)
        self.mean = np.array([z0_mps, 0.0])
        self.cov = np.array([[s0 * s0 + self.r, -s0 * s0], [-s0 * s0, s0 * s0]])
        self.age_s = 0.0

    def step(self, dt_s, accel_mps2, z_mps):
        phi = math.exp(-dt_s / self.sensor.speed_bias_corr_s)
        s_prev = self.sensor.speed_bias_std_at(self.age_s)
        s_next = self.sensor.speed_bias_std_at(self.age_s + dt_s)
        f_bb, q_bb = (
            (phi * s_next / s_prev, s_next * s_next * (1.0 - phi * phi))
            if s_prev > 0
            else (0.0, s_next * s_next)
        )
        f = np.array([[1.0, 0.0], [0.0, f_bb]])
        self.mean = f @ self.mean + np.array([accel_mps2 * dt_s, 0.0])
        self.cov = f @ self.cov @ f.T + np.diag([self.q * dt_s, q_bb])
        self.age_s += dt_s
        if z_mps is None:
            return 0.0
        innovation = z_mps - self.mean[0] - self.mean[1]
        s = self.cov[0, 0] + 2.0 * self.cov[0, 1] + self.cov[1, 1] + self.r
        gain = (self.cov @ np.array([1.0, 1.0])) / s
        self.mean = self.mean + gain * innovation
        i_kh = np.eye(2) - np.outer(gain, np.array([[1.0, 1.0]]))
        self.cov = i_kh @ self.cov @ i_kh.T + self.r * np.outer(gain, gain)
        return -0.5 * (math.log(2.0 * math.pi * s) + innovation * innovation / s)


def _reference_log_odds(estimator, frames):
    """IntentionEstimator.update as it was, over (time, track, ego x, ego v) frames."""
    m, out = estimator.model, []
    filters, last_s, log_odds = None, None, estimator._prior_log_odds
    for time_s, track, ego_x, ego_v in frames:
        fresh = abs(track.last_seen_s - time_s) < 1e-9
        if filters is None:
            rate = m.model_std_mps2**2 * m.correlation_s
            filters = tuple(
                _ReferenceFilter(track.measured_speed_mps, estimator.sensor, rate) for _ in "gy"
            )
            last_s = time_s
            out.append(log_odds)
            continue
        dt, last_s = time_s - last_s, time_s
        z = track.measured_speed_mps if fresh else None
        go, stay = filters
        a_go, _ = hypothesis_accels(m, track.position_m, float(go.mean[0]), MERGE_X, ego_x, ego_v)
        _, a_yield = hypothesis_accels(
            m, track.position_m, float(stay.mean[0]), MERGE_X, ego_x, ego_v
        )
        evidence = stay.step(dt, a_yield, z) - go.step(dt, a_go, z)
        relax = max(0.0, 1.0 - dt / m.forget_s)
        prior = estimator._prior_log_odds
        log_odds = prior + relax * (log_odds - prior) + evidence
        log_odds = min(max(log_odds, -m.clip_log_odds), m.clip_log_odds)
        out.append(log_odds)
    return out


def _frames(seed: int):
    """160 frames of a merger slowing toward the stop line, hidden now and then."""
    rng = np.random.default_rng(seed)
    frames, seen_s = [], 0.0
    for k in range(160):
        t = round(k * 0.05, 2)
        if rng.random() > 0.15 or k == 0:
            seen_s = t
        track = SimpleNamespace(
            position_m=150.0 + 18.0 * t - 0.4 * t * t,
            measured_speed_mps=18.0 - 0.8 * t + float(rng.normal(0.0, 1.0)),
            last_seen_s=seen_s,
        )
        frames.append((t, track, 140.0 + 20.0 * t, 20.0))
    return frames


@pytest.mark.parametrize("decays", [False, True])
def test_the_estimate_is_bit_for_bit_the_two_separate_filters(monkeypatch, decays):
    sensor = SensorParams(
        range_m=math.inf,
        speed_bias_std_mps=2.5,
        speed_white_std_mps=0.3,
        speed_bias_final_std_mps=0.5 if decays else 0.0,
        speed_noise_decay_s=2.0 if decays else math.inf,
    )
    monkeypatch.setattr(module, "_PATHS", {})
    for seed in (0, 1, 2):  # the later seeds find their covariance path made
        frames = _frames(seed)
        estimator = IntentionEstimator(MERGE_X, prior=0.4, sensor=sensor)
        got = []
        for time_s, track, ego_x, ego_v in frames:
            estimator.update(time_s, track, ego_x, ego_v)
            got.append(estimator.log_odds)
        want = _reference_log_odds(IntentionEstimator(MERGE_X, prior=0.4, sensor=sensor), frames)
        assert [float(x).hex() for x in got] == [float(x).hex() for x in want]
        assert len(set(got)) > 100  # the estimate moved every frame it saw the merger
    assert module._PATHS and all(not p[1].flags.writeable for p in module._PATHS.values())
