"""Experiment 2's mechanism at the planner (no SUMO): a faster merger closing in on the EV.

The paper: "RA-QMDP takes three sigma-points one of which considers that MV is going
faster than the value that RWM reports. It then makes a risk-averse decision which forces
the EV to slow down". On constructed beliefs (merge point 300 m; the merger on the ramp a
little behind the EV, its speed estimated at the EV's, std 2 m/s: sigma points 20,
22.83, 17.17 m/s with weights 0.5, 0.25, 0.25), only the fast sample puts the merger beside
the EV at the merge when the EV accelerates. RA-QMDP then takes a slower action, while a
planner of the mean alone (MCTS-Noisy's belief) accelerates. docs/results_notes.md (issue
20) has the closed-loop reading.
"""

import math

import numpy as np
import pytest

from raqmdp import Belief, EgoState, ObjectEstimate, PlannerConfig, RAQMDPPlanner

MERGE_M = 300.0
FASTEST = 4  # LaneKeep[1,2]
ACCELERATING = (3, 4)  # LaneKeep[0,1], [1,2]


def merge_belief(ev_x, mv_offset_m, mv_speed, sd):
    ego = EgoState(ev_x, 20.0, 0.0)
    mv = ObjectEstimate("merger", ev_x + mv_offset_m, mv_speed, 5.0, lane_from_m=MERGE_M)
    return Belief(ego, (mv,), np.diag([0.0, sd**2]))


def mean_only(belief):
    return Belief(belief.ego, belief.objects, np.zeros((2, 2)))


# (EV position, merger's front relative to the EV's [m], estimated merger speed [m/s])
CLOSING_IN = [(240.0, -5.0, 20.0), (240.0, -10.0, 20.0), (240.0, 0.0, 18.0)]


@pytest.mark.parametrize("ev_x, offset, mv_speed", CLOSING_IN)
def test_only_the_fast_sample_makes_accelerating_collide_and_ra_qmdp_slows(ev_x, offset, mv_speed):
    belief = merge_belief(ev_x, offset, mv_speed, 2.0)
    decision = RAQMDPPlanner(PlannerConfig(alpha=0.01)).decide(belief)
    speeds = [float(s.objects[0, 1]) for s in decision.samples]
    np.testing.assert_allclose(
        speeds, [mv_speed, mv_speed + 2.0 * math.sqrt(2.0), mv_speed - 2.0 * math.sqrt(2.0)]
    )
    np.testing.assert_allclose(decision.weights, [0.5, 0.25, 0.25])
    q = decision.q_samples
    # The premise: in the fast sample (index 1) accelerating ends in a crash (cost ~1000)
    # or deep inside the merger's safe distance (over 100), some slower action does not; in
    # the mean and slow samples accelerating is no worse than the slowest safe choice by
    # more than a few cost units.
    safe_fast = int(np.argmax(q[1]))
    assert safe_fast not in ACCELERATING
    assert q[1, FASTEST] < q[1, safe_fast] - 100.0
    for i in (0, 2):
        assert q[i, FASTEST] >= q[i, safe_fast] - 5.0
    # The conclusion: RA-QMDP slows down; the mean-only planner accelerates.
    assert decision.action_index not in ACCELERATING
    noisy = RAQMDPPlanner(PlannerConfig(alpha=0.0)).decide(mean_only(belief))
    assert noisy.action_index in ACCELERATING


def test_the_weighted_mean_does_it_not_the_variance_term():
    # At alpha = 0.01 on this cost scale the choice above is made by Q_hat (eq. 3) alone:
    # the fast sample's crash enters the mean with weight 0.25 (about -250), while
    # alpha var_hat is of the same order only because the same crash makes the variance.
    belief = merge_belief(*CLOSING_IN[0], 2.0)
    neutral = RAQMDPPlanner(PlannerConfig(alpha=0.0)).decide(belief)
    assert neutral.action_index not in ACCELERATING


def test_in_the_scenario_start_geometry_no_sample_asks_for_braking():
    # highway-ramp as shipped: EV front at 192 m, merger's front 3 m ahead, both 20 m/s,
    # first reported std 2.5 m/s. The fast sample's merger pulls ahead (its Q varies by
    # less than 3 cost units over the five intervals) and the slow one lets the EV pass
    # (accelerating is its best): nothing in the belief makes braking pay, so RA-QMDP is
    # not slower than the mean-only planner here.
    belief = merge_belief(192.0, 3.0, 20.0, 2.5)
    decision = RAQMDPPlanner(PlannerConfig(alpha=0.01)).decide(belief)
    q = decision.q_samples
    assert np.ptp(q[1]) < 3.0
    assert int(np.argmax(q[2])) in ACCELERATING
    noisy = RAQMDPPlanner(PlannerConfig(alpha=0.0)).decide(mean_only(belief))
    assert decision.action_index >= noisy.action_index


# Decision 5 of `raqmdp run highway-ramp --planner ra-qmdp --seed 1024 --trace T.csv`
# (python -m runners.checks.sample_table T.csv --decisions 5-5): in the slow sample every
# action crashes; LaneKeep[-1,0] is worse than [-8,-2] in all three samples, yet its
# variance is smaller (the other samples' Q lie nearer the crash), so eq. 1 at
# alpha = 0.01 picks it.
TRACE_1024_5 = np.array(
    [
        [-21.63, -29.02, -47.38, -1007.46, -1007.35],  # sigma0, MV 21.75 m/s, W 0.5
        [-10.38, -12.92, -16.99, -23.16, -25.74],  # sigma1, 23.27 m/s, W 0.25
        [-1005.88, -1005.48, -1006.28, -1015.44, -1007.01],  # sigma2, 20.22 m/s, W 0.25
    ]
)


def test_mean_variance_can_pick_an_action_worse_in_every_sample():
    from raqmdp.planning.planner import combine, dominated_actions

    w = np.array([0.5, 0.25, 0.25])
    # By hand for actions 0 and 2: Q_hat = 0.5 (-21.63) + 0.25 (-10.38) + 0.25 (-1005.88)
    # = -264.88 and -279.5075; var = sum W (Q - Q_hat)^2 = 183,048.09 and 176,220.01;
    # score = -2095.36 and -2041.71: action 2 wins by 53.7 although it is worse in each
    # sample (by 25.75, 6.61 and 0.40).
    q_mean, q_var, score, best = combine(TRACE_1024_5, w, 0.01)
    np.testing.assert_allclose(q_mean[[0, 2]], [-264.88, -279.5075], rtol=1e-12)
    np.testing.assert_allclose(q_var[[0, 2]], [183048.09375, 176220.01426875], rtol=1e-12)
    assert best == 2
    assert dominated_actions(TRACE_1024_5).tolist() == [False, False, True, True, True]
    # Excluded, the choice is among [-8,-2] and [-2,-1] (better than [-8,-2] in the slow
    # sample by 0.40): the variance still picks [-2,-1] (score -2077.01 vs -2095.36).
    assert combine(TRACE_1024_5, w, 0.01, dominated="excluded")[3] == 1
    # Exp. 1's belief at 19.7 m/s (object 0.1, clear 0.9): only [-2,-1] is dominated (by
    # [-1,0]); alpha = 0.1 picks [-8,-2] either way.
    q = np.array([[-82.4, -93.1, -86.9, -88.5, -99.2], [-5.7, -4.5, -3.6, -3.1, -3.0]])
    w2 = np.array([0.1, 0.9])
    assert dominated_actions(q).tolist() == [False, True, False, False, False]
    assert combine(q, w2, 0.1, dominated="excluded")[3] == combine(q, w2, 0.1)[3] == 0
