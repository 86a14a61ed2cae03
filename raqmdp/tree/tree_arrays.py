"""The search tree as named arrays, and the named groups of the search's other inputs.

A node is a row index (the root is 0; a child index of 0 means "not expanded yet": the
root is nobody's child). Per-edge arrays are [M, S]: S >= A action slots, S = 8, 16, 32
or 64, so that a node's row of `q` (float64) starts on a 64-byte line and spans whole
lines; a slot beyond the actions, or an action the road does not offer at the node,
holds q = -UNTRIED and is never chosen. S reaches the kernels as the length of the tuple
`Tree.slots`: numba compiles one specialisation per S and unrolls the argmax over the
slots (5-10% faster than a count known only at run time).

The kernels (`raqmdp.tree.search_phases`, `raqmdp.tree.mcts`) take these NamedTuples;
`TreeBuffers` allocates them once per planner and they are reused across decisions.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from .jit import kernel

UNTRIED = 1.0e300  # q of an untried edge: above every UCT score (finite: fastmath)
MAX_SLOTS = 64


class Tree(NamedTuple):
    """One search tree: per-edge [M, S], per-node [M], and the descent's path [depth + 1].

    The stored UCT choice (`best`, `best_child`) is what a descent reads at each level;
    the backup recomputes it whenever it passes a node (`raqmdp.tree.search_phases`).
    The EV state at a node (ev_*) is read only when a child of the node is expanded.
    """

    child: np.ndarray  # uint32 [M, S]: the node an edge leads to (0: not expanded)
    edge_visits: np.ndarray  # uint32 [M, S]: N(s, a)
    q: np.ndarray  # float64 [M, S]: Q(s, a); UNTRIED untried, -UNTRIED never chosen
    visits: np.ndarray  # uint32 [M]: N(s)
    best: np.ndarray  # uint32 [M]: the stored UCT choice (an action slot)
    best_child: np.ndarray  # uint32 [M]: child[node, best[node]]
    terminal: np.ndarray  # uint8 [M]: 1 if the edge into the node crashed
    value: np.ndarray  # float64 [M]: V(s) (max backup) or the leaf's rollout value
    reward: np.ndarray  # float64 [M]: the reward (minus the cost) of the edge into it
    ev_x: np.ndarray  # float64 [M]: the EV's position at the node [m]
    ev_v: np.ndarray  # float64 [M]: speed [m/s]
    ev_a: np.ndarray  # float64 [M]: acceleration [m/s^2]
    ev_lane: np.ndarray  # int64 [M]: lateral state (`raqmdp.tree.road`)
    ev_target: np.ndarray  # int64 [M]
    ev_remaining: np.ndarray  # int64 [M]
    path_node: np.ndarray  # uint64 [depth + 1]: the nodes of the current query's path
    path_act: np.ndarray  # uint64 [depth + 1]: the action taken at each
    slots: tuple  # S zeros: S as part of the type (a compile-time constant)


class UctTables(NamedTuple):
    """Tables indexed by a visit count n in [0, max_queries + 2)."""

    sqrt_log: np.ndarray  # float64: sqrt(log n), 0 for n = 0
    inv_sqrt: np.ndarray  # float64: 1 / sqrt(n), 0 for n = 0 (an untried edge's bonus)
    inv_n: np.ndarray  # float64: 1 / n, 0 for n = 0


class Root(NamedTuple):
    """The EV's state at the root (`raqmdp.tree.road` for the lateral state)."""

    x: float
    v: float
    a: float
    lane: int
    target: int
    remaining: int


class Scene(NamedTuple):
    """What the model reads: a sample's objects, the road and the actions."""

    objs: np.ndarray  # float64 [K, 5] sorted by lane (`raqmdp.tree.road.lane_rows`)
    lane_start: np.ndarray  # int64 [L + 1]
    road: np.ndarray  # float64 [L + 1, 2] (`Road.array()`)
    acts: np.ndarray  # float64 [A, 4] (`ActionSpace.table`)
    ego_len: float  # [m]


class Queries(NamedTuple):
    """What one search call runs: how many queries, how deep, from which tree."""

    depth: int
    n_queries: int
    uniforms: np.ndarray  # float64 [n_queries] in [0, 1): the epsilon-greedy draws
    forced: np.ndarray  # int64 [n_queries]: root action per query, -1 the kernel's rule
    start_nodes: int  # 0: a new tree; n > 0: continue the tree of n nodes


