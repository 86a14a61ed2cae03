"""Monte Carlo tree search over the planner's road model in lanes (numba kernels).

The model (`raqmdp.tree.road`, `raqmdp.tree.rollout`, `raqmdp.tree.costs`) is deterministic given a
sample, so a tree node is reached by one action sequence and stores the EV state it leads
to (x, v, a and the lateral state lane, target, remaining). Rewards are negative costs.

Selection is UCT, Q + C sqrt(log N(s) / N(s, a)), everywhere; at the root only, with
probability epsilon the least-visited offered action instead (paper eq. 6). Unvisited
actions are tried first, in index order; ties go to the lowest index. An action the road
does not offer at a node (`raqmdp.tree.road.available_k`: a lane that does not exist, a second
lane change, Yield without a merge ahead) is never selected: its Q is NaN and its visits
0 at the root.

Objects: float64 [K, 5] sorted by lane with `lane_start` (`raqmdp.tree.road.lane_rows`).
The tree is preallocated node records, `TreeBuffers`.
"""

from __future__ import annotations

import math

import numpy as np

from ..params import KernelParams
from .jit import BIG, kernel
from .road import (
    HI,
    KIND,
    LANE_FROM,
    LO,
    N_COLUMNS,
    OFFSET,
    SINGLE_LANE,
    Road,
    available_k,
    lane_rows,
)
from .rollout import rollout_k, step_k

UNTRIED = 1.0e300  # edge_q of an untried edge: above every UCT score (finite: fastmath)
X_FIELDS = 8  # xrec row: x, v, a, lane, target, remaining (and two spare)


@kernel(inline="always")
def layout_k(slots):
    """Row stride, xrec shift and field offsets of a node record with `slots` action slots.

    irec: child offset per slot [0, S) (0 = unvisited: the root is nobody's child), visits
    per slot [S, 2S), then BEST (action), BEST_CHILD (its child), TERM, NODE_N. frec: Q
    per slot [0, S), then VAL, R. xrec: the EV's x, v, a, lane, target, remaining
    (X_FIELDS per node). `slots` is a compile-time constant in `search_k`, so all of
    these are too.
    """
    one = np.uint64(1)
    ns = np.uint64(slots)
    stride = np.uint64(2 * slots + 4)  # 16, 32, 64 or 128 uint32 (see TreeBuffers)
    x_shift = np.uint64(1 if slots == 6 else (2 if slots == 14 else (3 if slots == 30 else 4)))
    c_best = ns + ns
    return (
        stride,
        x_shift,
        ns,
        c_best,
        c_best + one,
        c_best + one + one,
        c_best + one + one + one,
        ns,
        ns + one,
    )


@kernel(inline="always")
def always_offered_k(acts):
    """(bit mask of the actions offered everywhere (LaneKeep), whether any other exists)."""
    mask = np.uint64(0)
    others = False
    for a in range(acts.shape[0]):
        if int(acts[a, KIND]) == 0:
            mask |= np.uint64(1) << np.uint64(a)
        else:
            others = True
    return mask, others


@kernel(inline="always")
def offered_k(acts, always, others, x, v, lane, remaining, road, p):
    """Bit mask of the actions offered at this EV state (`raqmdp.tree.road.available_k`)."""
    mask = always
    if others:
        for a in range(acts.shape[0]):
            if int(acts[a, KIND]) != 0 and available_k(
                acts, a, x, v, lane, remaining, road, p.lc_steps, p.dt
            ):
                mask |= np.uint64(1) << np.uint64(a)
    return mask


