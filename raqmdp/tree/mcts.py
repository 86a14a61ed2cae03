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
The tree is named arrays, preallocated (`raqmdp.tree.tree_arrays`: `Tree`, `TreeBuffers`);
a query's phases, selection, expansion with rollout and backup, are the kernels of
`raqmdp.tree.search_phases`, and `search_k` here is their loop. `search` validates a
sample and runs it; `run_search` is the planner's unchecked entry point.
"""

from __future__ import annotations

import math

import numpy as np

from ..params import KernelParams
from .jit import BIG, kernel
from .road import LANE_FROM, N_COLUMNS, SINGLE_LANE, Road, lane_rows
from .search_phases import always_offered_k, backup_k, expand_k, offered_k, select_k
from .tree_arrays import UNTRIED, Queries, Root, Scene, TreeBuffers, init_node_k

__all__ = ["Queries", "Root", "Scene", "TreeBuffers", "run_search", "search"]


# Without numba's reference counting (_nrt=False): every read of an array field of a
# NamedTuple argument is a new reference, so the phases inlined into the query loop paid
# an incref/decref call pair (an atomic add each) per field and query: 2-3x slower,
# measured. The kernel allocates nothing, and the caller holds every array for the call.
@kernel(_nrt=False)
def search_k(tree, tables, root, scene, queries, p, out_q, out_n):
    """Run `queries.n_queries` MCTS queries from `root`; write root Q and visits.

    tree, tables: `TreeBuffers.tree` and `.tables`. queries.forced: the root action of
    each query, or -1 for the kernel's own rule (epsilon-greedy / UCT): a root rule of the
    planner's can drive the root this way. A forced action the road does not offer at the
    root is ignored (the kernel's rule instead): expanding it would start a lane change
    into a lane that does not exist. queries.start_nodes: 0 builds a new tree; n > 0
    continues the tree of n nodes already there (the same root state), so a planner can
    search in rounds. Returns the number of nodes used.

    Each query is `select_k`, then `expand_k` if the path ends at an edge not expanded
    yet, then `backup_k` (`raqmdp.tree.search_phases`).
    """
    acts = scene.acts
    n_act = acts.shape[0]
    always, others = always_offered_k(acts)
    depth = queries.depth
    horizon = depth + int(p.terminal_steps)  # the rollout's end: the terminal value past depth
    zero = np.uint64(0)
    if queries.start_nodes == 0:
        offered = offered_k(
            acts, always, others, root.x, root.v, root.lane, root.remaining, scene.road, p
        )
        ev = (root.x, root.v, root.a, root.lane, root.target, root.remaining)
        init_node_k(tree, zero, offered, False, 0.0, ev)
        tree.values[zero].value = -UNTRIED
        next_free = np.uint64(1)
    else:
        next_free = np.uint64(queries.start_nodes)
    n_queries = queries.n_queries if depth >= 1 else 0
    for q in range(n_queries):
        plen, nxt, d = select_k(tree, queries.forced[q], queries.uniforms[q], n_act, depth, p)
        if nxt == zero:
            nxt = next_free
            next_free += np.uint64(1)
            expand_k(tree, scene, plen, d, nxt, horizon, always, others, p)
        backup_k(tree, tables, plen, nxt, p)
    for a in range(n_act):
        ua = np.uint64(a)
        out_n[a] = tree.links[zero].edge_visits[ua]
        out_q[a] = tree.values[zero].q[ua] if out_n[a] > 0 else np.nan
    return int(next_free)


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
        or buffers.max_depth < depth
    ):
        buffers = TreeBuffers(n_queries, len(acts), depth)
    for value, name in ((ego_x, "ego_x"), (ego_v, "ego_v"), (ego_a, "ego_a")):
        if not math.isfinite(value):
            raise ValueError(f"{name} must be finite, got {value!r}")
    if not 0 <= ego_lane < road.n_lanes:
        raise ValueError(f"ego_lane = {ego_lane}: the road has lanes 0..{road.n_lanes - 1}")
    out_q = np.empty(len(acts))
    out_n = np.empty(len(acts), dtype=np.int64)
    root = Root(
        float(ego_x),
        float(ego_v),
        float(ego_a),
        int(ego_lane),
        int(ego_lane if ego_target is None else ego_target),
        int(ego_remaining),
    )
    scene = Scene(objs, lane_start, road.array(), acts, float(ego_length))
    queries = Queries(int(depth), int(n_queries), uniforms, buffers.no_forcing(n_queries), 0)
    used = run_search(buffers, root, scene, queries, params, out_q, out_n)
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
    buffers: TreeBuffers,
    root: Root,
    scene: Scene,
    queries: Queries,
    params: KernelParams,
    out_q: np.ndarray,
    out_n: np.ndarray,
) -> int:
    """`search_k` on the arrays of `buffers`, without checks (the planner's hot path).

    scene.objs, scene.lane_start: `raqmdp.tree.road.lane_rows`; scene.road: `Road.array()`.
    queries.forced: root action per query (-1: the kernel's rule), or None: none forced.
    queries.start_nodes: continue a tree of that many nodes (the previous call's return
    value). Returns the nodes in the tree after the call.
    """
    if scene.acts.shape[0] > buffers.n_actions:  # the UCT argmax covers n_actions only
        raise ValueError(
            f"{scene.acts.shape[0]} actions, but the tree buffers hold {buffers.n_actions}"
        )
    if queries.forced is None:
        queries = queries._replace(forced=buffers.no_forcing(queries.n_queries))
    return int(search_k(buffers.tree, buffers.tables, root, scene, queries, params, out_q, out_n))
