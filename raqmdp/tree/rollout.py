"""One step of the tree's model, the steady-state test and the rollout (numba kernels).

The model is deterministic given a sample: the EV follows its own exact kinematics and its
lateral state (`raqmdp.tree.road`), the other vehicles drive at constant velocity in their lane
(paper section 4). An action [lo, hi] acts as `lane_keep_accel_k` toward the lead of the
lanes the EV occupies (IDM/RSS with the comfortable stop, clipped to the interval: the
motion planner's model); the rollout policy is the same clipped to [rollout_lo,
rollout_hi] = [-8, 0], and changes no lane (a change already running goes on). Costs:
`raqmdp.tree.costs`.
"""

from __future__ import annotations

import numpy as np

from .costs import brake_cost_k, jerk_cost_k, lane_change_cost_k, object_costs_k, speed_cost_k
from .jit import BIG, kernel
from .models import advance_k, lane_keep_accel_k, reference_accel_k, safe_distance_k
from .road import (
    KIND_LANE_KEEP,
    KIND_YIELD,
    LANE_FROM,
    LENGTH,
    POS,
    SPEED,
    lateral_end_k,
    lateral_k,
    lead_k,
    phase_k,
    span_k,
)


@kernel(inline="always")
def move_k(x, v, lane, target, remaining, t0, lo, hi, kind, offset, objs, lane_start, p):
    """The kinematic part of a step: (x1, v1, a_eff, lane, target, remaining, started,
    j0, j1) with the lateral state of the step (before `lateral_end_k`) and the rows of
    the lanes it occupies (`raqmdp.tree.road.phase_k`: whose lead it follows, where it can
    touch another vehicle)."""
    lane, target, remaining, started = lateral_k(kind, offset, lane, target, remaining, p.lc_steps)
    follows, clears = phase_k(remaining, p.lc_steps)
    j0, j1 = span_k(target if follows else lane, target, lane_start)
    gap, v_lead = lead_k(x, t0, objs, j0, j1, kind == KIND_YIELD)
    a = lane_keep_accel_k(v, gap, v_lead, lo, hi, p)
    x1, v1, ae = advance_k(x, v, a, p.dt)
    j0, j1 = span_k(target if clears else lane, target, lane_start)
    return x1, v1, ae, lane, target, remaining, started, j0, j1


@kernel(inline="always")
def step_k(
    x, v, a_prev, lane, target, remaining, t0, lo, hi, kind, offset, objs, lane_start, ego_len, p
):
    """One planner step of dt under action (kind, offset, [lo, hi]).

    Returns (x1, v1, a_eff, lane1, target1, remaining1, cost, crashed). The cost is the
    weighted sum of `raqmdp.tree.costs`, evaluated at the end of the step over the objects of
    every lane the EV occupies during it; crashes are detected on the swept interval (a
    vehicle jumped over within one step is a crash too).
    """
    x1, v1, ae, lane, target, remaining, started, j0, j1 = move_k(
        x, v, lane, target, remaining, t0, lo, hi, kind, offset, objs, lane_start, p
    )
    cost = speed_cost_k(v1, p)
    cost += brake_cost_k(ae, p)
    cost += jerk_cost_k(ae, a_prev, p)
    cost, _, _, crashed = object_costs_k(cost, x, x1, v1, t0, t0 + p.dt, objs, j0, j1, ego_len, p)
    if started:
        cost += lane_change_cost_k(started, p)
    lane, target, remaining = lateral_end_k(lane, target, remaining)
    return x1, v1, ae, lane, target, remaining, cost, crashed


