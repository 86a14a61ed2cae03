"""runners.sweeps.warm: a sweep's kernels compiled once per kind before its workers start."""

from __future__ import annotations

import pytest

from runners.sweeps import sweep, warm
from runners.sweeps.episodes import prepare_episode

OBJECT = {"scenario": "stationary-object", "planner": "ra-qmdp", "seed": 0}
YIELD = {"scenario": "highway-ramp", "planner": "mcts-p1", "seed": 0, "actions": "lane-keep-yield"}
LANES = {"scenario": "stationary-object-lanes", "planner": "idm", "seed": 0}  # its default
SIGHT = {"scenario": "hazard-cut-out", "planner": "ra-qmdp", "seed": 0}


def _kind(config: dict) -> str:
    return warm.warm_key(prepare_episode(config)[1])


def test_a_kind_is_the_action_space_and_line_of_sight():
    assert _kind(OBJECT) == "lane-keep"
    assert _kind(YIELD) == "lane-keep-yield"
    assert _kind(LANES) == "lane-change"  # the scenario's default action space
    assert _kind({**LANES, "actions": "lane-change-yield"}) == "lane-change-yield"
    assert _kind(SIGHT) == "lane-keep-sight"  # its sensor looks with line of sight


def test_the_missing_kinds_are_each_kind_once_unstamped_and_of_valid_configs(tmp_path):
    configs = [OBJECT, {**OBJECT, "seed": 1}, {"scenario": "no-such-scenario"}, YIELD, SIGHT]
    todo = warm.missing_kinds(configs, tmp_path)
    assert [k for k, _ in todo] == ["lane-keep", "lane-keep-yield", "lane-keep-sight"]
    for _, config in todo:  # a short RA-QMDP run of the first such episode
        assert config["planner"] == "ra-qmdp" and config["queries"] == warm.WARM_QUERIES
    warm.stamp_path("lane-keep-yield", tmp_path).touch()
    assert [k for k, _ in warm.missing_kinds(configs, tmp_path)] == ["lane-keep", "lane-keep-sight"]


def test_a_warm_up_writes_no_sumo_outputs(tmp_path):
    config = {**OBJECT, "sumo_outputs": "fcd", "sumo_output_dir": str(tmp_path / "out")}
    ((_, warm_config),) = warm.missing_kinds([config], tmp_path)
    assert not set(warm.NOT_FOR_WARMING) & set(warm_config)


def test_the_line_of_sight_kinds_share_a_process_and_the_others_spread():
    todo = [("lane-keep-sight", {}), ("lane-change", {}), ("lane-change-sight", {}), ("x", {})]
    assert [[k for k, _ in g] for g in warm.process_groups(todo, 2)] == [
        ["lane-keep-sight", "lane-change-sight"],
        ["lane-change", "x"],
    ]
    assert [[k for k, _ in g] for g in warm.process_groups(todo[2:], 3)] == [
        ["lane-change-sight"],
        ["x"],
    ]
    (one,) = warm.process_groups(todo, 1)  # one process: every kind in it
    assert sorted(one) == sorted(todo)
    assert warm.process_groups([], 2) == []
    no_sight = [("a", {}), ("b", {}), ("c", {})]
    assert [[k for k, _ in g] for g in warm.process_groups(no_sight, 2)] == [["a", "c"], ["b"]]


def test_a_failed_warm_up_leaves_its_kind_to_the_workers(tmp_path, monkeypatch):
    def fails(episode, decisions=2):
        raise RuntimeError("libsumo went away")

    monkeypatch.setattr(warm, "first_decisions", fails)
    assert warm.warm_kernels([OBJECT], workers=1, folder=tmp_path) == []
    assert not warm.stamp_path("lane-keep", tmp_path).exists()


def test_no_warm_up_where_the_cache_cannot_be_written(tmp_path, monkeypatch):
    ran = []
    monkeypatch.setattr(warm, "first_decisions", lambda episode, decisions=2: ran.append(1))
    blocked = tmp_path / "file"
    blocked.write_text("not a folder")
    assert warm.warm_kernels([OBJECT], workers=2, folder=blocked / "cache") == [] and ran == []


@pytest.mark.sumo
def test_each_kind_is_warmed_once_in_processes_of_its_own(tmp_path):
    configs = [OBJECT, YIELD, {**OBJECT, "seed": 3}]
    assert warm.warm_kernels(configs, workers=2, folder=tmp_path) == [
        "lane-keep",
        "lane-keep-yield",
    ]
    assert warm.stamp_path("lane-keep", tmp_path).exists()
    assert warm.warm_kernels(configs, workers=2, folder=tmp_path) == []  # stamped: nothing runs


@pytest.mark.sumo
def test_the_first_decisions_of_an_episode_and_no_more():
    assert warm.first_decisions(prepare_episode({**OBJECT, "queries": 50})[1], 2) == 2


def test_a_sweep_warms_its_episodes_kinds_only_with_the_projects_episodes(tmp_path, monkeypatch):
    asked = []
    monkeypatch.setattr(sweep, "warm_kernels", lambda configs, n: asked.append(configs) or [])
    fake = "tests.sweep_fixtures:ok_episode"
    configs = [{**OBJECT, "seed": s} for s in range(2)]
    sweep.run_configs(configs, tmp_path / "t.csv", workers=2, episode_fn=fake, progress=False)
    assert asked == [[]]  # a user's episode function: nothing warmed
    executor = sweep._executor(None, 2, 2, [("k0", OBJECT), ("k1", YIELD)], 1)
    assert asked[-1] == [OBJECT, YIELD]
    executor.close()
