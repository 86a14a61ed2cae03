"""The search tree as named per-node records, and the named groups of the search's inputs.

A node is a row index (the root is 0; a child index of 0 means "not expanded yet": the
root is nobody's child). The tree is three record arrays with one row per node, each
field named for what it holds (`Tree`). A row of `links` and a row of `values` are one
64-byte line each for up to 6 actions: a level of the descent reads one line and the
backup two per node, so a tree of 10K nodes stays in the core's L2 cache. (One array per
field, a line per field, measured 1.5-3x slower: docs/planner.md.) The fields' offsets
and a row's size are part of the records' numba type, so they compile to constants.

A row has S >= A action slots, S = 6, 14, 30 or 62, so that a row of links (2S + 4
uint32) and of values (S + 2 float64) has the same size, 64, 128, 256 or 512 bytes. A
slot beyond the actions, or an action the road does not offer at the node, holds
q = -UNTRIED and is never chosen. A, the number of actions, reaches the kernels as the
length of the tuple `Tree.actions`: numba unrolls the UCT argmax over the A actions, not
the S slots (5-10% faster than a count known only at run time; over S, 7 actions in 14
slots paid for 7 slots that never win: lanes_following 6.4 -> 4.9 ms). A slot beyond
A holds q = -UNTRIED and never wins the argmax, so the choice is the same. `Tree.slots`
(S zeros) is S as a constant, for the loops over a whole row (`init_node_k`).

The kernels (`raqmdp.tree.search_phases`, `raqmdp.tree.mcts`) take these NamedTuples;
`TreeBuffers` allocates them once per planner and they are reused across decisions.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from .jit import kernel

UNTRIED = 1.0e300  # q of an untried edge: above every UCT score (finite: fastmath)
MAX_SLOTS = 62


def links_dtype(slots: int) -> np.dtype:
    """A node's row read by the descent: its edges' children and visits, its stored UCT
    choice (`best`, an action slot, and `best_child`, that edge's child), its crash flag
    (`terminal`: the edge into it crashed) and its visits N(s)."""
    return np.dtype(
        [
            ("child", np.uint32, (slots,)),  # the node an edge leads to (0: not expanded)
            ("edge_visits", np.uint32, (slots,)),  # N(s, a)
            ("best", np.uint32),
            ("best_child", np.uint32),
            ("terminal", np.uint32),
            ("visits", np.uint32),
        ]
    )


def values_dtype(slots: int) -> np.dtype:
    """A node's row of values: Q(s, a) per edge (UNTRIED untried, -UNTRIED never chosen),
    V(s) (max backup; the rollout's value at a leaf) and the reward of the edge into it."""
    return np.dtype([("q", np.float64, (slots,)), ("value", np.float64), ("reward", np.float64)])


STATE_DTYPE = np.dtype(  # the EV at a node, read only when a child of it is expanded
    {
        "names": ["x", "v", "a", "lane", "target", "remaining"],
        "formats": [np.float64] * 3 + [np.int64] * 3,  # lateral state: raqmdp.tree.road
        "itemsize": 64,  # one line
    }
)


class Tree(NamedTuple):
    """One search tree: three record arrays [M] and the descent's path [depth + 1].

    The stored UCT choice (`links.best`, `links.best_child`) is what a descent reads at
    each level; the backup recomputes it whenever it passes a node
    (`raqmdp.tree.search_phases`).
    """

    links: np.ndarray  # links_dtype(S) [M]
    values: np.ndarray  # values_dtype(S) [M]
    states: np.ndarray  # STATE_DTYPE [M]
    path_node: np.ndarray  # uint64 [depth + 1]: the nodes of the current query's path
    path_act: np.ndarray  # uint64 [depth + 1]: the action taken at each
    slots: tuple  # S zeros: S as part of the type (a compile-time constant)
    actions: tuple  # A zeros: the argmax's length, A <= S, a compile-time constant too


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
    # int64 [n_queries]: root action per query, -1 the kernel's rule; None: none forced
    # (`raqmdp.tree.mcts.run_search` passes the kernel -1 for every query then)
    forced: np.ndarray | None
    start_nodes: int  # 0: a new tree; n > 0: continue the tree of n nodes


@kernel(inline="always")
def init_node_k(tree, node, offered, crashed, reward, ev):
    """Node `node` with every offered action untried, its crash flag, edge reward and EV
    state ev = (x, v, a, lane, target, remaining).

    offered: bit mask of the actions offered here. The value is the caller's to set.
    """
    links = tree.links[node]
    values = tree.values[node]
    for b in range(len(tree.slots)):
        ub = np.uint64(b)
        links.child[ub] = 0
        links.edge_visits[ub] = 0
        values.q[ub] = UNTRIED if (offered >> ub) & np.uint64(1) else -UNTRIED
    links.best = 0
    links.best_child = 0
    links.terminal = 1 if crashed else 0
    links.visits = 0
    values.reward = reward
    state = tree.states[node]
    state.x = ev[0]
    state.v = ev[1]
    state.a = ev[2]
    state.lane = ev[3]
    state.target = ev[4]
    state.remaining = ev[5]


def _aligned(shape, dtype, align: int = 64) -> np.ndarray:
    """A zeroed C-contiguous array whose data starts on an `align`-byte line."""
    dtype = np.dtype(dtype)
    n = int(np.prod(shape))
    raw = np.zeros(n * dtype.itemsize + align, dtype=np.uint8)
    offset = -raw.ctypes.data % align
    return raw[offset : offset + n * dtype.itemsize].view(dtype).reshape(shape)


def slots_for(n_actions: int) -> int:
    """The action slots of a tree of `n_actions` actions: the smallest of 6, 14, 30, 62."""
    slots = 6
    while slots < n_actions:
        slots = 2 * slots + 2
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
        self.tree = Tree(
            links=_aligned((m,), links_dtype(slots)),
            values=_aligned((m,), values_dtype(slots)),
            states=_aligned((m,), STATE_DTYPE),
            path_node=np.zeros(depth + 1, dtype=np.uint64),
            path_act=np.zeros(depth + 1, dtype=np.uint64),
            slots=(0,) * slots,
            actions=(0,) * n_actions,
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
