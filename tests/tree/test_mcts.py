"""The tree search against exhaustive search and an independent cost reference."""

import itertools
import math

import numpy as np
import pytest

from raqmdp import LANE_KEEP_FIVE, CostWeights, IDMParams, PlannerConfig
from raqmdp.actions import LANE_CHANGE_SEVEN
from raqmdp.params import StopParams, kernel_params
from raqmdp.tree import rollout as tree_model
from raqmdp.tree.jit import BIG
from raqmdp.tree.mcts import (
    Queries,
    Root,
    Scene,
    TreeBuffers,
    object_rows,
    run_search,
    search,
    search_k,
)
from raqmdp.tree.road import Road, lane_rows


def step_k(x, v, a_prev, t0, lo, hi, objs, ego_len, p):
    """The tree's step for a LaneKeep interval on one lane: (x1, v1, a_eff, cost, crashed)."""
    rows, start = lane_rows(object_rows(objs), 1)
    out = tree_model.step_k(x, v, a_prev, 0, 0, 0, t0, lo, hi, 0, 0, rows, start, ego_len, p)
    return out[0], out[1], out[2], out[6], out[7]


def rollout_k(x, v, a_prev, d0, depth, objs, ego_len, p):
    rows, start = lane_rows(object_rows(objs), 1)
    return tree_model.rollout_k(x, v, a_prev, 0, 0, 0, d0, depth, rows, start, ego_len, p)


BOUNDS = LANE_KEEP_FIVE.bounds()


def reference_step(
    x,
    v,
    a_prev,
    t0,
    lo,
    hi,
    objs,
    ego_len,
    idm=IDMParams(),
    w=CostWeights(),
    dt=0.5,
    stop=StopParams(),
):
    """Plain-Python statement of the model and the cost of CostWeights' docstring."""

    def s_star(v, vl):
        return max(
            idm.s0_m,
            v * idm.rho_s
            + idm.a_max_mps2 * idm.rho_s**2 / 2
            + (v + idm.rho_s * idm.a_max_mps2) ** 2 / (2 * idm.b_safe_mps2)
            - vl**2 / (2 * idm.b_max_mps2),
        )

    # The lead: the nearest object ahead that is in the EV's lane at t0.
    ahead = [
        (o[0] + o[1] * t0 - o[2] - x, o[1])
        for o in objs
        if o[0] + o[1] * t0 >= o[3] and o[0] + o[1] * t0 > x
    ]
    a = idm.a_max_mps2 * (1 - (v / idm.v_desired_mps) ** 4)
    if ahead:
        gap, vl = min(ahead)
        a -= idm.a_max_mps2 * (s_star(v, vl) / max(gap, 1e-3)) ** 2
        a = max(a, -idm.b_max_mps2)
        if vl < stop.stationary_lead_mps and v > 0:  # the comfortable stop
            room = gap - stop.gap_m
            a_stop = -v * v / (2 * room) if room > 0 else -idm.b_max_mps2
            a = max(a, a_stop, -v / stop.taper_s) if a_stop >= -idm.b_safe_mps2 else min(a, a_stop)
    a = min(hi, max(lo, max(a, -idm.b_max_mps2)))
    if v + a * dt >= 0:
        x1, v1, ae = x + v * dt + a * dt * dt / 2, v + a * dt, a
    else:
        x1, v1, ae = x + v * v / (-2 * a), 0.0, -v / dt
    cost = w.speed * ((idm.v_desired_mps - v1) / idm.v_desired_mps) ** 2
    cost += w.hard_brake * max(0.0, -ae - w.hard_brake_threshold_mps2) ** 2
    cost += w.jerk * ((ae - a_prev) / dt) ** 2
    crashed = False
    for pos, vj, lj, lane_from in objs:
        if lane_from >= BIG or pos + vj * (t0 + dt) < lane_from:
            continue
        d1 = pos + vj * (t0 + dt) - x1
        d0 = pos + vj * t0 - x
        hit = -ego_len < d1 < lj or (
            pos + vj * t0 >= lane_from
            and ((d0 >= lj and d1 <= -ego_len) or (d0 <= -ego_len and d1 >= lj))
        )
        if hit:
            crashed = True
            cost += w.crash + w.crash_per_mps * abs(v1 - vj)
        elif d1 > 0:
            cost += w.closeness * max(0.0, 1 - (d1 - lj) / s_star(v1, vj)) ** 2
        else:
            cost += w.closeness * max(0.0, 1 - (-d1 - ego_len) / s_star(vj, v1)) ** 2
    return x1, v1, ae, cost, crashed


