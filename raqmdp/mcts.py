"""Monte Carlo tree search over the planner's 1-D road model (numba kernels).

The model is deterministic given a sample: the EV follows its own exact kinematics and the
other vehicles drive at constant velocity (paper section 4), so a tree node is reached by
one action sequence and stores the EV state it leads to. Inside the tree an action
[lo, hi] acts as IDM toward the sample's own lead, clipped to the interval; the rollout
policy is IDM clipped to [rollout_lo, rollout_hi] = [-8, 0]. Rewards are negative costs.

Selection is UCT, Q + C sqrt(log N(s) / N(s, a)), everywhere; at the root only, with
probability epsilon the least-visited action instead (paper eq. 6). Unvisited actions are
tried first, in index order; ties go to the lowest index.

Objects: float64 [K, 4], columns position_m (front bumper at the root time), speed_mps,
length_m, lane_from_m (road coordinate from which the object is in the EV's lane;
-BIG in it now, +BIG never). The tree is a struct of preallocated arrays, `TreeBuffers`.
"""

from __future__ import annotations

import math

import numpy as np

from .jit import BIG, kernel
from .models import advance_k, idm_k, safe_distance_k
from .params import KernelParams

ROOT = 0
UNVISITED = -1
UNTRIED = 1.0e300  # edge_q of an untried edge: above every UCT score (finite: fastmath)
POS, SPEED, LENGTH, LANE_FROM = 0, 1, 2, 3


@kernel(inline="always")
def lead_k(x, t, objs):
    """(gap, lead speed) of the nearest object ahead of the EV front at time t.

    Objects that are in the EV's lane, or will merge into it (lane_from finite), count;
    gap >= BIG when there is none.
    """
    best_gap = BIG
    best_v = 0.0
    for j in range(objs.shape[0]):
        if objs[j, LANE_FROM] >= BIG:
            continue
        xj = objs[j, POS] + objs[j, SPEED] * t
        if xj <= x:
            continue
        gap = xj - objs[j, LENGTH] - x
        if gap < best_gap:
            best_gap = gap
            best_v = objs[j, SPEED]
    return best_gap, best_v


@kernel(inline="always")
def step_k(x, v, a_prev, t0, lo, hi, objs, ego_len, p):
    """One planner step of dt under action [lo, hi].

    Returns (x1, v1, a_eff, cost, crashed). The cost is the weighted sum documented in
    `raqmdp.params.CostWeights`, evaluated at the end of the step; crashes are detected
    on the swept interval (a vehicle jumped over within one step is a crash too).
    """
    gap, v_lead = lead_k(x, t0, objs)
    # min/max, not branches: the clip's outcome is hard to predict (measured).
    a = min(max(idm_k(v, gap, v_lead, p), lo), hi)
    x1, v1, ae = advance_k(x, v, a, p.dt)
    t1 = t0 + p.dt

    dv = (p.v_des - v1) / p.v_des
    cost = p.w_speed * dv * dv
    brake = max(-ae - p.brake_thr, 0.0)
    cost += p.w_brake * brake * brake
    jerk = (ae - a_prev) / p.dt
    cost += p.w_jerk * jerk * jerk

    crashed = False
    for j in range(objs.shape[0]):
        lane_from = objs[j, LANE_FROM]
        if lane_from >= BIG:
            continue
        vj = objs[j, SPEED]
        xj1 = objs[j, POS] + vj * t1
        if xj1 < lane_from:
            continue  # not (yet) in the EV's lane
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
            cost += p.w_crash + p.w_crash_dv * abs(v1 - vj)
            continue
        if d1 > 0.0:
            g = d1 - lj
            s_star = safe_distance_k(v1, vj, p)
        else:
            g = -d1 - ego_len
            s_star = safe_distance_k(vj, v1, p)
        close = max(1.0 - g / s_star, 0.0)
        cost += p.w_close * close * close
    return x1, v1, ae, cost, crashed


