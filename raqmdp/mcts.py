"""Monte Carlo tree search over the planner's 1-D road model (numba kernels).

The model is deterministic given a sample: the EV follows its own exact kinematics and the
other vehicles drive at constant velocity (paper section 4), so a tree node is reached by
one action sequence and stores the EV state it leads to. Inside the tree an action
[lo, hi] acts as `lane_keep_accel_k` toward the sample's own lead (IDM/RSS with the
comfortable stop, clipped to the interval: the motion planner's model); the rollout policy
is the same clipped to [rollout_lo, rollout_hi] = [-8, 0]. Rewards are negative costs.

Selection is UCT, Q + C sqrt(log N(s) / N(s, a)), everywhere; at the root only, with
probability epsilon the least-visited action instead (paper eq. 6). Unvisited actions are
tried first, in index order; ties go to the lowest index.

Objects: float64 [K, 4], columns position_m (front bumper at the root time), speed_mps,
length_m, lane_from_m (road coordinate from which the object is in the EV's lane;
-BIG in it now, +BIG never). The tree is preallocated node records, `TreeBuffers`.
"""

from __future__ import annotations

import math

import numpy as np

from .jit import BIG, kernel
from .models import advance_k, lane_keep_accel_k, reference_accel_k, safe_distance_k
from .params import KernelParams

UNTRIED = 1.0e300  # edge_q of an untried edge: above every UCT score (finite: fastmath)
POS, SPEED, LENGTH, LANE_FROM = 0, 1, 2, 3


@kernel(inline="always")
def lead_k(x, t, objs):
    """(gap, lead speed) of the nearest object ahead of the EV front at time t.

    Only objects in the EV's lane at time t count (a merging vehicle from its merge point
    on): the same rule as the motion planner's lead (`raqmdp.cosim.episode`), so the
    behavior planner, not a virtual lead, decides whether to yield to a merger. gap >= BIG
    when there is none.
    """
    best_gap = BIG
    best_v = 0.0
    for j in range(objs.shape[0]):
        xj = objs[j, POS] + objs[j, SPEED] * t
        if xj <= x or xj < objs[j, LANE_FROM]:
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
    a = lane_keep_accel_k(v, gap, v_lead, lo, hi, p)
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
        ahead = d1 > 0.0  # the follower's s* toward the leader; selects, not branches
        g = (d1 - lj) if ahead else (-d1 - ego_len)
        s_star = safe_distance_k(v1 if ahead else vj, vj if ahead else v1, p)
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
            if v > 0.0 and reference_accel_k(v, gap, vj, p) < 0.0:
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


@kernel(inline="always")
def rollout_k(x, v, a_prev, d0, depth, objs, ego_len, p):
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


@kernel(inline="always")
def layout_k(slots):
    """Row stride, xrec shift and field offsets of a node record with `slots` action slots.

    irec: child offset per slot [0, S) (0 = unvisited: the root is nobody's child), visits
    per slot [S, 2S), then BEST (action), BEST_CHILD (its child), TERM, NODE_N. frec: Q
    per slot [0, S), then VAL, R. xrec: the EV's x, v, a. `slots` is a compile-time
    constant in `search_k`, so all of these are too.
    """
    one = np.uint64(1)
    ns = np.uint64(slots)
    stride = np.uint64(2 * slots + 4)  # 16, 32, 64 or 128 uint32 (see TreeBuffers)
    x_shift = np.uint64(2 if slots == 6 else (3 if slots == 14 else (4 if slots == 30 else 5)))
    c_best = ns + ns
    return (stride, x_shift, ns, c_best, c_best + one, c_best + one + one,
            c_best + one + one + one, ns, ns + one)


@kernel(inline="always")
def init_node_k(irec, frec, xrec, o, slots, n_act, crashed, reward, x, v, a):
    """Node o with every action untried, its crash flag, edge reward and EV state.

    A slot beyond the actions scores -UNTRIED: never chosen. The value (VAL) is the
    caller's to set.
    """
    _, x_shift, c_n, c_best, c_best_child, c_term, c_nn, _, c_r = layout_k(slots)
    f = o >> np.uint64(1)
    for b in range(slots):
        ub = np.uint64(b)
        irec[o + ub] = 0
        irec[o + c_n + ub] = 0
        frec[f + ub] = UNTRIED if b < n_act else -UNTRIED
    irec[o + c_best] = 0
    irec[o + c_best_child] = 0
    irec[o + c_term] = 1 if crashed else 0
    irec[o + c_nn] = 0
    frec[f + c_r] = reward
    ox = o >> x_shift
    xrec[ox] = x
    xrec[ox + np.uint64(1)] = v
    xrec[ox + np.uint64(2)] = a