@kernel(inline="always")
def init_node_k(
    irec, frec, xrec, o, slots, offered, crashed, reward, x, v, a, lane, target, remaining
):
    """Node o with every offered action untried, its crash flag, edge reward and EV state.

    offered: bit mask of the actions offered here (`offered_k`). A slot beyond the
    actions, or an action the road does not offer here, scores -UNTRIED: never chosen.
    The value (VAL) is the caller's to set.
    """
    _, x_shift, c_n, c_best, c_best_child, c_term, c_nn, _, c_r = layout_k(slots)
    f = o >> np.uint64(1)
    for b in range(slots):
        ub = np.uint64(b)
        irec[o + ub] = 0
        irec[o + c_n + ub] = 0
        frec[f + ub] = UNTRIED if (offered >> ub) & np.uint64(1) else -UNTRIED
    irec[o + c_best] = 0
    irec[o + c_best_child] = 0
    irec[o + c_term] = 1 if crashed else 0
    irec[o + c_nn] = 0
    frec[f + c_r] = reward
    ox = o >> x_shift
    xrec[ox] = x
    xrec[ox + np.uint64(1)] = v
    xrec[ox + np.uint64(2)] = a
    xrec[ox + np.uint64(3)] = lane
    xrec[ox + np.uint64(4)] = target
    xrec[ox + np.uint64(5)] = remaining


