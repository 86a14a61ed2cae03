"""Sequential Halving at the root (raqmdp/planning/allocation.py, root_rule "halving")."""

import numpy as np
import pytest

from raqmdp import Belief, EgoState, ObjectEstimate, PlannerConfig, RAQMDPPlanner
from raqmdp.actions import LANE_KEEP_FIVE, ActionSpace
from raqmdp.planning.allocation import (
    HALVING,
    HalvingSettings,
    halving_first,
    halving_keep,
    halving_rest,
    halving_sizes,
)

KARNIN = HalvingSettings()  # Karnin's own: equal phases, down to 2 actions
# EV at 20 m/s, a stationary object maybe 60 m ahead (experiment 1's belief): 2 samples
BELIEF = Belief(EgoState(0.0, 20.0), (ObjectEstimate("o", 65.0, 0.0, existence_prob=0.1),))


def test_the_schedule_by_hand():
    assert halving_sizes(5) == [5, 3, 2]  # ceil(log2 5) = 3 phases
    assert halving_sizes(8) == [8, 4, 2] and halving_sizes(7) == [7, 4, 2]
    assert halving_sizes(9) == [9, 5, 3, 2]
    assert halving_sizes(2) == [2] and halving_sizes(1) == [1]
    assert halving_sizes(5, floor=3) == [5, 3] and halving_sizes(5, floor=1) == [5, 3, 2, 1]
    # 5K queries, 5 actions, Karnin's equal phases: 1667 + 1666 + 1667 (leftover last)
    assert halving_first(5_000, 5, KARNIN) == 1_667
    assert halving_rest(5_000 - 1_667, 5, KARNIN) == [(3, 1_666), (2, 1_667)]
    # the chosen settings (first 0.75, floor 3): 3750 over the 5, then 1250 over 3
    assert halving_first(5_000, 5, HALVING) == 3_750
    assert halving_rest(1_250, 5, HALVING) == [(3, 1_250)]
    # phase 1 given half the budget: the rest evenly over the two later phases
    s = HalvingSettings(first=0.5)
    assert halving_first(5_000, 5, s) == 2_500
    assert halving_rest(2_500, 5, s) == [(3, 1_250), (2, 1_250)]
    # 2 actions (or a floor reached): one phase, every query
    assert halving_first(5_000, 2, KARNIN) == 5_000 and halving_first(5_000, 1) == 5_000
    assert halving_rest(100, 2, KARNIN) == [(2, 100)]  # what phase 1 left continues the 2
    assert halving_rest(0, 5, KARNIN) == []
    # mctx's schedule (halve by floor): 5 actions 400 visits each, then 2 the rest
    mctx = HalvingSettings(halve="floor")
    assert halving_sizes(5, halve="floor") == [5, 2, 2]
    assert halving_first(6_000, 5, mctx) == 2_000
    assert halving_rest(4_000, 5, mctx) == [(2, 2_000), (2, 2_000)]


def test_keep_the_better_half_by_score():
    score = np.array([-3.0, -1.0, np.nan, -2.0, -1.0])
    everything = np.ones(5, dtype=bool)
    assert halving_keep(score, everything, 2).tolist() == [False, True, False, False, True]
    assert halving_keep(score, everything, 1, "index").tolist() == [
        False,
        True,
        False,
        False,
        False,
    ]
    assert halving_keep(score, everything, 1, "keep").tolist() == [False, True, False, False, True]
    assert halving_keep(score, everything, 3).tolist() == [False, True, False, True, True]
    # only the kept actions compete; untried (NaN) is never kept
    kept = np.array([True, False, True, True, False])
    assert halving_keep(score, kept, 2).tolist() == [True, False, False, True, False]
    with pytest.raises(ValueError, match="floor"):
        HalvingSettings(floor=0)


def _decide(queries, actions=LANE_KEEP_FIVE, seed=3, halving=HalvingSettings(), **fields):
    """Karnin's settings (first 0, floor 2) unless told: the schedule the tests count."""
    config = PlannerConfig(queries=queries, seed=seed, **fields)
    return RAQMDPPlanner(config, actions, halving=halving).decide(BELIEF)


