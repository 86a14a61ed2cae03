"""Short real episodes of both experiments (each in its own process: one libsumo each)."""

from __future__ import annotations

import multiprocessing
from concurrent.futures import ProcessPoolExecutor

import pytest

pytestmark = [pytest.mark.sumo, pytest.mark.slow]

E1 = {"scenario": "stationary-object", "epsilon": 1.0}
E2 = {"scenario": "highway-ramp", "alpha": 0.01, "epsilon": 1.0}
CONFIGS = {
    "p0_r40": {**E1, "planner": "mcts-p0", "sensor_range_m": 40.0, "seed": 0},
    "p1_r80": {**E1, "planner": "mcts-p1", "sensor_range_m": 80.0, "seed": 0},
    "ra_r80": {**E1, "planner": "ra-qmdp", "alpha": 0.01, "sensor_range_m": 80.0, "seed": 0},
    **{
        f"ra_a{a}_s{s}": {**E1, "planner": "ra-qmdp", "alpha": a, "sensor_range_m": 60.0, "seed": s}
        for a in (0.0, 0.01)
        for s in (0, 1)
    },
    **{f"e2_{p}": {**E2, "planner": p, "seed": 1} for p in ("mcts-genie", "mcts-noisy", "ra-qmdp")},
    "e2_genie_ahead": {**E2, "planner": "mcts-genie", "seed": 1, "ego_start_offset_m": -10.0},
}


def _run(config):
    from runners.sweeps.episodes import run_episode

    return run_episode(config)


@pytest.fixture(scope="module")
def rows():
    ctx = multiprocessing.get_context("spawn")
    with ProcessPoolExecutor(2, mp_context=ctx, max_tasks_per_child=1) as pool:
        futures = {k: pool.submit(_run, c) for k, c in CONFIGS.items()}
        return {k: f.result(timeout=600) for k, f in futures.items()}


def test_mcts_p0_cannot_stop_with_a_40m_sensor(rows):
    # Physics: braking from 29.17 m/s at 8 m/s^2 needs 53 m > 40 m.
    r = rows["p0_r40"]
    assert r["status"] == "ok" and r["crashed"] is True  # a collision ends a finished episode


@pytest.mark.parametrize("key", ["p1_r80", "ra_r80"])
def test_p1_and_ra_qmdp_stop_behind_the_object_at_80m(rows, key):
    r = rows[key]
    assert r["status"] == "ok" and not r["crashed"]
    assert r["end_reason"] == "stopped behind the object"
    assert r["min_gap_m"] >= 2.0  # s0


def test_alpha_001_drives_slower_than_alpha_0_at_60m(rows):
    slow = sum(rows[f"ra_a0.01_s{s}"]["v_mean_mps"] for s in (0, 1))
    fast = sum(rows[f"ra_a0.0_s{s}"]["v_mean_mps"] for s in (0, 1))
    assert slow < fast


def test_mv_speed_at_merge_independent_of_planner(rows):
    speeds = [
        rows[f"e2_{p}"]["mv_speed_at_merge_mps"] for p in ("mcts-genie", "mcts-noisy", "ra-qmdp")
    ]
    assert max(speeds) - min(speeds) < 1e-6
    assert speeds[0] == pytest.approx(25.46, abs=0.3)  # the paper's MV speed at the merge


def test_paper_realization_noisy_merges_closer_than_genie(rows):
    from raqmdp.cosim.scenario import load_scenario
    from raqmdp.perception import SensorParams, paper_realization_seed

    assert paper_realization_seed(SensorParams(**load_scenario("highway-ramp").sensor)) == 1
    assert rows["e2_mcts-noisy"]["headway_at_merge_s"] < rows["e2_mcts-genie"]["headway_at_merge_s"]


def test_start_offset_variant_moves_the_ego(rows):
    from raqmdp.cosim.scenario import load_scenario
    from raqmdp.cosim.variants import ego_depart_pos, with_ego_start_offset

    base = load_scenario(E2["scenario"])
    moved = with_ego_start_offset(base, -10.0)
    assert ego_depart_pos(moved) == pytest.approx(ego_depart_pos(base) - 10.0)
    assert rows["e2_genie_ahead"]["gap_at_merge_m"] != rows["e2_mcts-genie"]["gap_at_merge_m"]