CASES = [
    (0.0, 29.17, 0.0, 0.0, np.zeros((0, 4))),
    (0.0, 25.0, 1.0, 1.0, np.array([[70.0, 0.0, 5.0, -BIG]])),
    (10.0, 20.0, -1.0, 0.5, np.array([[14.0, 22.0, 5.0, 60.0], [300.0, 10.0, 5.0, -BIG]])),
    (0.0, 3.0, -2.0, 0.0, np.array([[8.0, 0.0, 5.0, -BIG]])),  # stops within the step
    (0.0, 29.0, 0.0, 0.0, np.array([[20.0, 0.0, 5.0, -BIG]])),  # crash / jump-over
    (0.0, 20.0, 0.0, 0.0, np.array([[-4.0, 30.0, 5.0, -BIG]])),  # hit from behind
]


@pytest.mark.parametrize("case", range(len(CASES)))
@pytest.mark.parametrize("interval", range(len(BOUNDS)))
def test_step_kernel_matches_reference(case, interval):
    x, v, a_prev, t0, objs = CASES[case]
    lo, hi = BOUNDS[interval]
    got = step_k(x, v, a_prev, t0, lo, hi, objs, 5.0, kernel_params())
    want = reference_step(x, v, a_prev, t0, lo, hi, objs, 5.0)
    np.testing.assert_allclose(got[:4], want[:4], rtol=1e-9, atol=1e-9)
    assert got[4] == want[4]


def test_rollout_matches_repeated_reference_steps():
    objs = np.array([[90.0, 5.0, 5.0, -BIG]])
    p = kernel_params()
    x, v, a, total = 0.0, 25.0, 0.5, 0.0
    for d in range(3, 15):
        x, v, a, cost, crashed = reference_step(x, v, a, d * 0.5, -8.0, 0.0, objs, 5.0)
        total -= cost
        if crashed:
            break
    assert rollout_k(0.0, 25.0, 0.5, 3, 15, objs, 5.0, p) == pytest.approx(total, rel=1e-9)
    # Free road: the steady-state shortcut gives the same sum as stepping.
    free = np.zeros((0, 4))
    x, v, a, total = 0.0, 20.0, 0.0, 0.0
    for d in range(0, 15):
        x, v, a, cost, _ = reference_step(x, v, a, d * 0.5, -8.0, 0.0, free, 5.0)
        total -= cost
    assert rollout_k(0.0, 20.0, 0.0, 0, 15, free, 5.0, p) == pytest.approx(total, rel=1e-9)


def exhaustive_first_action_values(x, v, a, objs, depth, bounds=BOUNDS):
    """max over all A^depth sequences of the summed reward, per first action."""
    best = np.full(len(bounds), -np.inf)
    p = kernel_params()
    for seq in itertools.product(range(len(bounds)), repeat=depth):
        xs, vs, as_, total = x, v, a, 0.0
        for d, i in enumerate(seq):
            xs, vs, as_, cost, crashed = step_k(
                xs, vs, as_, d * 0.5, bounds[i, 0], bounds[i, 1], objs, 5.0, p
            )
            total -= cost
            if crashed:
                break
        best[seq[0]] = max(best[seq[0]], total)
    return best


