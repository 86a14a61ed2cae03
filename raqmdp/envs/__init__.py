"""Gymnasium environments, one per shipped scenario: `raqmdp/<scenario>-v0`
(e.g. `raqmdp/highway-ramp-v0`), registered when this package is imported.

    import gymnasium as gym
    import raqmdp.envs  # registers the ids

    env = gym.make("raqmdp/highway-ramp-v0")
    obs, info = env.reset(seed=3)

Needs the `gym` extra (`pip install -e ".[gym]"`). The environment: `ScenarioEnv`
(observation, reward and ending there); docs/gym.md.
"""

from __future__ import annotations

import importlib.resources

import gymnasium as gym

from .scenario_env import ScenarioEnv

__all__ = ["ENV_IDS", "ScenarioEnv", "env_id"]


def shipped_scenarios() -> tuple[str, ...]:
    """The scenario folders shipped with the package (not $RAQMDP_SCENARIOS_DIR's)."""
    from pathlib import Path

    installed = importlib.resources.files("raqmdp") / "sumo_scenarios"
    library = (
        Path(str(installed))
        if installed.is_dir()
        else Path(__file__).resolve().parents[2] / "sumo_scenarios"
    )
    return tuple(sorted(p.name for p in library.iterdir() if (p / "scenario.toml").is_file()))


def env_id(scenario: str) -> str:
    return f"raqmdp/{scenario}-v0"


ENV_IDS = tuple(env_id(name) for name in shipped_scenarios())
for _name in shipped_scenarios():
    if env_id(_name) not in gym.registry:
        gym.register(
            env_id(_name),
            entry_point="raqmdp.envs.scenario_env:ScenarioEnv",
            kwargs={"scenario": _name},
            disable_env_checker=True,
        )
