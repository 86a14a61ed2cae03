"""Cost profiles: loaded from the TOML file, validated, and reaching the tree kernel."""

from dataclasses import replace

import numpy as np
import pytest

from raqmdp import Belief, EgoState, ObjectEstimate, PlannerConfig, RAQMDPPlanner
from raqmdp.params import CostWeights
from raqmdp.planning.profiles import DEFAULT_PROFILE, _profile, cost_profile, profile_names
from runners.sweeps.episodes import build_config, config_columns


def test_default_profile_is_the_dataclass_default():
    profile = cost_profile(DEFAULT_PROFILE)
    assert profile.weights == CostWeights()
    assert profile.uct_c == PlannerConfig().uct_c


def test_plain_profile_has_the_independent_models_weights():
    w = cost_profile("plain").weights
    assert (w.speed, w.closeness, w.hard_brake, w.hard_brake_threshold_mps2, w.jerk) == (
        1.0,
        10.0,
        1.0,
        4.0,
        0.01,
    )
    assert w.crash == 100.0 and w.crash_per_mps == pytest.approx(100.0 / 29.17)
    assert cost_profile("plain").uct_c == 3.0


def test_unknown_profile_and_bad_values_are_refused():
    with pytest.raises(ValueError, match="must be one of .*testbed-v1"):
        cost_profile("nope")
    table = {
        k: 1.0
        for k in (
            "speed",
            "closeness",
            "crash",
            "crash_per_mps",
            "hard_brake",
            "hard_brake_threshold_mps2",
            "jerk",
            "lane_change",
            "uct_c",
        )
    }
    with pytest.raises(ValueError, match="'jerk' = -1"):
        _profile("x", {**table, "jerk": -1}, "f.toml")
    with pytest.raises(ValueError, match="unknown key 'jerkk'"):
        _profile("x", {**table, "jerkk": 1}, "f.toml")
    with pytest.raises(ValueError, match="'uct_c' is required"):
        _profile("x", {k: v for k, v in table.items() if k != "uct_c"}, "f.toml")


def _root_q(cost: CostWeights) -> np.ndarray:
    belief = Belief(EgoState(0.0, 20.0), (ObjectEstimate("o", 65.0, 0.0),))
    return RAQMDPPlanner(PlannerConfig(queries=2000, seed=3), cost=cost).decide(belief).q_mean


def test_one_weight_changes_the_trees_q():
    base = _root_q(CostWeights())
    assert np.array_equal(base, _root_q(CostWeights()))  # deterministic
    changed = _root_q(replace(CostWeights(), speed=20.0))
    assert np.all(changed < base - 1.0)  # every path pays the speed term: more cost


def test_config_keys_reach_the_episode_and_its_columns():
    episode = build_config(
        {
            "scenario": "stationary-object",
            "planner": "ra-qmdp",
            "seed": 0,
            "cost_profile": "plain",
            "cost_jerk": 0.5,
            "backup": "mean",
            "phantom": "spread",
        }
    )
    plain = cost_profile("plain")
    assert episode.cost == replace(plain.weights, jerk=0.5)
    assert episode.planner_config.uct_c == plain.uct_c  # the profile's C
    assert episode.planner_config.backup == "mean" and episode.phantom == "spread"
    cols = config_columns(episode)
    assert cols["cost_profile"] == "plain" and cols["cost_jerk"] == 0.5
    assert cols["cost_speed"] == 1.0 and cols["uct_c"] == 3.0 and cols["phantom"] == "spread"
    explicit = build_config(
        {
            "scenario": "stationary-object",
            "planner": "ra-qmdp",
            "seed": 0,
            "cost_profile": "plain",
            "uct_c": 7.0,
        }
    )
    assert explicit.planner_config.uct_c == 7.0


def test_every_profile_builds_a_planner_that_decides():
    for name in profile_names():
        p = cost_profile(name)
        planner = RAQMDPPlanner(PlannerConfig(uct_c=p.uct_c, queries=50, seed=0), cost=p.weights)
        assert planner.cost == p.weights
        decision = planner.decide(Belief(EgoState(0.0, 20.0, 0.0), ()))
        assert 0 <= decision.action_index < len(planner.actions)
        assert np.isfinite(decision.score[decision.action_index])
        assert decision.visits.sum() == 50
