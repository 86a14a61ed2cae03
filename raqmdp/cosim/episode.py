"""One episode: SUMO truth -> perception -> behavior planner (2 Hz) -> motion planner
(20 Hz) -> libsumo, with the per-step trace and the episode's metrics.

`run_episode` drives the stepping core (`raqmdp.cosim.stepping.Episode`) with the
config's planner; `raqmdp.envs` drives the same core with an agent's actions.

Randomness: `SeedSequence(seed)` spawns the episode's streams (raqmdp.perception:
perception, planner, SUMO), so the same scenario, configuration and seed give the same
episode whoever runs it.
"""

from __future__ import annotations

import logging
from dataclasses import replace

from ..actions import LANE_KEEP_FIVE, ActionSpace
from ..planning.belief import Belief, EgoState, ObjectEstimate
from ..planning.planner import Decision, RAQMDPPlanner
from ..planning.registry import BehaviorPlanner, PlannerContext, planner_spec
from .decision_point import DecisionPoint  # noqa: F401 (API)
from .episode_config import (
    EpisodeConfig,
    EpisodeResult,
    episode_actions,
    stream_seeds,
)
from .stepping import DECISION_EVERY, IDM_ACTION, Episode  # noqa: F401 (API)

logger = logging.getLogger(__name__)


_WARMED: set[tuple] = set()  # the warm-up planners' inputs this process has decided with


def _warm_up(config: EpisodeConfig, actions: ActionSpace = LANE_KEEP_FIVE) -> None:
    """Load the compiled kernels before the clock starts (own planner: the episode's
    random stream is untouched), so decision times measure planning, not the cache.
    Once per process and inputs (a sweep's worker runs many episodes of one config):
    the same inputs give the kernels the same argument types, already loaded."""
    inputs = (
        replace(config.planner_config, queries=50),
        actions,
        config.idm,
        config.cost,
        config.sampling,
        config.stop,
    )
    try:
        if inputs in _WARMED:
            return
        hashable = True
    except TypeError:  # an unhashable field: warm up every time
        hashable = False
    planner = RAQMDPPlanner(*inputs)
    planner.decide(Belief(EgoState(0.0, 20.0), (ObjectEstimate("warm-up", 60.0, 0.0),)))
    if hashable:
        _WARMED.add(inputs)


def make_planner(config: EpisodeConfig, warm_up: bool = True) -> BehaviorPlanner | None:
    """The episode's behavior planner, seeded with its planner stream (None: `idm`,
    `sumo`). The MCTS baselines are risk-neutral: argmax of the Q mean (alpha = 0). With
    one sample, as in the paper, alpha could not act anyway; with several (phantom
    "spread" for MCTS-P1) it must not."""
    spec = planner_spec(config.planner)
    if spec.make is None:
        return None
    planner_seed, _ = stream_seeds(config.seed)
    pc = config.planner_config
    if not spec.risk_averse:
        pc = replace(pc, alpha=0.0, risk="mean-variance")
    actions = episode_actions(config)
    planner = spec.make(
        PlannerContext(
            replace(pc, seed=planner_seed % (2**63)),
            actions,
            config.idm,
            config.cost,
            config.sampling,
            config.stop,
        )
    )
    if warm_up:
        _warm_up(config, actions)
    return planner


def run_episode(config: EpisodeConfig) -> EpisodeResult:
    """The episode with the config's planner deciding at every decision point."""
    planner = make_planner(config)
    with Episode(config) as episode:
        point = episode.start()
        while point is not None:
            decision: Decision | None = None
            costs = None
            if planner is not None:
                assert point.belief is not None  # built whenever the config has a planner
                decision = planner.decide(point.belief)
                if config.keep_trace and hasattr(planner, "first_step_costs"):
                    costs = planner.first_step_costs(decision)
            point = episode.act(decision, costs)
    return episode.result