@pytest.mark.parametrize(
    "x, v, objs, depth",
    [
        (0.0, 25.0, np.array([[40.0, 0.0, 5.0, -BIG]]), 4),  # stopped car close: brake hard
        (0.0, 20.0, np.array([[55.0, 10.0, 5.0, -BIG]]), 4),  # slower lead: brake gently
        (0.0, 20.0, np.array([[4.0, 22.0, 5.0, 20.0]]), 4),  # merging car just ahead: yield
        (0.0, 10.0, np.array([[50.0, 10.0, 5.0, -BIG]]), 4),  # lead at the same speed
    ],
)
def test_search_finds_exhaustive_best_first_action(x, v, objs, depth):
    values = exhaustive_first_action_values(x, v, 0.0, objs, depth)
    order = np.sort(values)
    assert order[-1] - order[-2] > 0.02, "the test case must have a unique best action"
    params = kernel_params(planner=PlannerConfig(epsilon=0.0))  # plain UCT, default C
    n = 20_000
    q, visits, _ = search(x, v, 0.0, objs, 5.0, BOUNDS, depth, n, np.ones(n), params)
    best = int(np.argmax(values))
    assert int(np.argmax(visits)) == best
    assert int(np.argmax(q)) == best
    # A mean of returns can never beat the best sequence.
    assert np.all(q <= values + 1e-9)


@pytest.mark.parametrize(
    "bounds",
    [
        np.array([[-8.0, -2.0], [-2.0, 0.0], [0.0, 2.0]]),  # 3 actions
        np.array(
            [
                [-8.0, -4.0],
                [-4.0, -2.0],
                [-2.0, -1.0],
                [-1.0, 0.0],
                [0.0, 1.0],
                [1.0, 2.0],
                [2.0, 3.0],
            ]
        ),  # 7 actions: node records span two cache lines
    ],
)
def test_search_with_other_action_counts_matches_exhaustive(bounds):
    # The node-record layout depends on the number of actions; the search must not.
    x, v, objs, depth = 0.0, 20.0, np.array([[60.0, 10.0, 5.0, -BIG]]), 4
    values = exhaustive_first_action_values(x, v, 0.0, objs, depth, bounds)
    n = 20_000
    q, visits, used = search(
        x,
        v,
        0.0,
        objs,
        5.0,
        bounds,
        depth,
        n,
        np.ones(n),
        kernel_params(planner=PlannerConfig(epsilon=0.0)),
    )
    assert visits.sum() == n and used <= n + 1
    assert int(np.argmax(q)) == int(np.argmax(values))
    assert np.all(q <= values + 1e-9)
    # With every root action refined (epsilon = 1), the max backup on a tree this small
    # finds each first action's best sequence.
    q_all, _, _ = search(
        x,
        v,
        0.0,
        objs,
        5.0,
        bounds,
        depth,
        n,
        np.zeros(n),
        kernel_params(planner=PlannerConfig(epsilon=1.0)),
    )
    np.testing.assert_allclose(q_all, values, rtol=1e-12)


def test_tree_buffers_refuse_trees_beyond_32_bit_node_ids():
    with pytest.raises(ValueError, match="32-bit"):
        TreeBuffers(2**32, 5, 15)  # refused before anything is allocated


@pytest.mark.parametrize("n_actions, line", [(5, 64), (6, 64), (7, 128), (14, 128), (15, 256)])
def test_tree_rows_are_whole_aligned_cache_lines(n_actions, line):
    tree = TreeBuffers(100, n_actions, 15).tree
    assert len(tree.slots) >= n_actions and len(tree.actions) == n_actions
    assert tree.links.dtype.itemsize == tree.values.dtype.itemsize == line
    assert tree.states.dtype.itemsize == 64
    for rows in (tree.links, tree.values, tree.states):
        assert rows.ctypes.data % 64 == 0


def test_the_search_kernel_runs_without_reference_counting():
    # numba's reference counting of the NamedTuples' array fields made the search 2-3x
    # slower (raqmdp.tree.mcts): a refactor must not bring it back
    assert search_k.targetoptions["_nrt"] is False