@kernel(inline="always")
def steady_k(x, v, t, objs, ego_len, p):
    """Whether every later rollout step repeats the cost of the last one.

    Call at the end of a rollout step after which the EV held a = 0 for two steps (so the
    speed, brake and jerk costs repeat) and did not crash. Then every later step costs the
    same if the EV keeps a = 0 and each object's cost cannot change:

    - stopped (v = 0) with rollout_hi <= 0: the clipped command keeps the EV where it is;
    - moving: the command stays 0 if no object is ahead (the free-road IDM is constant),
      or rollout_hi = 0 and the IDM toward every object ahead is >= 0, each of them at
      least as fast as the EV (its gap never shrinks, so its IDM term never grows);
    - objects behind are not faster than the EV, so they never come ahead;
    - an object costs nothing now and later if it never enters the lane (out of it and not
      moving) or keeps a gap >= s* (its distance cannot shrink); otherwise it must stay in
      the lane at a constant distance (same speed as the EV).
    These are sufficient conditions: whenever they hold, stepping on gives the same sum
    up to floating-point rounding.
    """
    lead = False
    for j in range(objs.shape[0]):
        lane_from = objs[j, LANE_FROM]
        if lane_from >= BIG:
            continue
        vj = objs[j, SPEED]
        xj = objs[j, POS] + vj * t
        d = xj - x
        if d > 0.0:  # ahead, as in lead_k
            if vj < v:
                return False
            gap = d - objs[j, LENGTH]
            lead = True
            if v > 0.0 and idm_k(v, gap, vj, p) < 0.0:
                return False
            s_star = safe_distance_k(v, vj, p)
        else:
            if vj > v:
                return False
            gap = -d - ego_len
            s_star = safe_distance_k(vj, v, p)
        in_lane = xj >= lane_from
        if not in_lane and vj <= 0.0:
            continue
        if gap >= s_star:
            continue
        if not (in_lane and vj == v):
            return False
    if v > 0.0:
        return not lead or p.rollout_hi == 0.0
    return p.rollout_hi <= 0.0


@kernel
def rollout_k(x, v, a_prev, d0, depth, objs, ego_len, p):
    """Discounted reward of the rollout policy from depth d0 to the horizon.

    The loop ends by lowering its bound, not by `break`: numba/LLVM compile a `break` out
    of this loop into code that ran 2-4 times slower (measured), for the same arithmetic.
    """
    total = 0.0
    scale = 1.0
    d = d0
    end = depth
    while d < end:
        a_before = a_prev
        x, v, a_prev, cost, crashed = step_k(x, v, a_prev, d * p.dt, p.rollout_lo,
                                             p.rollout_hi, objs, ego_len, p)
        total -= scale * cost
        scale *= p.discount
        d += 1
        if crashed:
            end = d
        elif a_prev == 0.0 and a_before == 0.0 and d < end \
                and steady_k(x, v, d * p.dt, objs, ego_len, p):
            # Steady state (see steady_k): every remaining step costs the same.
            for _ in range(d, end):
                total -= scale * cost
                scale *= p.discount
            end = d
    return total