def test_eliminated_actions_get_no_more_root_visits():
    d = _decide(3_000, root_rule="halving")
    s = len(d.samples)
    assert s == 2 and d.visits.sum() == 3_000
    phase1 = 1_000 // (5 * s)  # 1000 queries of phase 1, 500 per tree, 100 per action
    per_action = d.visits.min(axis=0)
    order = np.argsort(-d.score)
    # the two worst after phase 1 stop at phase 1's visits, in every tree
    out_first = [a for a in range(5) if (d.visits[:, a] == phase1).all()]
    assert len(out_first) == 2
    # the third survives phase 2 (3 actions, 1000 queries: 166-167 more each per tree)
    # and stops there; the last two share phase 3 (500 per tree more each at most)
    out_second = [
        a for a in range(5) if a not in out_first and (d.visits[:, a] <= phase1 + 167).all()
    ]
    assert len(out_second) == 1
    finalists = sorted(set(range(5)) - set(out_first) - set(out_second))
    assert (per_action[finalists] >= phase1 + 166 + 249).all()
    assert d.action_index in finalists and order[0] in finalists


def test_two_actions_is_epsilon_one():
    two = ActionSpace(LANE_KEEP_FIVE.actions[1:3])
    halving = _decide(2_000, two, root_rule="halving")
    eps1 = _decide(2_000, two, epsilon=1.0)
    np.testing.assert_array_equal(halving.visits, eps1.visits)
    np.testing.assert_array_equal(halving.q_samples, eps1.q_samples)
    assert halving.action_index == eps1.action_index


def test_one_action_gets_every_query():
    one = ActionSpace(LANE_KEEP_FIVE.actions[2:3])
    d = _decide(1_000, one, root_rule="halving")
    assert d.action_index == 0 and d.visits.sum() == 1_000


def test_deterministic_with_a_seed_and_survivors_final():
    a = _decide(5_000, root_rule="halving", seed=7)
    b = _decide(5_000, root_rule="halving", seed=7)
    np.testing.assert_array_equal(a.visits, b.visits)
    np.testing.assert_array_equal(a.q_samples, b.q_samples)
    assert a.action_index == b.action_index
    last = _decide(
        5_000,
        root_rule="halving",
        seed=7,
        halving=HalvingSettings(final="survivors", first=0.4, floor=3),
    )
    assert last.visits.sum() == 5_000
    finalists = np.flatnonzero(last.visits.min(axis=0) > last.visits.min(axis=0).min())
    assert last.action_index in finalists


def test_tiny_budgets_search_every_sample():
    # phase 1 gets at least one query per tree, whatever the settings and the split
    from raqmdp.actions import ACTION_SPACES

    for queries in (2, 3, 7, 11):
        for settings in (
            HalvingSettings(),
            HalvingSettings(halve="floor", final="survivors"),
            HALVING,
        ):
            for split in ("even", "adaptive"):
                d = _decide(
                    queries,
                    ACTION_SPACES["lane-change"],
                    halving=settings,
                    root_rule="halving",
                    split=split,
                )
                assert d.visits.sum() == queries and (d.visits.sum(axis=1) >= 1).all()


def test_racing_at_tiny_budgets_searches_every_sample():
    # fewer rounds when queries < rounds x samples: racing's first round tries every tree
    from raqmdp.actions import ACTION_SPACES

    for queries in (2, 3, 7, 11):
        for split in ("even", "adaptive"):
            d = _decide(
                queries, ACTION_SPACES["lane-change"], root_rule="racing", split=split, rounds=8
            )
            assert d.visits.sum() == queries and (d.visits.sum(axis=1) >= 1).all()


def test_halving_is_a_root_rule():
    PlannerConfig(root_rule="halving")
    with pytest.raises(ValueError, match="root_rule"):
        PlannerConfig(root_rule="halfing")


def test_the_chosen_settings_are_the_committed_calibrations():
    # tests/data/halving_calibration.csv: `python -m runners.paper.halving_calibration`
    import pandas as pd

    from runners.paper.halving_calibration import CANDIDATES, OUT, chosen

    table = pd.read_csv(OUT)
    assert len(table) == len(CANDIDATES) and table.chosen.sum() == 1
    assert chosen(table) == HALVING
    assert (table.regret_mean >= table[table.chosen].regret_mean.iloc[0]).all()


def test_the_halves_are_fixed_and_disjoint():
    from runners.paper.allocation_study import halves, load_beliefs

    beliefs = load_beliefs()
    h = halves(beliefs)
    assert h == halves(beliefs) and set(h) == {"tuning", "held-out"}
    assert 0.4 < h.count("held-out") / len(h) < 0.6
