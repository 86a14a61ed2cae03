"""RA-QMDP's combination of the sample trees (paper eq. 1, 3, 4) and the Decision record."""

import numpy as np
import pytest

from raqmdp import Belief, EgoState, ObjectEstimate, PlannerConfig, RAQMDPPlanner
from raqmdp.planning.planner import combine, split_queries
from raqmdp.world import IN_LANE


def test_eq_3_4_1_by_hand():
    # Two samples, W = 0.9 / 0.1. Action 0 is safe everywhere (Q = -10 in both); action 1
    # is better on average but bad in the rare sample.
    # Q_hat(1) = 0.9 (-5) + 0.1 (-40) = -8.5
    # var(1) = 0.9 (3.5)^2 + 0.1 (31.5)^2 = 11.025 + 99.225 = 110.25
    # score(1) = -8.5 - 110.25 alpha beats -10 while alpha < 1.5 / 110.25 = 0.0136.
    q = np.array([[-10.0, -5.0], [-10.0, -40.0]])
    w = np.array([0.9, 0.1])
    mean, var, score, best = combine(q, w, 0.0)
    np.testing.assert_allclose(mean, [-10.0, -8.5])
    np.testing.assert_allclose(var, [0.0, 110.25])
    assert best == 1
    _, _, score, best = combine(q, w, 0.01)
    np.testing.assert_allclose(score, [-10.0, -8.5 - 1.1025])
    assert best == 1
    _, _, score, best = combine(q, w, 0.1)
    np.testing.assert_allclose(score, [-10.0, -8.5 - 11.025])
    assert best == 0  # the mean favours action 1, the variance action 0


def test_combine_skips_untried_actions_and_refuses_none():
    q = np.array([[np.nan, -3.0, -1.0]])
    assert combine(q, np.array([1.0]), 0.0)[3] == 2
    with pytest.raises(ValueError, match="finite"):
        combine(np.full((1, 3), np.nan), np.array([1.0]), 0.0)


def test_ties_go_to_the_lowest_index():
    assert combine(np.array([[-1.0, -1.0, -2.0]]), np.array([1.0]), 0.0)[3] == 0


def test_queries_split_evenly():
    assert split_queries(20_000, 3) == [6667, 6667, 6666]
    assert split_queries(20_000, 2) == [10_000, 10_000]


def phantom_belief(speed_mps=20.0, range_m=60.0):
    """Experiment 1: an undetected stationary object at R with probability 0.1."""
    ego = EgoState(100.0, speed_mps, 0.0)
    return Belief(ego, (ObjectEstimate("phantom", 100.0 + range_m + 5.0, 0.0, 5.0, IN_LANE, 0.1),))


def test_alpha_changes_the_planner_choice_as_eq_1_says():
    # EV at 20 m/s, possible object at 60 m: the same trees (alpha is not used in the
    # search), and eq. 1 recomputed by hand from the record picks each planner's action.
    b = phantom_belief()
    neutral = RAQMDPPlanner(PlannerConfig(alpha=0.0, queries=4000)).decide(b)
    averse = RAQMDPPlanner(PlannerConfig(alpha=0.01, queries=4000)).decide(b)
    np.testing.assert_array_equal(neutral.q_samples, averse.q_samples)
    for d, alpha in ((neutral, 0.0), (averse, 0.01)):
        w = d.weights
        mean = w @ d.q_samples
        var = w @ (d.q_samples - mean) ** 2
        np.testing.assert_allclose(d.q_mean, mean)
        np.testing.assert_allclose(d.q_var, var)
        assert d.action_index == int(np.argmax(mean - alpha * var))
    assert neutral.action_index != averse.action_index
    # The risk-averse choice brakes harder than the risk-neutral one.
    assert averse.action.accel_max_mps2 < neutral.action.accel_max_mps2


def test_decision_record_is_complete_and_reproducible():
    b = phantom_belief()
    config = PlannerConfig(queries=3001, seed=4)
    d = RAQMDPPlanner(config).decide(b)
    np.testing.assert_allclose(d.weights, [0.1, 0.9])
    assert sum(d.queries_per_sample) == 3001
    np.testing.assert_array_equal(d.visits.sum(axis=1), d.queries_per_sample)
    assert d.q_samples.shape == d.visits.shape == (2, 5)
    assert d.planning_ms > 0
    again = RAQMDPPlanner(config).decide(b)
    np.testing.assert_array_equal(d.q_samples, again.q_samples)
    np.testing.assert_array_equal(d.visits, again.visits)
    assert d.action_index == again.action_index