@kernel
def search_k(
    ego_x,
    ego_v,
    ego_a,
    ego_lane,
    ego_target,
    ego_remaining,
    objs,
    lane_start,
    road,
    ego_len,
    acts,
    depth,
    n_queries,
    uniforms,
    sqrt_log,
    inv_sqrt,
    inv_n,
    p,
    irec,
    frec,
    xrec,
    layout,
    path_node,
    path_act,
    out_q,
    out_n,
    forced,
    start_nodes,
):
    """Run `n_queries` MCTS queries from the root state; write root Q and visits.

    forced: int64 [n_queries], the root action of each query, or -1 for the kernel's own
    rule (epsilon-greedy / UCT): a root rule of the planner's can drive the root this way.
    A forced action the road does not offer at the root is ignored (the kernel's rule
    instead): expanding it would start a lane change into a lane that does not exist.
    start_nodes: 0 builds a new tree; n > 0 continues the tree of n nodes already in the
    records (the same root state), so a planner can search in rounds.

    ego_lane, ego_target, ego_remaining: the EV's lateral state (`raqmdp.tree.road`).
    objs, lane_start, road: the sample's objects by lane and the road (`raqmdp.tree.road`).
    acts: float64 [A, 4] action table (`ActionSpace.table`). uniforms: float64 [n_queries] in [0, 1)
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
    n_act = acts.shape[0]
    slots = len(layout)  # a compile-time constant (see above); n_act <= slots
    zero = np.uint64(0)
    one = np.uint64(1)
    stride, x_shift, c_n, c_best, c_best_child, c_term, c_nn, c_val, c_r = layout_k(slots)
    c = p.uct_c
    max_backup = p.max_backup > 0.5
    u32_one = np.uint32(1)
    always, others = always_offered_k(acts)
    horizon = depth + int(p.terminal_steps)  # the rollout's end: the terminal value past depth

    if start_nodes == 0:
        init_node_k(
            irec,
            frec,
            xrec,
            zero,
            slots,
            offered_k(acts, always, others, ego_x, ego_v, ego_lane, ego_remaining, road, p),
            False,
            0.0,
            ego_x,
            ego_v,
            ego_a,
            ego_lane,
            ego_target,
            ego_remaining,
        )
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
        if forced[q] >= 0 and frec[np.uint64(forced[q])] > -UNTRIED:  # offered only
            a_sel = np.uint64(forced[q])
            nxt = np.uint64(irec[a_sel])
        elif uniforms[q] < p.epsilon:
            a_sel = zero
            best_n = np.uint32(0xFFFFFFFF)
            for a in range(n_act):
                ua = np.uint64(a)
                n_a = irec[c_n + ua]
                fewer = n_a < best_n and frec[ua] > -UNTRIED  # offered at the root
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
                x1, v1, a1, l1, g1, r1, cost, crashed = step_k(
                    xrec[px],
                    xrec[px + one],
                    xrec[px + one + one],
                    int(xrec[px + np.uint64(3)]),
                    int(xrec[px + np.uint64(4)]),
                    int(xrec[px + np.uint64(5)]),
                    d * p.dt,
                    acts[a_sel, LO],
                    acts[a_sel, HI],
                    int(acts[a_sel, KIND]) if others else 0,
                    int(acts[a_sel, OFFSET]) if others else 0,
                    objs,
                    lane_start,
                    ego_len,
                    p,
                )
                init_node_k(
                    irec,
                    frec,
                    xrec,
                    nxt,
                    slots,
                    offered_k(acts, always, others, x1, v1, l1, r1, road, p),
                    crashed,
                    -cost,
                    x1,
                    v1,
                    a1,
                    l1,
                    g1,
                    r1,
                )
                irec[node + a_sel] = nxt
                if not crashed and d + 1 < horizon:
                    leaf = rollout_k(
                        x1, v1, a1, l1, g1, r1, d + 1, horizon, objs, lane_start, ego_len, p
                    )
                frec[(nxt >> one) + c_val] = leaf
                break
            d += 1
            if d >= depth or irec[nxt + c_term] != 0:
                # A node at the horizon keeps the terminal value its expansion stored (0
                # without one, and for a crash): the path's value is that, not 0.
                leaf = frec[(nxt >> one) + c_val]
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
    return raw[offset : offset + n * dtype.itemsize].view(dtype)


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
    - xrec float64 (row of X_FIELDS): the EV's x, v, a and lateral state at the node (read
      at expansion only).
    """

    def __init__(self, max_queries: int, n_actions: int, depth: int):
        slots = 6
        while slots < n_actions:
            slots = 2 * slots + 2
        if slots > 62:
            raise ValueError(f"{n_actions} actions: the tree records hold at most 62")
        m = max_queries + 2
        stride = 2 * slots + 4
        if m * stride >= 2**32:
            raise ValueError(f"a tree of {max_queries} queries does not fit 32-bit offsets")
        self.capacity = max_queries
        self.n_actions = n_actions
        self.layout = (0,) * slots
        self.irec = _aligned(m * stride, np.uint32)
        self.frec = _aligned(m * stride // 2, np.float64)
        self.xrec = _aligned(m * X_FIELDS, np.float64)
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


def search(
    ego_x: float,
    ego_v: float,
    ego_a: float,
    objects: np.ndarray,
    ego_length: float,
    actions,
    depth: int,
    n_queries: int,
    uniforms: np.ndarray,
    params: KernelParams,
    buffers: TreeBuffers | None = None,
    *,
    road: Road = SINGLE_LANE,
    ego_lane: int = 0,
    ego_target: int | None = None,
    ego_remaining: int = 0,
):
    """One MCTS from a sample; returns (q [A], visits [A], nodes used).

    objects: [K, 4] (position, speed, length, lane_from: all in the EV's lane) or [K, 5]
    (with the lane, `raqmdp.tree.road`). actions: an `ActionSpace`, its `table()` [A, 4], or
    [A, 2] LaneKeep intervals. q[a] is the root edge a's value (negative cost): the best
    discounted reward found through it (max backup, the default) or the mean over its
    queries (mean backup); NaN if a was never tried or is not offered. Validates and
    converts the inputs; the kernel does the work.
    """
    acts = action_table(actions)
    objs = object_rows(objects)
    objs, lane_start = lane_rows(objs, road.n_lanes)
    if n_queries < 1:
        raise ValueError("n_queries must be >= 1")
    uniforms = np.ascontiguousarray(uniforms, dtype=np.float64)
    if uniforms.shape[0] < n_queries:
        raise ValueError("need one uniform draw per query")
    if (
        buffers is None
        or buffers.capacity < n_queries
        or buffers.n_actions != len(acts)
        or buffers.path_act.shape[0] < depth + 1
    ):
        buffers = TreeBuffers(n_queries, len(acts), depth)
    for value, name in ((ego_x, "ego_x"), (ego_v, "ego_v"), (ego_a, "ego_a")):
        if not math.isfinite(value):
            raise ValueError(f"{name} must be finite, got {value!r}")
    if not 0 <= ego_lane < road.n_lanes:
        raise ValueError(f"ego_lane = {ego_lane}: the road has lanes 0..{road.n_lanes - 1}")
    out_q = np.empty(len(acts))
    out_n = np.empty(len(acts), dtype=np.int64)
    used = run_search(
        float(ego_x),
        float(ego_v),
        float(ego_a),
        objs,
        float(ego_length),
        acts,
        int(depth),
        int(n_queries),
        uniforms,
        params,
        buffers,
        out_q,
        out_n,
        lane_start=lane_start,
        road=road.array(),
        ego_lane=int(ego_lane),
        ego_target=int(ego_lane if ego_target is None else ego_target),
        ego_remaining=int(ego_remaining),
    )
    return out_q, out_n, used


def action_table(actions) -> np.ndarray:
    """The kernels' [A, 4] action table of an ActionSpace, a table, or [A, 2] intervals."""
    if hasattr(actions, "table"):
        return actions.table()
    acts = np.asarray(actions, dtype=np.float64)
    if acts.ndim != 2 or acts.shape[0] < 1 or acts.shape[1] not in (2, 4):
        raise ValueError(
            "actions must be an ActionSpace, an [A, 4] action table or [A, 2] LaneKeep intervals"
        )
    if acts.shape[1] == 2:
        acts = np.hstack([acts, np.zeros((len(acts), 2))])
    return np.ascontiguousarray(acts)


def object_rows(objects) -> np.ndarray:
    """float64 [K, 5] object rows (`raqmdp.tree.road`) of [K, 4] (lane 0) or [K, 5] rows."""
    objs = np.asarray(objects, dtype=np.float64)
    if objs.size == 0:
        return np.zeros((0, N_COLUMNS))
    if objs.ndim != 2 or objs.shape[1] not in (4, N_COLUMNS):
        objs = objs.reshape(-1, 4) if objs.size % 4 == 0 and objs.ndim == 1 else objs
    if objs.ndim != 2 or objs.shape[1] not in (4, N_COLUMNS):
        raise ValueError(f"objects must be [K, 4] or [K, {N_COLUMNS}] rows, got {objs.shape}")
    if objs.shape[1] == 4:
        objs = np.hstack([objs, np.zeros((len(objs), 1))])
    objs = objs.copy()
    objs[:, LANE_FROM] = np.clip(objs[:, LANE_FROM], -BIG, BIG)
    return objs


def run_search(
    ego_x: float,
    ego_v: float,
    ego_a: float,
    objs: np.ndarray,
    ego_length: float,
    acts: np.ndarray,
    depth: int,
    n_queries: int,
    uniforms: np.ndarray,
    params: KernelParams,
    buffers: TreeBuffers,
    out_q: np.ndarray,
    out_n: np.ndarray,
    forced: np.ndarray | None = None,
    start_nodes: int = 0,
    *,
    lane_start: np.ndarray,
    road: np.ndarray,
    ego_lane: int = 0,
    ego_target: int = 0,
    ego_remaining: int = 0,
) -> int:
    """`search_k` on the arrays of `buffers`, without checks (the planner's hot path).

    objs, lane_start: `raqmdp.tree.road.lane_rows`; road: `Road.array()`; acts: the action
    table. forced: root action per query (-1: the kernel's rule); None: none forced.
    start_nodes: continue a tree of that many nodes (the previous call's return value).
    Returns the nodes in the tree after the call.
    """
    b = buffers
    if forced is None:
        forced = b.no_forcing(n_queries)
    return int(
        search_k(
            ego_x,
            ego_v,
            ego_a,
            ego_lane,
            ego_target,
            ego_remaining,
            objs,
            lane_start,
            road,
            ego_length,
            acts,
            depth,
            n_queries,
            uniforms,
            b.sqrt_log,
            b.inv_sqrt,
            b.inv_n,
            params,
            b.irec,
            b.frec,
            b.xrec,
            b.layout,
            b.path_node,
            b.path_act,
            out_q,
            out_n,
            forced,
            int(start_nodes),
        )
    )
