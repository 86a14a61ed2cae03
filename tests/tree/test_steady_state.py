"""The rollout's early end (raqmdp.tree.rollout.steady_k): its verdicts, and that a rollout
ended early sums what stepping on to the horizon sums."""

import numba
import numpy as np
import pytest

from raqmdp import PlannerConfig
from raqmdp.params import kernel_params
from raqmdp.tree import rollout as tree_model
from raqmdp.tree.jit import BIG
from raqmdp.tree.road import lane_rows
from raqmdp.tree.rollout import SETTLED, STEADY, UNSTEADY, steady_k

P = kernel_params(planner=PlannerConfig())
EGO_LEN = 5.0


def rows(*objects):
    """Object rows (position, speed) in the EV's lane, always in it, 5 m long."""
    out = np.array([[x, v, 5.0, -BIG, 0.0] for x, v in objects]).reshape(-1, 5)
    return lane_rows(out, 1)[0]


def verdict(objs, v=20.0, t_left=5.0):
    return steady_k(0.0, v, 0.0, t_left, objs, 0, len(objs), EGO_LEN, P)


def test_an_object_that_cannot_close_in_leaves_the_rollout_steady():
    assert verdict(rows()) == STEADY
    assert verdict(rows((-80.0, 19.0))) == STEADY  # behind and slower, beyond s*
    assert verdict(rows((80.0, 21.0))) == STEADY  # ahead and faster, IDM >= 0


def test_a_faster_follower_settles_only_if_it_stays_beyond_s_star_to_the_end():
    # s*(20.5, 20) is about 35 m; the gap of 55 m shrinks by 0.5 m/s
    assert verdict(rows((-60.0, 20.5)), t_left=5.0) == SETTLED
    assert verdict(rows((-60.0, 20.5)), t_left=60.0) == UNSTEADY


def test_a_slower_lead_settles_only_if_idm_toward_it_stays_above_zero():
    # s*(20, 19.5) is about 34 m, IDM toward the lead turns negative below 38 m of gap;
    # the gap of 115 m shrinks by 0.5 m/s
    assert verdict(rows((120.0, 19.5)), t_left=100.0) == SETTLED
    assert verdict(rows((120.0, 19.5)), t_left=156.0) == UNSTEADY  # IDM < 0 by then
    assert verdict(rows((120.0, 19.5)), t_left=200.0) == UNSTEADY  # inside s* by then
    assert verdict(rows((42.0, 19.5)), t_left=1.0) == UNSTEADY  # brakes now


def test_a_closing_object_needs_every_closeness_zero():
    # a follower at the EV's speed inside s*: its closeness repeats, but not to the bit
    holding = (-20.0, 20.0)
    assert verdict(rows(holding)) == STEADY
    assert verdict(rows(holding, (120.0, 19.5))) == UNSTEADY


@numba.njit
def plain_rollout(x, v, a_prev, d0, end, objs, lane_start, ego_len, p):
    """The rollout policy stepped to the horizon, without an early end; and how often
    steady_k would have ended it (STEADY, SETTLED)."""
    total = 0.0
    scale = 1.0
    verdicts = np.zeros(3, dtype=np.int64)
    for d in range(d0, end):
        a_before = a_prev
        x, v, a_prev, cost, crashed = tree_model.lane_step_k(
            x, v, a_prev, d * p.dt, p.rollout_lo, p.rollout_hi, objs, 0, len(objs), ego_len, p
        )
        total -= scale * cost
        scale *= p.discount
        if crashed:
            break
        if a_prev == 0.0 and a_before == 0.0 and d + 1 < end:
            t = (d + 1) * p.dt
            verdicts[steady_k(x, v, t, end * p.dt, objs, 0, len(objs), ego_len, p)] += 1
    return total, verdicts


@numba.njit
def rollout(x, v, a_prev, d0, end, objs, lane_start, ego_len, p):
    return tree_model.rollout_k(x, v, a_prev, 0, 0, 0, d0, end, objs, lane_start, ego_len, p)


SCENES = {
    # following_belief's lane: a lead 0.02 m/s slower, a follower 0.09 faster, one slower
    "following": ((46.3, 20.93), (-78.7, 21.04), (-132.4, 20.84)),
    "closing": ((45.0, 18.0), (-40.0, 24.0)),  # they reach s* within the horizon
    "merger_far": ((150.0, 0.0), (-30.0, 20.0)),
}


@pytest.mark.parametrize("scene", SCENES)
def test_a_rollout_ended_early_sums_what_stepping_on_sums(scene):
    objs = rows(*SCENES[scene])
    lane_start = np.array([0, len(objs)], dtype=np.int64)
    rng = np.random.default_rng(11)
    verdicts = np.zeros(3, dtype=np.int64)
    for _ in range(400):
        v = rng.uniform(15.0, 25.0)
        a_prev = rng.choice([0.0, -0.5, rng.uniform(-2.0, 1.0)])
        d0 = int(rng.integers(1, 15))
        end = int(rng.choice([15, 21]))
        x = rng.uniform(-5.0, 5.0)
        want, seen = plain_rollout(x, v, a_prev, d0, end, objs, lane_start, EGO_LEN, P)
        got = rollout(x, v, a_prev, d0, end, objs, lane_start, EGO_LEN, P)
        assert got == pytest.approx(want, rel=1e-12, abs=1e-12)
        verdicts += seen
    assert verdicts[SETTLED] > 20  # the early end happened, with objects closing in