def test_cvar_by_hand_on_a_weighted_case():
    from raqmdp.planning.risk import cvar

    q = np.array([-10.0, -100.0, -40.0])
    w = np.array([0.5, 0.1, 0.4])
    # Sorted: -100 (0.1), -40 (0.4), -10 (0.5). beta = 0.3: 0.1 of -100 and 0.2 of -40.
    assert cvar(q, w, 0.3) == pytest.approx((0.1 * -100 + 0.2 * -40) / 0.3)
    assert cvar(q, w, 0.1) == pytest.approx(-100.0)
    assert cvar(q, w, 0.6) == pytest.approx((0.1 * -100 + 0.4 * -40 + 0.1 * -10) / 0.6)


def test_cvar_tends_to_the_mean_and_to_the_worst_sample():
    from raqmdp.planning.risk import cvar

    rng = np.random.default_rng(4)
    q = rng.normal(-50.0, 20.0, 7)
    w = rng.random(7)
    w /= w.sum()
    assert cvar(q, w, 1.0) == pytest.approx(float(w @ q))
    assert cvar(q, w, 1e-9) == pytest.approx(float(q.min()))
    assert cvar(q, w, 0.0) == float(q.min())
    values = [cvar(q, w, b) for b in np.linspace(0.01, 1.0, 50)]
    assert all(b >= a - 1e-12 for a, b in zip(values, values[1:]))  # rises with beta


def test_risk_measures_in_combine():
    # Two samples (weights 0.9, 0.1) x two actions: a safe one and a gamble.
    q = np.array([[-20.0, -10.0], [-30.0, -100.0]])
    w = np.array([0.9, 0.1])
    _, _, _, best = combine(q, w, 0.0)
    assert best == 1  # risk-neutral: mean -21 vs -19
    assert combine(q, w, 0.0, "cvar", beta=0.1)[3] == 0  # worst 10%: -30 vs -100
    assert combine(q, w, 0.0, "cvar", beta=1.0)[3] == 1  # CVaR_1 is the mean
    mean, var, score, best = combine(q, w, 0.0, "lcb", kappa=1.0)
    np.testing.assert_allclose(score, mean - np.sqrt(var))
    assert best == 0  # -21 - 3 = -24 against -19 - 27 = -46
    with pytest.raises(ValueError, match="risk"):
        combine(q, w, 0.0, "median")


def test_first_step_costs_of_a_change_into_an_empty_lane_use_the_roads_lanes():
    """The EV in lane 1 of 3, nobody in lane 2: LaneChange_L's first-step terms come from
    the road's 3 lanes (a count from the sample's own lanes had 2 and read past the lane
    index: garbage terms that changed from call to call)."""
    from raqmdp.actions import LANE_CHANGE_SEVEN
    from raqmdp.tree.costs import TERMS
    from raqmdp.tree.road import Road, lane_rows
    from raqmdp.tree.rollout import step_terms_k

    ego = EgoState(1000.0, 25.0, 0.0, lane=1)
    objects = (
        ObjectEstimate("a", 1040.0, 22.0, 5.0, lane=1),
        ObjectEstimate("b", 1010.0, 27.0, 5.0, lane=0),
    )
    planner = RAQMDPPlanner(PlannerConfig(queries=400, seed=0), LANE_CHANGE_SEVEN)
    decision = planner.decide(Belief(ego, objects, road=Road.straight(3)))
    assert decision.n_lanes == 3
    left = next(i for i, a in enumerate(planner.actions) if a.lane_offset == 1)
    assert np.isfinite(decision.q_samples[:, left]).all()
    costs = planner.first_step_costs(decision)
    assert costs.shape == (len(decision.samples), 7, len(TERMS))
    for i, sample in enumerate(decision.samples):
        objs, lane_start = lane_rows(sample.objects, 3)
        lo, hi, offset, kind = planner._acts[left]
        lane, target, remaining = sample.ego.lateral
        want = step_terms_k(
            float(sample.ego.position_m),
            float(sample.ego.speed_mps),
            float(sample.ego.accel_mps2),
            lane,
            target,
            remaining,
            0.0,
            lo,
            hi,
            int(kind),
            int(offset),
            objs,
            lane_start,
            float(planner.sampling.ego_length_m),
            planner._params,
        )
        np.testing.assert_array_equal(costs[i, left], want)
    np.testing.assert_array_equal(costs, planner.first_step_costs(decision))
