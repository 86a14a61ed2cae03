"""Evaluate simple policies through the Gymnasium environment, one table row per episode.

    python examples/gym_policies.py [--scenario highway-ramp] [--seeds 0 1 2]
                                    [--out gym_policies.csv]

Policies: `random` (uniform over the scenario's actions, its own seeded generator) and
`constant-<i>` for every action index i. Each episode's row is the `raqmdp run` row
(`runners.sweeps.episodes.row_of` on the environment's final `episode_result`), with the
policy's name in the planner column and the return (sum of rewards) in `gym_return`,
appended through the project's episode table writer (`runners.sweeps.table.EpisodeTable`).
Run from the repository root (it imports runners/).
"""

from __future__ import annotations

import argparse
import hashlib
import sys
from pathlib import Path

import gymnasium as gym
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import raqmdp.envs  # noqa: E402  (registers the ids)
from runners.sweeps.episodes import prepare_episode, row_of  # noqa: E402
from runners.sweeps.grid_file import episode_key  # noqa: E402
from runners.sweeps.scenarios import identify  # noqa: E402
from runners.sweeps.table import EpisodeTable, provenance  # noqa: E402


def random_policy(seed: int):
    rng = np.random.default_rng(seed)
    return lambda obs, n: int(rng.integers(n))


def constant_policy(index: int):
    return lambda obs, n: index


def evaluate(scenario: str, seed: int, name: str, policy) -> dict:
    """One episode of `policy` on `scenario`; its table row."""
    config = {"scenario": scenario, "planner": "ra-qmdp", "seed": seed}  # the belief kind
    given, episode, paths = prepare_episode(config)
    env = gym.make(raqmdp.envs.env_id(scenario), episode=episode)
    obs, _ = env.reset(seed=seed)
    total = 0.0
    while True:
        obs, reward, terminated, truncated, info = env.step(policy(obs, env.action_space.n))
        total += reward
        if terminated or truncated:
            break
    env.close()
    identity = identify(scenario)
    row = row_of(config, given, episode, info["episode_result"], paths)
    row.update({"planner": f"gym:{name}", "gym_return": round(total, 6),
                "episode_key": hashlib.sha256(
                    f"{episode_key(config, identity.hash)}:{name}".encode()).hexdigest()[:16],
                "scenario_dir": identity.folder, "scenario_hash": identity.hash,
                "status": "ok", "error": ""})
    return row


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", default="highway-ramp")
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    parser.add_argument("--out", default="gym_policies.csv")
    args = parser.parse_args(argv)
    n_actions = gym.make(raqmdp.envs.env_id(args.scenario)).action_space.n
    policies = [("random", random_policy)] + \
        [(f"constant-{i}", (lambda i: lambda seed: constant_policy(i))(i))
         for i in range(n_actions)]
    prov = provenance()
    with EpisodeTable.open(args.out) as table:
        for seed in args.seeds:
            for name, make in policies:
                row = evaluate(args.scenario, seed, name, make(seed))
                row.update({k: v for k, v in prov.items() if row.get(k) in (None, "")})
                table.append(row)
                print(f"{name:12s} seed {seed}: return {row['gym_return']:10.2f}  "
                      f"crashed {row['crashed']}  v_mean {row['v_mean_mps']:.2f} m/s  "
                      f"end: {row['end_reason']}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
