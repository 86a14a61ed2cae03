"""Physical properties of the tree model (issue 10, item 0), through the real planner.

A stationary object certain R ahead (MCTS-P1's belief), EV speeds at which no comfortable
stop is possible any more (stopping stop_gap behind needs more than b_safe): then

- the cost-to-go (minus the best root Q) is non-decreasing in the EV's speed, and
- braking harder at the root is never worse than accelerating: for every braking interval
  (upper bound <= 0) and every accelerating one (lower bound >= 0), Q(brake) >= Q(accel).

"Within the search's noise": at epsilon = 1 the root split is deterministic, so what is
left is the finite budget; we allow TOL_ABS + TOL_REL * |Q| (2 + 1%), about the change of
a root Q from 20K to 40K queries in these cases.
"""

import math

import numpy as np
import pytest

from raqmdp import LANE_KEEP_FIVE, Belief, EgoState, ObjectEstimate, PlannerConfig, RAQMDPPlanner
from raqmdp.params import IDMParams, StopParams
from raqmdp.planning.profiles import cost_profile

TOL_ABS, TOL_REL = 2.0, 0.01
BRAKING = [i for i, a in enumerate(LANE_KEEP_FIVE.actions) if a.accel_max_mps2 <= 0.0]
ACCELERATING = [i for i, a in enumerate(LANE_KEEP_FIVE.actions) if a.accel_min_mps2 >= 0.0]


def no_comfortable_stop_speed(r_m: float) -> float:
    stop, idm = StopParams(), IDMParams()
    return math.sqrt(2.0 * idm.b_safe_mps2 * (r_m - stop.gap_m))


def root_q(v: float, r_m: float, profile: str, backup: str) -> np.ndarray:
    p = cost_profile(profile)
    planner = RAQMDPPlanner(
        PlannerConfig(alpha=0.0, epsilon=1.0, backup=backup, uct_c=p.uct_c, seed=1), cost=p.weights
    )
    belief = Belief(EgoState(0.0, v), (ObjectEstimate("object", r_m + 5.0, 0.0),))
    return planner.decide(belief).q_mean


CASES = [
    (60.0, "calibrated", "max"),
    (60.0, "calibrated", "mean"),
    (40.0, "calibrated", "max"),
    (60.0, "testbed-v1", "max"),
    (60.0, "testbed-v1", "mean"),
    (40.0, "testbed-v1", "max"),
    (60.0, "plain", "max"),
]


@pytest.mark.parametrize("r_m, profile, backup", CASES)
def test_cost_to_go_and_root_order_when_no_comfortable_stop_is_possible(r_m, profile, backup):
    v_low = math.ceil(no_comfortable_stop_speed(r_m))
    speeds = [float(v) for v in range(v_low, 31, 2)]
    assert len(speeds) >= 4
    previous = None
    for v in speeds:
        q = root_q(v, r_m, profile, backup)
        cost_to_go = -np.max(q)
        tol = TOL_ABS + TOL_REL * cost_to_go
        if previous is not None:
            assert cost_to_go >= previous - tol, (v, cost_to_go, previous)
        previous = cost_to_go
        for b in BRAKING:
            for a in ACCELERATING:
                assert q[b] >= q[a] - (TOL_ABS + TOL_REL * abs(q[a])), (v, b, a, q)


def test_mcts_p1_settles_at_one_speed_against_the_receding_phantom():
    # MCTS-P1's belief never changes (an object R ahead): its closed loop settles at one
    # speed, below v_desired and RSS-safe toward an object R ahead (runners.checks.phantom_loop).
    from raqmdp.tree.models import safe_distance
    from runners.checks.phantom_loop import settle

    tail = settle(60.0, 15, "calibrated")[-20:]
    assert max(tail) - min(tail) < 0.3
    assert safe_distance(tail[-1], 0.0) <= 60.0 < safe_distance(29.17, 0.0)
