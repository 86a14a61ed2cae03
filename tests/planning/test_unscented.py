"""Unscented transform (paper eq. 2), pruning and discrete realizations."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from raqmdp import Belief, EgoState, ObjectEstimate, SamplingConfig, belief_samples, sigma_points
from raqmdp.planning.unscented import matrix_sqrt


def _random_cov(seed, n):
    rng = np.random.default_rng(seed)
    a = rng.normal(size=(n, n))
    return a @ a.T + 1e-3 * np.eye(n), rng.normal(size=n) * 10


@settings(max_examples=60, deadline=None)
@given(seed=st.integers(0, 10_000), n=st.integers(1, 6), w0=st.floats(-2.0, 0.95))
def test_sigma_points_reproduce_mean_and_covariance(seed, n, w0):
    cov, mean = _random_cov(seed, n)
    points, weights = sigma_points(mean, cov, w0)
    assert points.shape == (2 * n + 1, n)
    assert weights.sum() == pytest.approx(1.0)
    np.testing.assert_allclose(weights @ points, mean, atol=1e-9)
    centred = points - mean
    np.testing.assert_allclose((weights[:, None] * centred).T @ centred, cov, atol=1e-8)


@settings(max_examples=30, deadline=None)
@given(seed=st.integers(0, 10_000), n=st.integers(1, 4))
def test_unscented_transform_of_linear_map_is_exact(seed, n):
    cov, mean = _random_cov(seed, n)
    rng = np.random.default_rng(seed + 1)
    a, b = rng.normal(size=(3, n)), rng.normal(size=3)
    points, weights = sigma_points(mean, cov, 0.5)
    y = points @ a.T + b
    y_mean = weights @ y
    np.testing.assert_allclose(y_mean, a @ mean + b, atol=1e-8)
    np.testing.assert_allclose(((y - y_mean).T * weights) @ (y - y_mean), a @ cov @ a.T, atol=1e-7)


def test_sigma_point_formula_by_hand():
    # n = 1, W0 = 0.5: x = mu, mu +/- sqrt(1 / 0.5 * sigma^2) = mu +/- sqrt(2) sigma.
    points, weights = sigma_points([20.0], [[4.0]], 0.5)
    np.testing.assert_allclose(
        points[:, 0], [20.0, 20.0 + 2 * math.sqrt(2), 20.0 - 2 * math.sqrt(2)]
    )
    np.testing.assert_allclose(weights, [0.5, 0.25, 0.25])


def test_matrix_sqrt_rejects_indefinite():
    with pytest.raises(ValueError, match="positive semi-definite"):
        matrix_sqrt(np.array([[1.0, 0.0], [0.0, -1.0]]))


def _ramp_belief(sigma):
    mv = ObjectEstimate("merger", 103.0, 20.0, 5.0, lane_from_m=200.0)
    return Belief(EgoState(100.0, 20.0), (mv,), np.diag([0.0, sigma**2]))


def test_experiment2_three_sigma_points():
    # W0 = 0.5 -> MV speed +0, +sqrt(2) sigma_N, -sqrt(2) sigma_N; 0.5, 0.25, 0.25.
    sigma = 1.7
    out = belief_samples(_ramp_belief(sigma), SamplingConfig(w0=0.5))
    assert out.n_dimensions == 2 and out.n_used == 1  # the exact position is pruned
    speeds = [s.objects[0, 1] for s in out.samples]
    np.testing.assert_allclose(
        speeds, [20.0, 20.0 + math.sqrt(2) * sigma, 20.0 - math.sqrt(2) * sigma]
    )
    np.testing.assert_allclose([s.weight for s in out.samples], [0.5, 0.25, 0.25])


def test_tiny_variance_is_pruned_to_the_mean():
    out = belief_samples(_ramp_belief(1e-4), SamplingConfig(w0=0.5, min_offset=0.1))
    assert len(out.samples) == 1 and out.samples[0].weight == 1.0 and out.n_used == 0


def test_infeasible_points_removed_and_weights_renormalised():
    # MV speed 1 m/s with sigma 2: the minus point has a negative speed -> removed.
    mv = ObjectEstimate("merger", 103.0, 1.0, 5.0, lane_from_m=200.0)
    belief = Belief(EgoState(100.0, 20.0), (mv,), np.diag([0.0, 4.0]))
    out = belief_samples(belief)
    assert out.n_infeasible == 1 and len(out.samples) == 2
    np.testing.assert_allclose([s.weight for s in out.samples], [0.5 / 0.75, 0.25 / 0.75])
    assert all(s.objects[0, 1] >= 0 for s in out.samples)


def test_experiment1_discrete_realizations():
    phantom = ObjectEstimate("phantom", 165.0, 0.0, 5.0, existence_prob=0.1)
    out = belief_samples(Belief(EgoState(100.0, 25.0), (phantom,)))
    assert [s.weight for s in out.samples] == pytest.approx([0.1, 0.9])
    assert out.samples[0].objects.shape == (1, 5) and out.samples[1].objects.shape == (0, 5)
    # Probability 0 or 1: a single realization (MCTS-P0 / MCTS-P1).
    for p, rows in ((0.0, 0), (1.0, 1)):
        b = Belief(
            EgoState(100.0, 25.0), (ObjectEstimate("phantom", 165.0, 0.0, 5.0, existence_prob=p),)
        )
        single = belief_samples(b)
        assert len(single.samples) == 1 and single.samples[0].objects.shape[0] == rows


@settings(max_examples=40, deadline=None)
@given(p=st.floats(0.0, 1.0), sigma=st.floats(0.0, 5.0), speed=st.floats(0.0, 40.0))
def test_crossed_weights_sum_to_one(p, sigma, speed):
    mv = ObjectEstimate("merger", 140.0, speed, 5.0, lane_from_m=200.0)
    phantom = ObjectEstimate("phantom", 300.0, 0.0, 5.0, existence_prob=p)
    cov = np.diag([0.0, sigma**2, 0.0, 0.0])
    out = belief_samples(Belief(EgoState(100.0, 20.0), (mv, phantom), cov))
    assert sum(s.weight for s in out.samples) == pytest.approx(1.0)
    n_real = 2 if 0.0 < p < 1.0 else 1
    assert len(out.samples) <= n_real * 3


def test_grouped_objects_are_one_categorical_variable():
    # Three alternatives of one phantom (1/30 each) and an independent object (0.5):
    # realizations are (one of three or none) x (present or not), weights multiplied.
    from raqmdp.planning.belief import Belief, EgoState, ObjectEstimate
    from raqmdp.planning.unscented import belief_samples

    alts = tuple(
        ObjectEstimate(f"p{i}", 60.0 + 13 * i, 0.0, existence_prob=0.1 / 3, group="phantom")
        for i in range(3)
    )
    other = ObjectEstimate("car", 30.0, 20.0, existence_prob=0.5)
    samples = belief_samples(Belief(EgoState(0.0, 20.0), alts + (other,))).samples
    assert len(samples) == 8
    weights = sorted(s.weight for s in samples)
    assert sum(weights) == pytest.approx(1.0)
    assert weights == pytest.approx(sorted([0.5 / 30] * 6 + [0.45, 0.45]))
    assert max(sum(1 for row in s.objects if row[1] == 0.0) for s in samples) == 1


def test_a_group_whose_probabilities_exceed_one_is_refused():
    from raqmdp.planning.belief import Belief, EgoState, ObjectEstimate

    alts = tuple(
        ObjectEstimate(f"p{i}", 60.0 + i, 0.0, existence_prob=0.6, group="g") for i in range(2)
    )
    with pytest.raises(ValueError, match="sum to"):
        Belief(EgoState(0.0, 20.0), alts)
