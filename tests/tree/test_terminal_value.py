"""The terminal value at the horizon (`PlannerConfig.terminal_steps`): the rollout policy
continued past depth, checked against hand-computed sums."""

import numpy as np
import pytest

from raqmdp import Belief, EgoState, ObjectEstimate, PlannerConfig, RAQMDPPlanner
from raqmdp.params import kernel_params
from raqmdp.tree.mcts import search
from raqmdp.world import IN_LANE

V_DES = 29.17
ONE_ACTION = np.array([[-1.0, 0.0]])  # at 20 m/s on a free road: a = 0 (IDM's +1.56 clipped)


def speed_cost(v, w=5.0):
    return w * ((V_DES - v) / V_DES) ** 2


@pytest.mark.parametrize("depth, extra", [(3, 0), (3, 4), (1, 10), (15, 15)])
def test_a_chain_at_constant_speed_costs_depth_plus_terminal_steps(depth, extra):
    # One action and a free road: the tree is a chain, every step (tree or rollout,
    # before or past the horizon) holds 20 m/s with a = 0, so the root Q is exactly
    # -(depth + terminal_steps) x 5 ((29.17 - 20) / 29.17)^2 (= 0.4941 per step).
    p = kernel_params(planner=PlannerConfig(terminal_steps=extra))
    q, n, _ = search(
        0.0, 20.0, 0.0, np.zeros((0, 4)), 5.0, ONE_ACTION, depth, 200, np.zeros(200), p
    )
    assert q[0] == pytest.approx(-(depth + extra) * speed_cost(20.0), rel=1e-12)
    assert n[0] == 200


def test_the_horizon_value_is_kept_when_a_query_reaches_depth_again():
    # Depth 2, two actions, many queries: every path is re-walked to depth several
    # times; a path's Q must keep its terminal value (r + V(s'), not r + 0).
    acts = np.array([[-1.0, 0.0], [-1.0, 0.0]])
    p = kernel_params(planner=PlannerConfig(terminal_steps=6))
    q, n, _ = search(0.0, 20.0, 0.0, np.zeros((0, 4)), 5.0, acts, 2, 50, np.ones(50), p)
    np.testing.assert_allclose(q, -8 * speed_cost(20.0), rtol=1e-12)
    assert n.sum() == 50


def test_an_object_beyond_the_horizon_is_seen_only_with_a_terminal_value():
    # A stationary object 380 m ahead of an EV at 20 m/s: 7.5 s cover at most 190 m, so
    # the plain horizon never comes within its safe distance (117 m at v_des) and every
    # action's Q is the free road's; with 15 more steps the rollout must stop for it, which
    # costs braking and closeness, and slowing now then pays.
    ego = EgoState(0.0, 20.0, 0.0)
    belief = Belief(ego, (ObjectEstimate("object", 385.0, 0.0, 5.0, IN_LANE),))
    plain = RAQMDPPlanner(PlannerConfig(alpha=0.0)).decide(belief)
    far = RAQMDPPlanner(PlannerConfig(alpha=0.0, terminal_steps=15)).decide(belief)
    free = RAQMDPPlanner(PlannerConfig(alpha=0.0)).decide(Belief(ego, ()))
    assert np.all(np.abs(plain.q_mean - free.q_mean) < 0.5)
    assert np.all(far.q_mean < plain.q_mean - 5.0)
    assert far.action_index < plain.action_index


def test_terminal_steps_is_checked():
    with pytest.raises(ValueError, match="terminal_steps"):
        PlannerConfig(terminal_steps=-1)
    with pytest.raises(ValueError, match="terminal_steps"):
        PlannerConfig(terminal_steps=1.5)
