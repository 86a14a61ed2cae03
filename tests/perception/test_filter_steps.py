"""The tracker's means in floats (raqmdp.perception.filter_steps.predicted_mean) against
numpy's products of the same F, one filter's (F @ x) and a stack's (np.matmul): where
numpy's kernels fused a multiply and an add, the floats would differ in the last bit and
the tracks with them; this test says so rather than the rows."""

from __future__ import annotations

import numpy as np
import pytest

from raqmdp.perception import SensorParams, SpeedFilter, TrackerParams
from raqmdp.perception.filter_steps import predicted_mean


@pytest.mark.parametrize("stack", [1, 8, 30])
def test_predicted_mean_is_numpys_product_bit_for_bit(stack):
    rng = np.random.default_rng(stack)
    sensor = SensorParams(
        range_m=60.0,
        speed_bias_std_mps=2.5,
        speed_white_std_mps=0.3,
        speed_bias_final_std_mps=0.5,
        speed_noise_decay_s=2.0,
    )
    flt = SpeedFilter(20.0, sensor, TrackerParams())
    checked = 0
    for _ in range(4000 // stack):
        dt = float(rng.choice([0.05, 0.05000000000000071, 0.1, rng.uniform(0.0, 1.0)]))
        flt.age_s = float(rng.uniform(0.0, 10.0))
        fq = flt._fq(dt)
        means = np.stack(
            [
                rng.normal(20.0, 8.0, stack),
                rng.normal(0.0, 2.0, stack),
                rng.normal(0.0, 1.0, stack),
            ],
            axis=1,
        )
        if stack == 1:
            numpy_means = [fq[0] @ means[0]]
        else:
            f = np.broadcast_to(fq[0], (stack, 3, 3))
            numpy_means = list(np.matmul(f, means[:, :, None])[:, :, 0])
        for x, want in zip(means, numpy_means):
            assert predicted_mean(tuple(x.tolist()), fq) == tuple(want.tolist())
            checked += 1
    assert checked >= 3990
    assert fq[0][0, 1] == dt and 0.0 < fq[0][2, 2] < 1.0  # F's dt and bias decay in play


def test_the_filter_keeps_floats_and_an_interned_read_only_covariance():
    sensor = SensorParams(range_m=60.0, speed_bias_std_mps=2.5, speed_white_std_mps=0.3)
    one, two = (SpeedFilter(20.0, sensor, TrackerParams()) for _ in range(2))
    for flt in (one, two):
        flt.predict(0.05)
        flt.update(20.5)
    assert one.cov is two.cov and not one.cov.flags.writeable  # one state, shared
    assert one._state.var_v == float(one.cov[0, 0])  # what a track reports as sigma_N^2
    mean = one.mean
    mean[0] = 0.0  # a copy: the filter's own mean is untouched
    assert one.mean[0] != 0.0
    one.mean = np.array([1.0, 2.0, 3.0])
    assert one._m == (1.0, 2.0, 3.0) and all(type(v) is float for v in one._m)
