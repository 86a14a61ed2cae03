"""Spending the queries (raqmdp/planning/allocation.py): racing at the root, the adaptive split."""

import numpy as np
import pytest

from raqmdp import Belief, EgoState, ObjectEstimate, PlannerConfig, RAQMDPPlanner
from raqmdp.planning.allocation import candidates, forced_roots, split_round


def _slow_forced(visits, keep, n):
    counts = visits.astype(np.int64).copy()
    counts[~keep] = np.iinfo(np.int64).max
    out = []
    for _ in range(n):
        a = int(np.argmin(counts))
        out.append(a)
        counts[a] += 1
    return np.array(out)


def test_forced_roots_is_the_least_visited_rule():
    rng = np.random.default_rng(1)
    for _ in range(100):
        visits, keep = rng.integers(0, 30, 5), rng.random(5) < 0.6
        if keep.any():
            n = int(rng.integers(1, 80))
            assert np.array_equal(forced_roots(visits, keep, n), _slow_forced(visits, keep, n))


def test_candidates_drop_what_is_surely_worse():
    score = np.array([-10.0, -11.0, -100.0, np.nan])
    visits = np.full((2, 4), 400)
    keep = candidates(score, visits, c=10.0)  # width 0.5: only the close second survives
    assert keep.tolist() == [True, False, False, True]  # untried stays a candidate
    assert candidates(score, np.zeros((2, 4)), c=10.0)[:2].all()  # few visits: both


def test_racing_spends_the_queries_on_the_actions_whose_score_is_uncertain():
    # EV at 20 m/s, a stationary object maybe 60 m ahead (experiment 1's belief): the
    # accelerating intervals are clearly worse; racing visits them far less than
    # epsilon = 1, which splits the root evenly, and it finds the same action.
    belief = Belief(EgoState(0.0, 20.0), (ObjectEstimate("o", 65.0, 0.0, existence_prob=0.1),))
    even = RAQMDPPlanner(PlannerConfig(queries=10_000, seed=2)).decide(belief)
    race = RAQMDPPlanner(PlannerConfig(queries=10_000, seed=2, root_rule="racing")).decide(belief)
    worst = int(np.argmin(even.score))
    assert race.visits.sum(axis=0)[worst] < 0.5 * even.visits.sum(axis=0)[worst]
    best = int(np.argmax(race.visits.sum(axis=0)))
    assert race.visits.sum(axis=0)[best] > 1.5 * even.visits.sum(axis=0)[best]
    assert race.visits.sum() == even.visits.sum() == 10_000


def test_adaptive_split_keeps_the_weights_and_tends_to_the_even_split():
    # Depth 3: 155 nodes per tree, so 20K queries fill every tree whatever the split, and
    # eq. 3-4 must then be the even split's exactly; the weights never change.
    belief = Belief(
        EgoState(0.0, 20.0),
        (ObjectEstimate("o", 45.0, 0.0, existence_prob=0.3), ObjectEstimate("c", 30.0, 18.0)),
        covariance=np.diag([0.0, 0.0, 0.0, 4.0]),
    )
    config = PlannerConfig(queries=20_000, depth=3, seed=5)
    even = RAQMDPPlanner(config).decide(belief)
    for fields in ({"split": "adaptive"}, {"split": "adaptive", "root_rule": "racing"}):
        adaptive = RAQMDPPlanner(PlannerConfig(**{**config.__dict__, **fields})).decide(belief)
        np.testing.assert_array_equal(adaptive.weights, even.weights)
        np.testing.assert_allclose(adaptive.q_mean, even.q_mean, rtol=1e-12)
        np.testing.assert_allclose(adaptive.q_var, even.q_var, rtol=1e-9, atol=1e-9)
        assert sum(adaptive.queries_per_sample) == 20_000


def test_split_round_follows_the_disagreement():
    weights = np.array([0.5, 0.25, 0.25])
    q = np.array([[-10.0, -10.0], [-10.0, -50.0], [-10.0, -10.5]])
    out = split_round(1000, weights, q, np.array([True, True]))
    assert sum(out) == 1000 and min(out) >= 1 and out[1] == max(out)
    assert split_round(2, weights, q, np.array([True, True])) == [1, 1, 1]


def test_rules_are_validated():
    with pytest.raises(ValueError, match="root_rule"):
        PlannerConfig(root_rule="ucb-v")
    with pytest.raises(ValueError, match="rounds"):
        PlannerConfig(rounds=0)