def test_the_tree_after_a_search_is_consistent():
    objs = np.array([[40.0, 15.0, 5.0, -BIG]])
    n = 3000
    buffers = TreeBuffers(n, 5, 15)
    p = kernel_params(planner=PlannerConfig(epsilon=0.3))
    u = np.random.default_rng(1).random(n)
    _, visits, used = search(0.0, 20.0, 0.0, objs, 5.0, BOUNDS, 15, n, u, p, buffers)
    links = buffers.tree.links[:used]
    assert used == n + 1 and links["visits"][0] == n == visits.sum()
    # every node's visits are its edges' (a node at the horizon or a crash has none)
    np.testing.assert_array_equal(links["visits"], links["edge_visits"].sum(axis=1))
    # the stored UCT choice is a child of the node; an unvisited edge has no child
    rows = np.arange(used)
    np.testing.assert_array_equal(links["best_child"], links["child"][rows, links["best"]])
    assert np.all((links["child"] == 0) == (links["edge_visits"] == 0)[:, :])
    children = links["child"][links["child"] > 0]
    assert sorted(children) == list(range(1, used))  # each node is the child of one edge


def test_the_stored_choice_is_the_uct_argmax_over_every_slot():
    # 7 actions in 14 slots: the backup's argmax runs over the 7 actions only, and must
    # choose as the argmax over the whole row would (the lowest index of the best)
    rng = np.random.default_rng(5)
    lanes = np.arange(18) % 3
    x = 1000.0 + rng.uniform(-100.0, 200.0, 18)
    objs = np.column_stack([x, rng.uniform(18.0, 28.0, 18), np.full(18, 5.0), -BIG + 0 * x, lanes])
    objs = objs[(lanes != 1) | (np.abs(x - 1000.0) > 10.0)]
    n = 4000
    buffers = TreeBuffers(n, len(LANE_CHANGE_SEVEN), 15)
    p = kernel_params(planner=PlannerConfig(epsilon=0.3))
    u = rng.random(n)
    args = (1000.0, 25.0, 0.0, objs, 5.0, LANE_CHANGE_SEVEN, 15, n, u, p, buffers)
    _, _, used = search(*args, road=Road.straight(3), ego_lane=1)
    links, values = buffers.tree.links[:used], buffers.tree.values[:used]
    seen = links["visits"] > 0
    n_s = links["visits"][seen].astype(np.float64)
    n_a = links["edge_visits"][seen].astype(np.float64)
    inv = np.where(n_a > 0, 1.0 / np.sqrt(np.maximum(n_a, 1.0)), 0.0)
    scores = values["q"][seen] + (p.uct_c * np.sqrt(np.log(n_s)))[:, None] * inv
    assert scores.shape[1] == 14 and seen.sum() > 1000
    np.testing.assert_array_equal(links["best"][seen], np.argmax(scores, axis=1))


def test_run_search_refuses_more_actions_than_its_buffers_hold():
    buffers = TreeBuffers(10, 5, 15)
    objs, start = lane_rows(np.zeros((0, 5)), 1)
    scene = Scene(objs, start, Road().array(), LANE_CHANGE_SEVEN.table(), 5.0)
    queries = Queries(15, 10, np.zeros(10), None, 0)
    root = Root(0.0, 20.0, 0.0, 0, 0, 0)
    out_q, out_n = np.empty(7), np.empty(7, dtype=np.int64)
    with pytest.raises(ValueError, match="7 actions, but the tree buffers hold 5"):
        run_search(buffers, root, scene, queries, kernel_params(), out_q, out_n)