@kernel
def step_terms_k(
    x, v, a_prev, lane, target, remaining, t0, lo, hi, kind, offset, objs, lane_start, ego_len, p
):
    """The cost terms of `step_k`'s step, each on its own, in the order of
    `raqmdp.tree.costs.TERMS` (float64 [6]); their sum is step_k's cost up to rounding."""
    x1, v1, ae, lane, target, remaining, started, j0, j1 = move_k(
        x, v, lane, target, remaining, t0, lo, hi, kind, offset, objs, lane_start, p
    )
    out = np.empty(6)
    out[0] = speed_cost_k(v1, p)
    out[1] = brake_cost_k(ae, p)
    out[2] = jerk_cost_k(ae, a_prev, p)
    _, close, crash, _ = object_costs_k(0.0, x, x1, v1, t0, t0 + p.dt, objs, j0, j1, ego_len, p)
    out[3] = close
    out[4] = crash
    out[5] = lane_change_cost_k(started, p)
    return out


@kernel(inline="always")
def lane_step_k(x, v, a_prev, t0, lo, hi, objs, j0, j1, ego_len, p):
    """`step_k` of LaneKeep [lo, hi] in one lane (rows j0:j1), no change under way:
    (x1, v1, a_eff, cost, crashed). The same arithmetic, for the rollout's hot loop."""
    gap, v_lead = lead_k(x, t0, objs, j0, j1, False)
    a = lane_keep_accel_k(v, gap, v_lead, lo, hi, p)
    x1, v1, ae = advance_k(x, v, a, p.dt)  # as move_k, without a lateral state
    cost = speed_cost_k(v1, p)
    cost += brake_cost_k(ae, p)
    cost += jerk_cost_k(ae, a_prev, p)
    cost, _, _, crashed = object_costs_k(cost, x, x1, v1, t0, t0 + p.dt, objs, j0, j1, ego_len, p)
    return x1, v1, ae, cost, crashed


# steady_k's verdicts: stepping on may change the cost; every later step repeats the last
# one's cost (summed in a loop of its own); so does every later step, at the speed cost
# alone, with an object closing in (summed in the rollout's loop, so the sum is the
# stepped one's to the bit).
UNSTEADY, STEADY, SETTLED = 0, 1, 2
SETTLE_GAP_M = 1e-6  # margins against rounding for a closing object (steady_k) [m]
SETTLE_ACCEL = 1e-9  # [m/s^2]


@kernel(inline="always")
def closing_ok_k(v, vj, gap, t_left, ahead, p):
    """Whether an object closing in on the EV at constant speeds (ahead and slower, or
    behind and faster) costs nothing over the t_left seconds left and, ahead, leaves
    IDM/RSS toward it > 0 all along: its gap then, the least, still beyond s* (closeness 0,
    no crash, it stays on its side), and a_ref there > 0 (a_ref grows with the gap; the
    comfortable stop only lowers it below 0). Margins keep the steps' rounding inside."""
    gap_end = gap - abs(v - vj) * t_left - SETTLE_GAP_M
    if ahead:
        if gap_end < safe_distance_k(v, vj, p):
            return False
        return reference_accel_k(v, gap_end, vj, p) >= SETTLE_ACCEL
    return gap_end >= safe_distance_k(vj, v, p)