@kernel
def search_k(ego_x, ego_v, ego_a, objs, ego_len, bounds, depth, n_queries, uniforms,
             sqrt_log, inv_sqrt, inv_n, p, child, edge_n, edge_q, edge_w, node_bonus, node_x,
             node_v, node_a, node_r, node_term, node_n, node_val, path_node, path_act,
             path_rew, out_q, out_n):
    """Run `n_queries` MCTS queries from the root state; write root Q and visits.

    bounds: float64 [A, 2] action intervals. uniforms: float64 [n_queries] in [0, 1)
    (the epsilon-greedy draws). sqrt_log[N] = sqrt(log N), inv_sqrt[n] = 1 / sqrt(n),
    inv_n[n] = 1 / n. Tree arrays have at least n_queries + 1 rows. Returns the number of
    nodes used.

    The UCT score of edge (s, a) is edge_q + node_bonus * edge_w with
    node_bonus[s] = C sqrt(log N(s)) and edge_w[s, a] = 1 / sqrt(N(s, a)), both kept up to
    date by the backpropagation so that selection reads one row and gathers nothing. An
    untried edge holds edge_q = UNTRIED and edge_w = 0: its score beats every tried edge,
    and the strict > keeps the lowest index first, as "untried first, in index order".
    Selection is written as selects (no data-dependent branches): the argmax outcome is
    unpredictable, and a mispredicted branch per tree level was the cost of the descent.
    """
    n_act = bounds.shape[0]
    c = p.uct_c
    for a in range(n_act):
        child[ROOT, a] = UNVISITED
        edge_n[ROOT, a] = 0
        edge_q[ROOT, a] = UNTRIED
        edge_w[ROOT, a] = 0.0
    node_bonus[ROOT] = 0.0
    node_x[ROOT] = ego_x
    node_v[ROOT] = ego_v
    node_a[ROOT] = ego_a
    node_r[ROOT] = 0.0
    node_term[ROOT] = False
    node_n[ROOT] = 0
    node_val[ROOT] = -UNTRIED
    max_backup = p.max_backup > 0.5
    n_nodes = 1

    for q in range(n_queries):
        node = ROOT
        d = 0
        plen = 0
        leaf = 0.0
        while d < depth and not node_term[node]:
            # ---- selection
            a_sel = 0
            if d == 0 and uniforms[q] < p.epsilon:
                best_n = edge_n[node, 0]
                for a in range(1, n_act):
                    n_a = edge_n[node, a]
                    fewer = n_a < best_n
                    best_n = n_a if fewer else best_n
                    a_sel = a if fewer else a_sel
            else:
                bonus = node_bonus[node]
                best = edge_q[node, 0] + bonus * edge_w[node, 0]
                for a in range(1, n_act):
                    score = edge_q[node, a] + bonus * edge_w[node, a]
                    better = score > best
                    best = score if better else best
                    a_sel = a if better else a_sel
            path_node[plen] = node
            path_act[plen] = a_sel
            nxt = child[node, a_sel]
            if nxt == UNVISITED:
                # ---- expansion
                nxt = n_nodes
                n_nodes += 1
                x1, v1, a1, cost, crashed = step_k(
                    node_x[node], node_v[node], node_a[node], d * p.dt,
                    bounds[a_sel, 0], bounds[a_sel, 1], objs, ego_len, p)
                node_x[nxt] = x1
                node_v[nxt] = v1
                node_a[nxt] = a1
                node_r[nxt] = -cost
                node_term[nxt] = crashed
                node_n[nxt] = 0
                node_bonus[nxt] = 0.0
                for a in range(n_act):
                    child[nxt, a] = UNVISITED
                    edge_n[nxt, a] = 0
                    edge_q[nxt, a] = UNTRIED
                    edge_w[nxt, a] = 0.0
                child[node, a_sel] = nxt
                path_rew[plen] = -cost
                plen += 1
                if not crashed and d + 1 < depth:
                    leaf = rollout_k(x1, v1, a1, d + 1, depth, objs, ego_len, p)
                node_val[nxt] = leaf
                break
            path_rew[plen] = node_r[nxt]
            plen += 1
            node = nxt
            d += 1
        # ---- backpropagation
        g = leaf  # the value of the path's last node (new leaf: its rollout; else 0)
        for i in range(plen - 1, -1, -1):
            nd = path_node[i]
            a = path_act[i]
            n_a = edge_n[nd, a] + 1
            edge_n[nd, a] = n_a
            if max_backup:
                # Bellman backup: Q(s, a) = r + gamma V(s'), V(s) = max(rollout, max Q).
                g = path_rew[i] + p.discount * g
                edge_q[nd, a] = g
                if g > node_val[nd]:
                    node_val[nd] = g
                g = node_val[nd]
            else:
                g = path_rew[i] + p.discount * g
                q_old = edge_q[nd, a] if n_a > 1 else 0.0  # UNTRIED is no mean
                edge_q[nd, a] = q_old + (g - q_old) * inv_n[n_a]
            edge_w[nd, a] = inv_sqrt[n_a]
            n_s = node_n[nd] + 1
            node_n[nd] = n_s
            node_bonus[nd] = c * sqrt_log[n_s]

    for a in range(n_act):
        out_n[a] = edge_n[ROOT, a]
        out_q[a] = edge_q[ROOT, a] if edge_n[ROOT, a] > 0 else np.nan
    return n_nodes