def test_epsilon_one_spreads_root_visits_epsilon_zero_concentrates():
    objs = np.array([[70.0, 0.0, 5.0, -BIG]])
    n = 10_000
    u = np.random.default_rng(3).random(n)
    _, even, _ = search(
        0.0,
        25.0,
        0.0,
        objs,
        5.0,
        BOUNDS,
        15,
        n,
        u,
        kernel_params(planner=PlannerConfig(epsilon=1.0)),
    )
    assert even.max() - even.min() <= 1 and even.sum() == n
    _, greedy, _ = search(
        0.0,
        25.0,
        0.0,
        objs,
        5.0,
        BOUNDS,
        15,
        n,
        u,
        kernel_params(planner=PlannerConfig(epsilon=0.0)),
    )
    assert greedy.max() > 0.5 * n and greedy.min() < 0.05 * n


def test_same_draws_same_tree():
    objs = np.array([[3.0, 21.0, 5.0, 100.0]])
    u = np.random.default_rng(7).random(5000)
    p = kernel_params(planner=PlannerConfig(epsilon=0.3))
    a = search(0.0, 20.0, 0.0, objs, 5.0, BOUNDS, 15, 5000, u, p)
    buffers = TreeBuffers(5000, 5, 15)
    search(0.0, 29.0, 0.0, np.zeros((0, 4)), 5.0, BOUNDS, 15, 5000, u, p, buffers)  # reuse
    b = search(0.0, 20.0, 0.0, objs, 5.0, BOUNDS, 15, 5000, u, p, buffers)
    np.testing.assert_array_equal(a[0], b[0])
    np.testing.assert_array_equal(a[1], b[1])
    assert a[2] == b[2]


def test_search_rejects_bad_input():
    with pytest.raises(ValueError, match="n_queries"):
        search(0.0, 20.0, 0.0, np.zeros((0, 4)), 5.0, BOUNDS, 15, 0, np.ones(1), kernel_params())
    with pytest.raises(ValueError, match="ego_v"):
        search(
            0.0, math.nan, 0.0, np.zeros((0, 4)), 5.0, BOUNDS, 15, 10, np.ones(10), kernel_params()
        )


def test_max_backup_is_stable_in_the_budget_mean_backup_is_not():
    # EV at 30.5 m/s, stationary object 120 m ahead (docs/planner.md): the max backup's Q
    # of braking stays put as the budget grows (it is the value of the best sequence
    # found); the mean backup's wanders with what the frontier of its subtree has seen.
    objs = np.array([[125.0, 0.0, 5.0, -BIG]])
    q_max, q_mean = [], []
    for n in (2_000, 5_000, 20_000):
        u = np.zeros(n)
        q_max.append(
            search(
                0.0,
                30.5,
                0.0,
                objs,
                5.0,
                BOUNDS,
                15,
                n,
                u,
                kernel_params(planner=PlannerConfig(epsilon=1.0)),
            )[0][0]
        )
        q_mean.append(
            search(
                0.0,
                30.5,
                0.0,
                objs,
                5.0,
                BOUNDS,
                15,
                n,
                u,
                kernel_params(planner=PlannerConfig(epsilon=1.0, backup="mean")),
            )[0][0]
        )
    assert np.ptp(q_max) <= 0.01 * abs(q_max[0])
    assert np.ptp(q_mean) > 10.0 * np.ptp(q_max) + 10.0


def test_max_backup_q_is_a_feasible_sequence_value():
    # With the max backup the root Q of each action is the value of a real action
    # sequence: never above the exhaustive best, and equal to it once the tree is full.
    objs = np.array([[60.0, 10.0, 5.0, -BIG]])
    values = exhaustive_first_action_values(0.0, 20.0, 0.0, objs, 3)
    q, _, _ = search(
        0.0,
        20.0,
        0.0,
        objs,
        5.0,
        BOUNDS,
        3,
        5000,
        np.zeros(5000),
        kernel_params(planner=PlannerConfig(epsilon=1.0)),
    )
    np.testing.assert_allclose(q, values, rtol=1e-9, atol=1e-9)


def test_backup_option_validated():
    with pytest.raises(ValueError, match="backup"):
        PlannerConfig(backup="median")