@kernel(inline="always")
def steady_k(x, v, t, t_end, objs, j0, j1, ego_len, p):
    """Whether every later rollout step, to t_end, repeats the cost of the last one.

    Call at the end of a rollout step after which the EV held a = 0 for two steps (so the
    speed, brake and jerk costs repeat), did not crash and is not changing lanes (rows
    j0:j1: its lane's objects). Then every later step costs the same if the EV keeps a = 0
    and each object's cost cannot change:

    - stopped (v = 0) with rollout_hi <= 0: the clipped command keeps the EV where it is;
    - moving: the command stays 0 if no object is ahead (the free-road IDM is constant),
      or rollout_hi = 0 and the IDM toward every object ahead is >= 0 all along: toward
      one at least as fast as the EV now (its gap never shrinks, IDM grows with the gap);
    - an object costs nothing now and later if it never enters the lane (out of it and not
      moving) or keeps a gap >= s* (its distance cannot shrink); otherwise it must stay in
      the lane at a constant distance (same speed as the EV);
    - closing objects (`closing_ok_k`: ahead and slower, behind and faster) are allowed
      when their gap at t_end is still beyond s* and, ahead, IDM toward it there > 0:
      they cost nothing to t_end, and stay on their side of the EV.
    Objects of other lanes never enter the EV's (constant lanes). These are sufficient
    conditions: whenever they hold, stepping on gives the same sum up to floating-point
    rounding; with a closing object every closeness must be 0 (no object at a constant
    distance inside s*), so that every later step costs the speed cost alone, to the bit.
    """
    lead = False
    closing = False
    holding = False  # an object inside s* at a constant distance (its closeness > 0)
    for j in range(j0, j1):
        lane_from = objs[j, LANE_FROM]
        if lane_from >= BIG:
            continue
        vj = objs[j, SPEED]
        xj = objs[j, POS] + vj * t
        d = xj - x
        ahead = d > 0.0  # as in lead_k
        if ahead:
            lead = True
            gap = d - objs[j, LENGTH]
        else:
            gap = -d - ego_len
        if (vj < v) if ahead else (vj > v):
            if not closing_ok_k(v, vj, gap, t_end - t, ahead, p):
                return UNSTEADY
            closing = True
            continue
        if ahead:
            if v > 0.0 and reference_accel_k(v, gap, vj, p) < 0.0:
                return UNSTEADY
            s_star = safe_distance_k(v, vj, p)
        else:
            s_star = safe_distance_k(vj, v, p)
        in_lane = xj >= lane_from
        if not in_lane and vj <= 0.0:
            continue
        if gap >= s_star:
            continue
        if not (in_lane and vj == v):
            return UNSTEADY
        holding = True
    if closing and holding:
        return UNSTEADY
    if (not lead or p.rollout_hi == 0.0) if v > 0.0 else p.rollout_hi <= 0.0:
        return SETTLED if closing else STEADY
    return UNSTEADY


@kernel(inline="always")
def rollout_k(x, v, a_prev, lane, target, remaining, d0, depth, objs, lane_start, ego_len, p):
    """Discounted reward of the rollout policy from depth d0 to the horizon.

    Inlined into the search (5-10% faster there); with fastmath, the sum inlined can
    differ from the stand-alone call in the last bit.

    The loop ends by lowering its bound, not by `break`: numba/LLVM compile a `break` out
    of this loop into code that ran 2-4 times slower (measured), for the same arithmetic.
    """
    total = 0.0
    scale = 1.0
    d = d0
    end = depth
    while d < end and remaining > 0:  # a lane change under way: it goes on
        x, v, a_prev, lane, target, remaining, cost, crashed = step_k(
            x,
            v,
            a_prev,
            lane,
            target,
            remaining,
            d * p.dt,
            p.rollout_lo,
            p.rollout_hi,
            KIND_LANE_KEEP,
            0,
            objs,
            lane_start,
            ego_len,
            p,
        )
        total -= scale * cost
        scale *= p.discount
        d += 1
        if crashed:
            end = d
    j0, j1 = span_k(lane, lane, lane_start)  # then one lane: its objects only
    # held: settled with an object closing in (steady_k's SETTLED); its repeated cost is
    # summed here, as the stepped steps were, not in a loop of its own: that loop's sum
    # rounds differently (fastmath), an ulp in Q in 15 of 288 cases compared.
    held = False
    # typed here too: a caller's constant remaining = 0 prunes the loop above
    cost, crashed, a_before = 0.0, False, a_prev
    while d < end:
        if not held:
            a_before = a_prev
            x, v, a_prev, cost, crashed = lane_step_k(
                x, v, a_prev, d * p.dt, p.rollout_lo, p.rollout_hi, objs, j0, j1, ego_len, p
            )
        total -= scale * cost
        scale *= p.discount
        d += 1
        if held or crashed:
            end = d if crashed else end
        elif a_prev == 0.0 and a_before == 0.0 and d < end:
            steady = steady_k(x, v, d * p.dt, end * p.dt, objs, j0, j1, ego_len, p)
            if steady == STEADY:
                # Steady state (see steady_k): every remaining step costs the same.
                for _ in range(d, end):
                    total -= scale * cost
                    scale *= p.discount
                end = d
            held = steady == SETTLED
    return total