class TreeBuffers:
    """Preallocated arrays of one tree (reused across decisions)."""

    def __init__(self, max_queries: int, n_actions: int, depth: int):
        m = max_queries + 2
        self.capacity = max_queries
        self.child = np.full((m, n_actions), UNVISITED, dtype=np.int32)
        self.edge_n = np.zeros((m, n_actions), dtype=np.int64)
        self.edge_q = np.zeros((m, n_actions), dtype=np.float64)
        self.edge_w = np.zeros((m, n_actions), dtype=np.float64)
        self.node_bonus = np.zeros(m)
        self.node_x = np.zeros(m)
        self.node_v = np.zeros(m)
        self.node_a = np.zeros(m)
        self.node_r = np.zeros(m)
        self.node_term = np.zeros(m, dtype=np.bool_)
        self.node_n = np.zeros(m, dtype=np.int64)
        self.node_val = np.zeros(m)
        self.path_node = np.zeros(depth + 1, dtype=np.int64)
        self.path_act = np.zeros(depth + 1, dtype=np.int64)
        self.path_rew = np.zeros(depth + 1)
        n = np.arange(max_queries + 2, dtype=np.float64)
        with np.errstate(divide="ignore", invalid="ignore"):
            self.sqrt_log = np.sqrt(np.log(np.maximum(n, 1.0)))
            self.inv_sqrt = np.where(n > 0, 1.0 / np.sqrt(np.maximum(n, 1.0)), 0.0)
            self.inv_n = np.where(n > 0, 1.0 / np.maximum(n, 1.0), 0.0)


def search(ego_x: float, ego_v: float, ego_a: float, objects: np.ndarray, ego_length: float,
           bounds: np.ndarray, depth: int, n_queries: int, uniforms: np.ndarray,
           params: KernelParams, buffers: TreeBuffers | None = None):
    """One MCTS from a sample; returns (q [A], visits [A], nodes used).

    q[a] is the root edge a's value (negative cost): the best discounted reward found
    through it (max backup, the default) or the mean over its queries (mean backup); NaN
    if a was never tried. Validates and converts the inputs; the kernel does the work.
    """
    objs = np.ascontiguousarray(objects, dtype=np.float64).reshape(-1, 4).copy()
    objs[:, LANE_FROM] = np.clip(objs[:, LANE_FROM], -BIG, BIG)
    bounds = np.ascontiguousarray(bounds, dtype=np.float64)
    if bounds.ndim != 2 or bounds.shape[1] != 2 or bounds.shape[0] < 1:
        raise ValueError("bounds must be an [A, 2] array of action intervals")
    if n_queries < 1:
        raise ValueError("n_queries must be >= 1")
    uniforms = np.ascontiguousarray(uniforms, dtype=np.float64)
    if uniforms.shape[0] < n_queries:
        raise ValueError("need one uniform draw per query")
    if buffers is None or buffers.capacity < n_queries or buffers.child.shape[1] != len(bounds) \
            or buffers.path_node.shape[0] < depth + 1:
        buffers = TreeBuffers(n_queries, len(bounds), depth)
    for value, name in ((ego_x, "ego_x"), (ego_v, "ego_v"), (ego_a, "ego_a")):
        if not math.isfinite(value):
            raise ValueError(f"{name} must be finite, got {value!r}")
    out_q = np.empty(len(bounds))
    out_n = np.empty(len(bounds), dtype=np.int64)
    used = run_search(float(ego_x), float(ego_v), float(ego_a), objs, float(ego_length), bounds,
                      int(depth), int(n_queries), uniforms, params, buffers, out_q, out_n)
    return out_q, out_n, used


def run_search(ego_x: float, ego_v: float, ego_a: float, objs: np.ndarray, ego_length: float,
               bounds: np.ndarray, depth: int, n_queries: int, uniforms: np.ndarray,
               params: KernelParams, buffers: TreeBuffers, out_q: np.ndarray,
               out_n: np.ndarray) -> int:
    """`search_k` on the arrays of `buffers`, without checks (the planner's hot path)."""
    b = buffers
    return int(search_k(ego_x, ego_v, ego_a, objs, ego_length, bounds, depth, n_queries,
                        uniforms, b.sqrt_log, b.inv_sqrt, b.inv_n, params, b.child, b.edge_n,
                        b.edge_q, b.edge_w, b.node_bonus, b.node_x, b.node_v, b.node_a,
                        b.node_r, b.node_term, b.node_n, b.node_val, b.path_node, b.path_act,
                        b.path_rew, out_q, out_n))
