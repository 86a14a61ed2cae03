"""The three phases of one MCTS query over a `raqmdp.tree.tree_arrays.Tree` (numba kernels).

`select_k` walks from the root along the stored UCT choices to an edge not expanded yet,
the horizon or a crash; `expand_k` adds the node that edge leads to and rolls out from
it; `backup_k` carries the path's value back to the root and stores each node's next
UCT choice. `raqmdp.tree.mcts.search_k` runs them once per query. Node ids and action
slots are unsigned (uint64): numba then emits no negative-index wraparound.

Why the choice is stored: a node's UCT choice, argmax Q(s, a) + C sqrt(log N(s)) /
sqrt(N(s, a)), changes only when a backup passes through the node, so the backup
computes it there (where the out-of-order core overlaps the levels' scores) and a level
of the descent is one dependent read, `best_child`. An untried edge holds Q = UNTRIED
and no visits (1 / sqrt(0) is tabled as 0): its score beats every tried edge, and the
strict > keeps the lowest index first, as "untried first, in index order". At the root,
with probability epsilon, the least-visited offered action is taken instead (decided
live, per query), or the action the caller forces.
"""

from __future__ import annotations

import numpy as np

from .jit import kernel
from .road import HI, KIND, LO, OFFSET, available_k
from .rollout import rollout_k, step_k
from .tree_arrays import UNTRIED, init_node_k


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
def root_action_k(tree, forced, u, n_act, epsilon):
    """The root's action of a query: `forced` if >= 0 and offered at the root, else with
    u < epsilon the least-visited offered action, else the stored UCT choice."""
    links = tree.links[0]
    q = tree.values[0].q
    if forced >= 0 and q[np.uint64(forced)] > -UNTRIED:  # offered only
        return np.uint64(forced)
    if u < epsilon:
        a_sel = np.uint64(0)
        best_n = np.uint32(0xFFFFFFFF)
        for a in range(n_act):
            ua = np.uint64(a)
            n_a = links.edge_visits[ua]
            fewer = n_a < best_n and q[ua] > -UNTRIED  # offered at the root
            best_n = n_a if fewer else best_n
            a_sel = ua if fewer else a_sel
        return a_sel
    return np.uint64(links.best)


@kernel(inline="always")
def select_k(tree, forced, u, n_act, depth, p):
    """Selection: the path from the root into `tree.path_node` / `tree.path_act`.

    Returns (plen, nxt, d): the path's length, the node its last edge leads to (0: not
    expanded yet, `expand_k`'s to add) and the depth of the path's last node. Otherwise
    the path ends at the horizon or at a crash, and nxt's stored value is the leaf's.
    """
    zero = np.uint64(0)
    links = tree.links
    node = zero
    a_sel = root_action_k(tree, forced, u, n_act, p.epsilon)
    nxt = np.uint64(links[zero].child[a_sel])
    d = 0
    plen = 0
    while True:
        tree.path_node[plen] = node
        tree.path_act[plen] = a_sel
        plen += 1
        if nxt == zero:
            break
        d += 1
        # A node at the horizon keeps the terminal value its expansion stored (0 without
        # one, and for a crash): the path's value is that, not 0.
        if d >= depth or links[nxt].terminal != 0:
            break
        node = nxt
        a_sel = np.uint64(links[node].best)
        nxt = np.uint64(links[node].best_child)
    return plen, nxt, d


@kernel(inline="always")
def expand_k(tree, scene, plen, d, new, horizon, always, others, p):
    """Expansion: node `new` at the end of the path's last edge (from its node at depth
    d), its value the rollout's to `horizon` (0 after a crash or at the horizon)."""
    node = tree.path_node[plen - 1]
    a_sel = tree.path_act[plen - 1]
    acts = scene.acts
    s = tree.states[node]
    ev = step_k(
        s.x,
        s.v,
        s.a,
        s.lane,
        s.target,
        s.remaining,
        d * p.dt,
        acts[a_sel, LO],
        acts[a_sel, HI],
        int(acts[a_sel, KIND]) if others else 0,
        int(acts[a_sel, OFFSET]) if others else 0,
        scene.objs,
        scene.lane_start,
        scene.ego_len,
        p,
    )
    x1, v1, a1, l1, g1, r1, cost, crashed = ev
    offered = offered_k(acts, always, others, x1, v1, l1, r1, scene.road, p)
    init_node_k(tree, new, offered, crashed, -cost, (x1, v1, a1, l1, g1, r1))
    tree.links[node].child[a_sel] = new
    leaf = 0.0
    if not crashed and d + 1 < horizon:
        leaf = rollout_k(
            x1, v1, a1, l1, g1, r1, d + 1, horizon, scene.objs, scene.lane_start, scene.ego_len, p
        )
    tree.values[new].value = leaf


@kernel(inline="always")
def backup_k(tree, tables, plen, leaf_node, p):
    """Backup: the value of `leaf_node` (the path's end) up the path; each node's visits,
    Q, value and next UCT choice. Max backup: Q(s, a) = r + gamma V(s'), V(s) = max(V(s),
    Q(s, a)); mean backup: Q(s, a) the mean of the discounted returns through (s, a)."""
    zero = np.uint64(0)
    u32_one = np.uint32(1)
    max_backup = p.max_backup > 0.5
    g = tree.values[leaf_node].value  # a new leaf: its rollout; else its stored value
    below = leaf_node
    for i in range(plen - 1, -1, -1):
        nd = tree.path_node[i]
        a = tree.path_act[i]
        links = tree.links[nd]
        values = tree.values[nd]
        r = tree.values[below].reward
        below = nd
        n_a = links.edge_visits[a] + u32_one
        links.edge_visits[a] = n_a
        if max_backup:
            q_new = r + p.discount * g
            values.q[a] = q_new
            g = max(values.value, q_new)  # a select: the test is unpredictable
            values.value = g
        else:
            g = r + p.discount * g
            q_old = values.q[a] if n_a > u32_one else 0.0  # UNTRIED is no mean
            values.q[a] = q_old + (g - q_old) * tables.inv_n[n_a]
        n_s = links.visits + u32_one
        links.visits = n_s
        bonus = p.uct_c * tables.sqrt_log[n_s]
        choice = zero
        best = values.q[zero] + bonus * tables.inv_sqrt[links.edge_visits[zero]]
        for b in range(1, len(tree.actions)):
            ub = np.uint64(b)
            score = values.q[ub] + bonus * tables.inv_sqrt[links.edge_visits[ub]]
            better = score > best
            best = score if better else best
            choice = ub if better else choice
        links.best = choice
        links.best_child = links.child[choice]
