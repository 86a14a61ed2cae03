"""raqmdp.envs: the Gymnasium environments over the stepping core.

check_env on every registered id; reset(seed) reproduces the episode; RA-QMDP acting
through the environment gives `raqmdp run`'s row; the observation's layout; the reward is
the cost kernels' sum. SUMO runs in a spawned process per test (libsumo: one per process).
"""

from __future__ import annotations

import math
import multiprocessing
from concurrent.futures import ProcessPoolExecutor
from types import SimpleNamespace

import numpy as np
import pytest
from repo_paths import REPO

gym = pytest.importorskip("gymnasium")


from raqmdp.envs import observation  # noqa: E402
from raqmdp.planning.belief import EgoState  # noqa: E402

TIMING = {"decision_ms_median", "decision_ms_max"}


def _in_process(fn, *args):
    with ProcessPoolExecutor(1, mp_context=multiprocessing.get_context("spawn")) as pool:
        return pool.submit(fn, *args).result(timeout=600)


def _check_all() -> list[str]:
    import warnings

    from gymnasium.utils.env_checker import check_env

    import raqmdp.envs

    checked = []
    for env_id in raqmdp.envs.ENV_IDS:
        env = gym.make(env_id)
        with warnings.catch_warnings():
            warnings.simplefilter("error")  # a checker warning fails the test
            check_env(env.unwrapped, skip_render_check=True)
        env.close()
        checked.append(env_id)
    return checked


def test_every_shipped_scenario_has_an_id():
    import raqmdp.envs
    from raqmdp.cosim.scenario import scenarios_dir

    names = sorted(p.name for p in scenarios_dir().iterdir() if (p / "scenario.toml").is_file())
    assert raqmdp.envs.ENV_IDS == tuple(f"raqmdp/{n}-v0" for n in names)
    assert "raqmdp/highway-ramp-v0" in gym.registry


@pytest.mark.sumo
def test_check_env_passes_for_every_registered_id():
    import raqmdp.envs

    assert _in_process(_check_all) == list(raqmdp.envs.ENV_IDS)


def _episode(env_id: str, seed: int, policy: int | None) -> list:
    import raqmdp.envs  # noqa: F401

    env = gym.make(env_id)
    obs, _ = env.reset(seed=seed)
    out = [obs]
    rng = np.random.default_rng(0)
    while True:
        action = int(rng.integers(env.action_space.n)) if policy is None else policy
        obs, reward, terminated, truncated, info = env.step(action)
        out.append((obs, reward))
        if terminated or truncated:
            env.close()
            return out + [info["metrics"], info["end_reason"], terminated, truncated]


@pytest.mark.sumo
def test_reset_with_a_seed_reproduces_the_episode_and_another_seed_differs():
    def flat(run):
        return [
            np.concatenate([o["ego"].ravel(), o["tracks"].ravel()])
            if isinstance(o, dict)
            else np.concatenate([o[0]["ego"].ravel(), o[0]["tracks"].ravel(), [o[1]]])
            for o in run[:-4]
        ]

    a = _in_process(_episode, "raqmdp/highway-ramp-v0", 4, None)
    b = _in_process(_episode, "raqmdp/highway-ramp-v0", 4, None)
    c = _in_process(_episode, "raqmdp/highway-ramp-v0", 5, None)
    assert len(a) == len(b) and all(np.array_equal(x, y) for x, y in zip(flat(a), flat(b)))
    assert a[-4] == b[-4]
    assert not (len(a) == len(c) and all(np.array_equal(x, y) for x, y in zip(flat(a), flat(c))))
    assert a[-2] != a[-1]  # terminated xor truncated
    assert a[-4]["end_reason"] == a[-3]


def _ra_qmdp_rows(config: dict) -> tuple[dict, dict]:
    """raqmdp run's row, and the row of RA-QMDP acting through the environment."""
    import raqmdp.envs  # noqa: F401
    from raqmdp.cosim.episode import make_planner
    from runners.sweeps.episodes import prepare_episode, row_of, run_episode

    want = run_episode(dict(config))
    given, episode, paths = prepare_episode(dict(config))
    planner = make_planner(episode)
    env = gym.make("raqmdp/" + config["scenario"] + "-v0", episode=episode, expose_belief=True)
    obs, info = env.reset(seed=config["seed"])
    while True:
        action = planner.decide(info["belief"]).action_index
        obs, reward, terminated, truncated, info = env.step(action)
        if terminated or truncated:
            break
    env.close()
    return want, row_of(config, given, episode, info["episode_result"], paths)


@pytest.mark.sumo
@pytest.mark.parametrize(
    "scenario, seed",
    [("highway-ramp", 2), ("stationary-object", 1), ("stationary-object-lanes", 1)],
)
def test_ra_qmdp_through_the_environment_gives_the_run_row(scenario, seed):
    config = {"scenario": scenario, "planner": "ra-qmdp", "seed": seed, "queries": 300, "depth": 8}
    want, got = _in_process(_ra_qmdp_rows, config)
    assert want["decisions"] > 0
    assert {k: v for k, v in got.items() if k not in TIMING} == {
        k: v for k, v in want.items() if k not in TIMING
    }


