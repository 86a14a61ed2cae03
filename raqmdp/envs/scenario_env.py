"""`ScenarioEnv`: a Gymnasium environment over one scenario, driving the episode's
stepping core (`raqmdp.cosim.stepping.Episode`) with the agent's actions.

The agent is the behavior planner: it acts every 0.5 s (DECISION_EVERY simulation steps)
with an index into the episode's `ActionSpace` (the scenario's high-level actions); the
motion planner executes it at 20 Hz, as for every planner. Observation: `observation`
(the sensor model's tracks; SUMO's truth only with truth=True). Reward: minus the
planner's step cost over the interval (`reward`). The episode ends as `raqmdp run`'s
does: terminated by a collision or the scenario kind's end rule, truncated by the time
limit (or the ego leaving the network). The final step's info holds the episode's metrics
(`info["metrics"]`: the row's metric columns) and its `EpisodeResult`
(`info["episode_result"]`, from which `runners.sweeps.episodes.row_of` makes the table
row). `reset(seed=s)` runs the episode of seed s (the same streams as `raqmdp run --seed
s`); reset() without a seed draws the next seed from the environment's generator.
"""

from __future__ import annotations

from dataclasses import replace

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from ..cosim.decision_point import DecisionPoint
from ..cosim.episode import EpisodeConfig
from ..cosim.episode_config import episode_actions
from ..cosim.scenario import load_scenario
from ..cosim.stepping import Episode
from ..params import kernel_params
from ..planning.belief import EgoState
from ..planning.planner import Decision
from ..planning.registry import planner_spec
from . import observation
from .reward import interval_cost

MAX_SEED = 2**31 - 1
TRUNCATING = ("time limit", "ego left the network")  # end reasons that truncate


class ScenarioEnv(gym.Env):
    """scenario: a scenario name or folder (ignored when `episode` is given).
    episode: the whole episode config (planner kind for the belief, planner settings, cost
    weights, sensor overrides; its seed is replaced at reset). n_tracks: K, rows of the
    observation's track table. truth: observe SUMO's truth instead of the tracks.
    expose_belief: put the planner's belief in info["belief"] (for a planner as agent)."""

    metadata = {"render_modes": []}

    def __init__(
        self,
        scenario: str = "highway-ramp",
        episode: EpisodeConfig | None = None,
        n_tracks: int = 8,
        truth: bool = False,
        expose_belief: bool = False,
    ):
        if not isinstance(n_tracks, int) or n_tracks < 1:
            raise ValueError(f"n_tracks = {n_tracks!r}: must be an integer >= 1")
        config = episode if episode is not None else EpisodeConfig(load_scenario(scenario))
        spec = planner_spec(config.planner)
        if spec.make is None:
            raise ValueError(
                f"planner = {config.planner!r}: the environment's agent is the "
                "behavior planner; give a planner with a belief (e.g. ra-qmdp)"
            )
        self.episode_config = config
        self.actions = episode_actions(config)
        self.n_tracks, self.truth, self.expose_belief = n_tracks, truth, expose_belief
        self.action_space = spaces.Discrete(len(self.actions))
        self.observation_space = spaces.Dict(
            {
                "ego": spaces.Box(
                    -observation.BOUND,
                    observation.BOUND,
                    (len(observation.EGO_FIELDS),),
                    np.float32,
                ),
                "tracks": spaces.Box(
                    -observation.BOUND,
                    observation.BOUND,
                    (n_tracks, len(observation.TRACK_FIELDS)),
                    np.float32,
                ),
            }
        )
        self._params = kernel_params(
            config.idm, config.cost, config.planner_config, config.stop, self.actions.lane_change_s
        )
        self._episode: Episode | None = None
        self._point: DecisionPoint | None = None
        self._accel = 0.0  # the last interval's effective acceleration [m/s^2]

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        if seed is None:
            seed = int(self.np_random.integers(MAX_SEED))
        elif not isinstance(seed, (int, np.integer)) or seed < 0:
            raise ValueError(f"seed = {seed!r}: must be an integer >= 0")
        self.close()
        self._episode = Episode(replace(self.episode_config, seed=int(seed)), behavior=True)
        self._point = self._episode.start()
        if self._point is None:
            raise RuntimeError(f"seed {seed}: the episode ended before its first decision")
        self._accel = self._point.ego.accel_mps2
        return self._observe(self._point), self._info(self._point)

    def step(self, action):
        if self._point is None:
            raise RuntimeError("step() needs reset() first, and a new reset() after the end")
        if not self.action_space.contains(action):
            raise ValueError(f"action = {action!r}: must be an integer in [0, {len(self.actions)})")
        episode, point = self._episode, self._point
        assert episode is not None  # reset() opened it with the pending point
        v0 = point.world.ego.speed_mps
        self._point = episode.act(Decision.of_action(self.actions, int(action)))
        world = episode.world
        assert world is not None  # act() stepped it
        lanes = (
            {world.ego.road_lane}
            if episode.change is None
            else {episode.change.from_lane, episode.change.to_lane}
        )
        cost, self._accel = interval_cost(
            self._params,
            v0,
            self._accel,
            world,
            lanes,
            self.episode_config.sampling.ego_length_m,
            episode.change_started,
            bool(episode.metrics.crashed),
        )
        if self._point is not None:
            return self._observe(self._point), -cost, False, False, self._info(self._point)
        result = episode.result
        truncated = result.end_reason in TRUNCATING
        info = {
            "time_s": world.time_s,
            "end_reason": result.end_reason,
            "metrics": dict(result.metrics),
            "episode_result": result,
        }
        return self._observe_end(world), -cost, not truncated, truncated, info

    def _observe(self, point: DecisionPoint) -> dict:
        rows = (
            observation.truth_rows(point.world)
            if self.truth
            else observation.track_rows(point.tracks)
        )
        return observation.encode(point.ego, rows, self.n_tracks)

    def _observe_end(self, world) -> dict:
        """The last observation: the EV at the end, the tracks of the last step."""
        assert self._episode is not None  # step() observes the end before any close()
        ego = EgoState(
            world.ego.position_m, world.ego.speed_mps, self._accel, lane=world.ego.road_lane
        )
        rows = (
            observation.truth_rows(world)
            if self.truth
            else observation.track_rows(self._episode.tracks)
        )
        return observation.encode(ego, rows, self.n_tracks)

    def _info(self, point: DecisionPoint) -> dict:
        info: dict = {"time_s": point.time_s}
        if self.expose_belief:
            info["belief"] = point.belief
        return info

    def close(self) -> None:
        if self._episode is not None:
            self._episode.close()
            self._episode = None
        self._point = None
