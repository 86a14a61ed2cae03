"""The per-step cost of the tree, one kernel per term (formulas: `raqmdp.params.CostWeights`).

`step_k` (raqmdp.tree.rollout) adds the terms in the order of `TERMS`; `step_terms_k` there
evaluates each term of one step on its own, for traces and tests. A new term is a kernel
here, one line in `step_k` and one in `step_terms_k`, and its name in TERMS.
"""

from __future__ import annotations

from .jit import BIG, kernel
from .models import safe_distance_k
from .road import LANE_FROM, LENGTH, POS, SPEED

TERMS = ("speed", "hard_brake", "jerk", "closeness", "crash", "lane_change")


@kernel(inline="always")
def speed_cost_k(v1, p):
    dv = (p.v_des - v1) / p.v_des
    return p.w_speed * dv * dv


@kernel(inline="always")
def brake_cost_k(ae, p):
    brake = max(-ae - p.brake_thr, 0.0)
    return p.w_brake * brake * brake


@kernel(inline="always")
def jerk_cost_k(ae, a_prev, p):
    jerk = (ae - a_prev) / p.dt
    return p.w_jerk * jerk * jerk


@kernel(inline="always")
def lane_change_cost_k(started, p):
    return p.w_lane_change if started else 0.0


@kernel(inline="always")
def object_costs_k(cost, x, x1, v1, t0, t1, objs, j0, j1, ego_len, p):
    """cost plus the closeness and crash terms of objects j0:j1 over a step t0 -> t1.

    Returns (cost, closeness part, crash part, crashed). A crash is an overlap at t1 or a
    vehicle jumped over within the step (swept interval); a crashed object adds the crash
    cost instead of its closeness. Added object by object, in row order. (The loop body
    stays written out here: moving it into a per-object kernel with early returns made
    the tree's search 2-3 times slower, measured; the two parts cost nothing in step_k,
    which drops them.)
    """
    close_sum = 0.0
    crash_sum = 0.0
    crashed = False
    for j in range(j0, j1):
        lane_from = objs[j, LANE_FROM]
        if lane_from >= BIG:
            continue
        vj = objs[j, SPEED]
        xj1 = objs[j, POS] + vj * t1
        if xj1 < lane_from:
            continue  # not (yet) in its lane
        lj = objs[j, LENGTH]
        d1 = xj1 - x1
        hit = -ego_len < d1 < lj
        if not hit:
            xj0 = objs[j, POS] + vj * t0
            if xj0 >= lane_from:
                d0 = xj0 - x
                hit = (d0 >= lj and d1 <= -ego_len) or (d0 <= -ego_len and d1 >= lj)
        if hit:
            crashed = True
            c = p.w_crash + p.w_crash_dv * abs(v1 - vj)
            cost += c
            crash_sum += c
            continue
        ahead = d1 > 0.0  # the follower's s* toward the leader; selects, not branches
        g = (d1 - lj) if ahead else (-d1 - ego_len)
        s_star = safe_distance_k(v1 if ahead else vj, vj if ahead else v1, p)
        if g < s_star:  # beyond s*, close = 0 adds 0.0: the same sum, without the division
            close = max(1.0 - g / s_star, 0.0)
            c = p.w_close * close * close
            cost += c
            close_sum += c
    return cost, close_sum, crash_sum, crashed
