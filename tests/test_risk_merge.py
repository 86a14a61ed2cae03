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
    return Belief(ego, (mv,), np.diag([0.0, sd ** 2]))


def mean_only(belief):
    return Belief(belief.ego, belief.objects, np.zeros((2, 2)))


# (EV position, merger's front relative to the EV's [m], estimated merger speed [m/s])
CLOSING_IN = [(240.0, -5.0, 20.0), (240.0, -10.0, 20.0), (240.0, 0.0, 18.0)]


@pytest.mark.parametrize("ev_x, offset, mv_speed", CLOSING_IN)
def test_only_the_fast_sample_makes_accelerating_collide_and_ra_qmdp_slows(ev_x, offset,
                                                                          mv_speed):
    belief = merge_belief(ev_x, offset, mv_speed, 2.0)
    decision = RAQMDPPlanner(PlannerConfig(alpha=0.01)).decide(belief)
    speeds = [float(s.objects[0, 1]) for s in decision.samples]
    np.testing.assert_allclose(speeds, [mv_speed, mv_speed + 2.0 * math.sqrt(2.0),
                                        mv_speed - 2.0 * math.sqrt(2.0)])
    np.testing.assert_allclose(decision.weights, [0.5, 0.25, 0.25])
    q = decision.q_samples
    # The premise: in the fast sample (index 1) accelerating ends in a crash (cost ~1000)
    # or deep inside the merger's safe distance (over 100), some slower action does not; in the mean and slow samples accelerating is no worse
    # than the slowest safe choice by more than a few cost units.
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