@kernel
def search_k(ego_x, ego_v, ego_a, objs, ego_len, bounds, depth, n_queries, uniforms,
             sqrt_log, inv_sqrt, inv_n, p, irec, frec, xrec, layout, path_node, path_act,
             out_q, out_n, forced, start_nodes):
    """Run `n_queries` MCTS queries from the root state; write root Q and visits.

    forced: int64 [n_queries], the root action of each query, or -1 for the kernel's own
    rule (epsilon-greedy / UCT): a root rule of the planner's can drive the root this way.
    start_nodes: 0 builds a new tree; n > 0 continues the tree of n nodes already in the
    records (the same root state), so a planner can search in rounds.

    bounds: float64 [A, 2] action intervals. uniforms: float64 [n_queries] in [0, 1)
    (the epsilon-greedy draws). sqrt_log[N] = sqrt(log N), inv_sqrt[n] = 1 / sqrt(n),
    inv_n[n] = 1 / n. irec, frec, xrec: the flat node records of `TreeBuffers` (layout
    there); `layout` is a tuple of S zeros, S the action slots of a record: its length is
    part of the argument's type, so numba compiles the record offsets as constants (one
    specialisation per S). A node is named by its offset o in irec, its frec row starts at
    o >> 1 and its xrec row at o >> x_shift. Returns the number of nodes used.

    The UCT score of edge (s, a) is Q(s, a) + C sqrt(log N(s)) / sqrt(N(s, a)). A node's
    choice changes only when a query's backpropagation passes through it, so the
    backpropagation computes it there and stores it with the chosen child: a level of the
    descent is then one read (the chosen child) whose address is the previous read,
    instead of a score computation and two reads. An untried edge holds Q = UNTRIED and
    no visits (1/sqrt(0) is tabled as 0): its score beats every tried edge, and the
    strict > keeps the lowest index first, as "untried first, in index order". At the
    root, with probability epsilon, the least-visited action is taken instead (decided
    live, per query).

    Offsets are unsigned (uint64): numba then emits no negative-index wraparound and no
    multiply on them. The records are one cache line per node in irec and in frec (for up
    to 6 actions), so that the tree stays in the core's L2 cache; the argmax runs over all
    S slots, a fixed count that the compiler unrolls.
    """
    n_act = bounds.shape[0]
    slots = len(layout)  # a compile-time constant (see above); n_act <= slots
    zero = np.uint64(0)
    one = np.uint64(1)
    stride, x_shift, c_n, c_best, c_best_child, c_term, c_nn, c_val, c_r = layout_k(slots)
    c = p.uct_c
    max_backup = p.max_backup > 0.5
    u32_one = np.uint32(1)

    if start_nodes == 0:
        init_node_k(irec, frec, xrec, zero, slots, n_act, False, 0.0, ego_x, ego_v, ego_a)
        frec[c_val] = -UNTRIED
        next_free = stride
    else:
        next_free = np.uint64(start_nodes) * stride
    if depth < 1:
        n_queries = 0

    for q in range(n_queries):
        # ---- selection: epsilon-greedy at the root, the stored UCT choice below
        a_sel = np.uint64(irec[c_best])
        nxt = np.uint64(irec[c_best_child])
        if forced[q] >= 0:
            a_sel = np.uint64(forced[q])
            nxt = np.uint64(irec[a_sel])
        elif uniforms[q] < p.epsilon:
            a_sel = zero
            best_n = irec[c_n]
            for a in range(1, n_act):
                ua = np.uint64(a)
                n_a = irec[c_n + ua]
                fewer = n_a < best_n
                best_n = n_a if fewer else best_n
                a_sel = ua if fewer else a_sel
            nxt = np.uint64(irec[a_sel])
        node = zero
        d = 0
        plen = 0
        leaf = 0.0
        while True:
            path_node[plen] = node
            path_act[plen] = a_sel
            plen += 1
            if nxt == zero:
                # ---- expansion
                nxt = next_free
                next_free += stride
                px = node >> x_shift
                x1, v1, a1, cost, crashed = step_k(
                    xrec[px], xrec[px + one], xrec[px + one + one], d * p.dt,
                    bounds[a_sel, 0], bounds[a_sel, 1], objs, ego_len, p)
                init_node_k(irec, frec, xrec, nxt, slots, n_act, crashed, -cost, x1, v1, a1)
                irec[node + a_sel] = nxt
                if not crashed and d + 1 < depth:
                    leaf = rollout_k(x1, v1, a1, d + 1, depth, objs, ego_len, p)
                frec[(nxt >> one) + c_val] = leaf
                break
            d += 1
            if d >= depth or irec[nxt + c_term] != 0:
                break
            node = nxt
            a_sel = np.uint64(irec[node + c_best])
            nxt = np.uint64(irec[node + c_best_child])
        # ---- backpropagation, and each node's next UCT choice
        g = leaf  # the value of the path's last node (new leaf: its rollout; else 0)
        below = nxt
        for i in range(plen - 1, -1, -1):
            nd = path_node[i]
            nf = nd >> one
            a = path_act[i]
            r = frec[(below >> one) + c_r]
            below = nd
            n_a = irec[nd + c_n + a] + u32_one
            irec[nd + c_n + a] = n_a
            if max_backup:
                # Bellman backup: Q(s, a) = r + gamma V(s'), V(s) = max(rollout, max Q).
                q_new = r + p.discount * g
                frec[nf + a] = q_new
                g = max(frec[nf + c_val], q_new)  # a select: the test is unpredictable
                frec[nf + c_val] = g
            else:
                g = r + p.discount * g
                q_old = frec[nf + a] if n_a > u32_one else 0.0  # UNTRIED is no mean
                frec[nf + a] = q_old + (g - q_old) * inv_n[n_a]
            n_s = irec[nd + c_nn] + u32_one
            irec[nd + c_nn] = n_s
            bonus = c * sqrt_log[n_s]
            choice = zero
            best = frec[nf] + bonus * inv_sqrt[irec[nd + c_n]]
            for b in range(1, slots):
                ub = np.uint64(b)
                score = frec[nf + ub] + bonus * inv_sqrt[irec[nd + c_n + ub]]
                better = score > best
                best = score if better else best
                choice = ub if better else choice
            irec[nd + c_best] = choice
            irec[nd + c_best_child] = irec[nd + choice]

    for a in range(n_act):
        ua = np.uint64(a)
        out_n[a] = irec[c_n + ua]
        out_q[a] = frec[ua] if out_n[a] > 0 else np.nan
    return int(next_free // stride)


def _aligned(n: int, dtype, align: int = 64) -> np.ndarray:
    """A zeroed 1-D array of n items whose data starts on an `align`-byte line."""
    dtype = np.dtype(dtype)
    raw = np.zeros(n * dtype.itemsize + align, dtype=np.uint8)
    offset = -raw.ctypes.data % align
    return raw[offset:offset + n * dtype.itemsize].view(dtype)


class TreeBuffers:
    """Preallocated node records of one tree (reused across decisions).

    Three flat arrays, one row per node. A record has S >= A action slots, S = 6, 14, 30
    or 62, so that a row of irec and a row of frec have the same size, 64, 128, 256 or
    512 bytes (one cache line for up to 6 actions); a level of the descent reads one line
    and the backpropagation two per node:

    - irec uint32 (row of 2S + 4): child offset per slot (0 = unvisited), visits per slot,
      then the stored UCT choice and its child, the terminal (crash) flag and the node's
      visits;
    - frec float64 (row of S + 2): Q per slot, then the node's value (max backup) and the
      reward of the edge into it;
    - xrec float64 (row of 4): the EV's x, v, a at the node (read at expansion only).
    """

    def __init__(self, max_queries: int, n_actions: int, depth: int):
        slots = 6
        while slots < n_actions:
            slots = 2 * slots + 2
        if slots > 62:
            raise ValueError(f"{n_actions} actions: the tree records hold at most 62")
        m = max_queries + 2
        stride = 2 * slots + 4
        if m * stride >= 2 ** 32:
            raise ValueError(f"a tree of {max_queries} queries does not fit 32-bit offsets")
        self.capacity = max_queries
        self.n_actions = n_actions
        self.layout = (0,) * slots
        self.irec = _aligned(m * stride, np.uint32)
        self.frec = _aligned(m * stride // 2, np.float64)
        self.xrec = _aligned(m * 4, np.float64)
        self.path_node = np.zeros(depth + 1, dtype=np.uint64)
        self.path_act = np.zeros(depth + 1, dtype=np.uint64)
        self._no_forcing = np.full(max_queries, -1, dtype=np.int64)
        n = np.arange(max_queries + 2, dtype=np.float64)
        with np.errstate(divide="ignore", invalid="ignore"):
            self.sqrt_log = np.sqrt(np.log(np.maximum(n, 1.0)))
            self.inv_sqrt = np.where(n > 0, 1.0 / np.sqrt(np.maximum(n, 1.0)), 0.0)
            self.inv_n = np.where(n > 0, 1.0 / np.maximum(n, 1.0), 0.0)

    def no_forcing(self, n: int) -> np.ndarray:
        """int64 [n] of -1: no root action forced (the kernel's own rule for every query)."""
        return self._no_forcing[:n]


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
    if buffers is None or buffers.capacity < n_queries or buffers.n_actions != len(bounds) \
            or buffers.path_act.shape[0] < depth + 1:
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
               out_n: np.ndarray, forced: np.ndarray | None = None,
               start_nodes: int = 0) -> int:
    """`search_k` on the arrays of `buffers`, without checks (the planner's hot path).

    forced: root action per query (-1: the kernel's rule); None: none forced.
    start_nodes: continue a tree of that many nodes (the previous call's return value).
    Returns the nodes in the tree after the call.
    """
    b = buffers
    if forced is None:
        forced = b.no_forcing(n_queries)
    return int(search_k(ego_x, ego_v, ego_a, objs, ego_length, bounds, depth, n_queries,
                        uniforms, b.sqrt_log, b.inv_sqrt, b.inv_n, params, b.irec, b.frec,
                        b.xrec, b.layout, b.path_node, b.path_act, out_q, out_n, forced,
                        int(start_nodes)))