@kernel(inline="always")
def init_node_k(tree, node, offered, crashed, reward, ev):
    """Node `node` with every offered action untried, its crash flag, edge reward and EV
    state ev = (x, v, a, lane, target, remaining).

    offered: bit mask of the actions offered here. The value is the caller's to set.
    """
    for b in range(len(tree.slots)):
        ub = np.uint64(b)
        tree.child[node, ub] = 0
        tree.edge_visits[node, ub] = 0
        tree.q[node, ub] = UNTRIED if (offered >> ub) & np.uint64(1) else -UNTRIED
    tree.best[node] = 0
    tree.best_child[node] = 0
    tree.terminal[node] = 1 if crashed else 0
    tree.visits[node] = 0
    tree.reward[node] = reward
    tree.ev_x[node] = ev[0]
    tree.ev_v[node] = ev[1]
    tree.ev_a[node] = ev[2]
    tree.ev_lane[node] = ev[3]
    tree.ev_target[node] = ev[4]
    tree.ev_remaining[node] = ev[5]


def _aligned(shape, dtype, align: int = 64) -> np.ndarray:
    """A zeroed C-contiguous array whose data starts on an `align`-byte line."""
    dtype = np.dtype(dtype)
    n = int(np.prod(shape))
    raw = np.zeros(n * dtype.itemsize + align, dtype=np.uint8)
    offset = -raw.ctypes.data % align
    return raw[offset : offset + n * dtype.itemsize].view(dtype).reshape(shape)


def slots_for(n_actions: int) -> int:
    """The action slots of a tree of `n_actions` actions: the smallest of 8, 16, 32, 64."""
    slots = 8
    while slots < n_actions:
        slots *= 2
    if slots > MAX_SLOTS:
        raise ValueError(f"{n_actions} actions: the tree holds at most {MAX_SLOTS}")
    return slots


class TreeBuffers:
    """The preallocated arrays of one tree (`tree`, `Tree`) and its UCT tables
    (`tables`), for up to `max_queries` queries (one node each, and the root)."""

    def __init__(self, max_queries: int, n_actions: int, depth: int):
        slots = slots_for(n_actions)
        m = max_queries + 2
        if m >= 2**32:
            raise ValueError(f"a tree of {max_queries} queries does not fit 32-bit node ids")
        self.capacity = max_queries
        self.n_actions = n_actions
        per_node = {
            "visits": np.uint32,
            "best": np.uint32,
            "best_child": np.uint32,
            "terminal": np.uint8,
            "value": np.float64,
            "reward": np.float64,
            "ev_x": np.float64,
            "ev_v": np.float64,
            "ev_a": np.float64,
            "ev_lane": np.int64,
            "ev_target": np.int64,
            "ev_remaining": np.int64,
        }
        self.tree = Tree(
            child=_aligned((m, slots), np.uint32),
            edge_visits=_aligned((m, slots), np.uint32),
            q=_aligned((m, slots), np.float64),
            **{name: _aligned((m,), dtype) for name, dtype in per_node.items()},
            path_node=np.zeros(depth + 1, dtype=np.uint64),
            path_act=np.zeros(depth + 1, dtype=np.uint64),
            slots=(0,) * slots,
        )
        self._no_forcing = np.full(max_queries, -1, dtype=np.int64)
        n = np.arange(m, dtype=np.float64)
        with np.errstate(divide="ignore", invalid="ignore"):
            self.tables = UctTables(
                sqrt_log=np.sqrt(np.log(np.maximum(n, 1.0))),
                inv_sqrt=np.where(n > 0, 1.0 / np.sqrt(np.maximum(n, 1.0)), 0.0),
                inv_n=np.where(n > 0, 1.0 / np.maximum(n, 1.0), 0.0),
            )

    @property
    def max_depth(self) -> int:
        """The deepest search these buffers' path holds."""
        return self.tree.path_act.shape[0] - 1

    def no_forcing(self, n: int) -> np.ndarray:
        """int64 [n] of -1: no root action forced (the kernel's own rule for every query)."""
        return self._no_forcing[:n]