def test_observation_orders_tracks_by_distance_and_pads_with_zeros():
    ego = EgoState(100.0, 20.0, -1.0, lane=1)
    rows = [(1, 160.0, 18.0, 4.0, 5.0), (0, 90.0, 22.0, 0.0, 4.0), (1, 130.0, 0.0, 0.25, 5.0)]
    obs = observation.encode(ego, rows, n_tracks=4)
    assert obs["ego"].tolist() == [100.0, 20.0, -1.0, 1.0, 1.0]
    assert obs["tracks"][:, 0].tolist() == [1.0, 1.0, 1.0, 0.0]  # existence
    assert obs["tracks"][:, 2].tolist() == [-10.0, 30.0, 60.0, 0.0]  # dx_m, nearest first
    assert obs["tracks"][1, 4] == 0.5 and obs["tracks"][2, 4] == 2.0  # speed std
    assert not obs["tracks"][3].any()
    assert observation.encode(ego, rows, n_tracks=2)["tracks"].shape == (2, 6)


def test_the_reward_is_the_cost_kernels_sum():
    from raqmdp.envs.reward import interval_cost
    from raqmdp.params import kernel_params
    from raqmdp.tree.costs import brake_cost_k, jerk_cost_k, speed_cost_k

    p = kernel_params()
    ego = SimpleNamespace(position_m=100.0, speed_mps=15.0, road_lane=0)
    far = SimpleNamespace(
        position_m=900.0, speed_mps=15.0, length_m=5.0, road_lane=0, road_from_m=-math.inf
    )
    world = SimpleNamespace(ego=ego, others=(far,))
    cost, accel = interval_cost(p, 17.0, 0.0, world, {0}, 5.0, False, False)
    assert accel == pytest.approx(-2.0 / p.dt)
    assert cost == pytest.approx(
        speed_cost_k(15.0, p) + brake_cost_k(accel, p) + jerk_cost_k(accel, 0.0, p)
    )
    near = SimpleNamespace(**{**far.__dict__, "position_m": 104.0})  # overlapping: a crash
    crash, _ = interval_cost(
        p, 17.0, 0.0, SimpleNamespace(ego=ego, others=(near,)), {0}, 5.0, False, False
    )
    assert crash >= cost + p.w_crash
    other_lane, _ = interval_cost(
        p, 17.0, 0.0, SimpleNamespace(ego=ego, others=(near,)), {1}, 5.0, False, False
    )
    assert other_lane == pytest.approx(cost)
    changed, _ = interval_cost(p, 17.0, 0.0, world, {0}, 5.0, True, False)
    assert changed == pytest.approx(cost + p.w_lane_change)


def test_a_planner_without_a_belief_is_refused():
    from raqmdp.cosim.episode import EpisodeConfig
    from raqmdp.cosim.scenario import load_scenario
    from raqmdp.envs import ScenarioEnv

    with pytest.raises(ValueError, match="planner = 'idm'"):
        ScenarioEnv(episode=EpisodeConfig(load_scenario("highway-ramp"), planner="idm"))


def _run_example(out: str) -> int:
    import importlib.util

    path = REPO / "examples" / "gym_policies.py"
    spec = importlib.util.spec_from_file_location("gym_policies", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module.main(["--seeds", "0", "--out", out])


@pytest.mark.sumo
def test_the_example_writes_one_table_row_per_policy_and_seed(tmp_path):
    import pandas as pd

    out = tmp_path / "gym.csv"
    assert _in_process(_run_example, str(out)) == 0
    table = pd.read_csv(out)
    assert list(table["planner"]) == ["gym:random"] + [f"gym:constant-{i}" for i in range(5)]
    assert table["episode_key"].is_unique and (table["status"] == "ok").all()
    assert table["gym_return"].notna().all() and table["v_mean_mps"].notna().all()


def _right_from_the_right_lane() -> list:
    import raqmdp.envs  # noqa: F401

    env = gym.make("raqmdp/highway-ramp-lanes-v0")
    obs, _ = env.reset(seed=0)
    right = next(i for i, a in enumerate(env.unwrapped.actions.actions) if a.lane_offset == -1)
    lanes = [obs["ego"][3]]
    for _ in range(4):
        obs, reward, terminated, truncated, info = env.step(right)
        lanes.append(obs["ego"][3])
        if terminated or truncated:
            break
    env.close()
    return lanes


def test_a_policy_asking_for_a_lane_that_is_not_there_keeps_its_lane():
    """An outside agent may pick LaneChange_R in the right-most lane (the tree never
    offers it): the EV keeps its lane instead of the episode failing."""
    lanes = _in_process(_right_from_the_right_lane)
    assert lanes[0] == 0 and all(lane == 0 for lane in lanes)
