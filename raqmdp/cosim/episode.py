"""One episode: SUMO truth -> perception -> behavior planner (2 Hz) -> motion planner
(20 Hz) -> libsumo, with the per-step trace and the episode's metrics.

Randomness: `SeedSequence(seed)` spawns the episode's streams (raqmdp.perception:
perception, planner, SUMO), so the same scenario, configuration and seed give the same
episode whoever runs it.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass, field, replace


from ..actions import LANE_KEEP_FIVE, Action, HighLevel
from ..baselines import PHANTOM_MODELS, BeliefContext, build_belief
from ..belief import Belief, EgoState, ObjectEstimate
from ..params import CostWeights, IDMParams, PlannerConfig, StopParams
from ..perception import Perception, SensorParams, episode_seed_sequences, perception_rng
from ..perception.sensor import PLANNER_STREAM
from ..planner import RAQMDPPlanner
from ..planners import PlannerContext, planner_spec
from ..unscented import SamplingConfig
from .intention import IntentionConfig, IntentionRuntime
from .metrics import EpisodeMetrics
from .motion import MotionConfig, MotionPlanner
from .scenario import Scenario
from .session import SumoBackend, SumoSession
from .trace import EpisodeTrace

logger = logging.getLogger(__name__)

SUMO_STREAM = 2
DECISION_EVERY = 10  # simulation steps per behavior decision (0.5 s at 0.05 s)
STOPPED_MPS = 0.05
STOPPED_HOLD_S = 1.0
IDM_ACTION = Action(HighLevel.LANE_KEEP, -8.0, 2.0)  # the `idm` policy: IDM unconstrained


@dataclass(frozen=True)
class EpisodeConfig:
    scenario: Scenario
    planner: str = "ra-qmdp"
    planner_config: PlannerConfig = PlannerConfig()
    seed: int = 0
    detection_at_range: float = 0.1  # p(R): the definition of the sensor range R
    keep_trace: bool = False
    idm: IDMParams = IDMParams()
    cost: CostWeights = CostWeights()
    sampling: SamplingConfig = SamplingConfig()
    motion: MotionConfig = MotionConfig()
    stop: StopParams = StopParams()
    phantom: str = "at-range"  # where an undetected stationary object is assumed
    cost_profile: str = ""  # the name of the profile `cost` came from (for the record)
    sumo_args: tuple[str, ...] = ()  # further SUMO options (outputs, devices), appended last
    backend: SumoBackend = SumoBackend()  # how SUMO is reached; the episode is the same
    intention: IntentionConfig = IntentionConfig()  # the merger's (raqmdp.cosim.intention)

    def __post_init__(self) -> None:
        planner_spec(self.planner)  # ValueError says what is allowed
        if not isinstance(self.seed, int) or self.seed < 0:
            raise ValueError(f"seed = {self.seed!r}: must be an integer >= 0")
        if self.phantom not in PHANTOM_MODELS:
            raise ValueError(f"phantom = {self.phantom!r}: must be one of "
                             f"{', '.join(PHANTOM_MODELS)}")


@dataclass
class EpisodeResult:
    status: str  # ok | crashed
    metrics: dict
    decisions_ms: list = field(default_factory=list)
    trace: EpisodeTrace = field(default_factory=EpisodeTrace)
    sumo_version: str = ""
    end_reason: str = ""
    planner_seed: int = 0
    sumo_seed: int = 0


def stream_seeds(seed: int) -> tuple[int, int]:
    """(planner seed, SUMO seed) of an episode."""
    seqs = episode_seed_sequences(seed)
    planner_seed = int(seqs[PLANNER_STREAM].generate_state(1)[0])
    sumo_seed = int(seqs[SUMO_STREAM].generate_state(1)[0] % (2 ** 31 - 1))
    return planner_seed, sumo_seed


def _lead_from_tracks(ego_x: float, tracks, include_merging: bool = False) -> tuple[float, float]:
    """Gap and speed of the nearest tracked vehicle ahead in the EV's lane now.

    include_merging: also a vehicle that will merge into the lane and is ahead of the EV
    (projected to the merge point), the usual virtual lead of a merge. The `idm` policy
    uses it; with a tree planner the behavior planner owns the merge decision, and the
    motion planner guards only the lane as it is.
    """
    gap, speed = math.inf, 0.0
    for t in tracks:
        if t.position_m <= ego_x or t.lane_from_m >= math.inf:
            continue
        if t.position_m < t.lane_from_m and not include_merging:
            continue
        g = t.position_m - t.length_m - ego_x
        if g < gap:
            gap, speed = g, t.speed_mps
    return gap, speed


def _warm_up(config: EpisodeConfig) -> None:
    """Load the compiled kernels before the clock starts (own planner: the episode's
    random stream is untouched), so decision times measure planning, not the cache."""
    planner = RAQMDPPlanner(replace(config.planner_config, queries=50), LANE_KEEP_FIVE,
                            config.idm, config.cost, config.sampling, config.stop)
    planner.decide(Belief(EgoState(0.0, 20.0), (ObjectEstimate("warm-up", 60.0, 0.0),)))


def run_episode(config: EpisodeConfig) -> EpisodeResult:
    scenario, intention = IntentionRuntime.setup(config.scenario, config.seed,
                                                 config.intention)
    sensor = SensorParams(**scenario.sensor)
    planner_seed, sumo_seed = stream_seeds(config.seed)
    interest = {o.id for o in scenario.objects}
    stationary = {o.id for o in scenario.objects if o.role == "stationary-object"}
    merging = scenario.object_with_role("merging-vehicle")
    motion = MotionPlanner(config.idm, config.motion, config.stop)
    spec = planner_spec(config.planner)
    planner = None
    if spec.make is not None:
        # The MCTS baselines are risk-neutral: argmax of the Q mean (alpha = 0). With one
        # sample, as in the paper, alpha could not act anyway; with several (phantom
        # "spread" for MCTS-P1) it must not.
        pc = config.planner_config
        if not spec.risk_averse:
            pc = replace(pc, alpha=0.0, risk="mean-variance")
        planner = spec.make(PlannerContext(replace(pc, seed=planner_seed % (2 ** 63)),
                                           LANE_KEEP_FIVE, config.idm, config.cost,
                                           config.sampling, config.stop))
        _warm_up(config)
    metrics = EpisodeMetrics(step_s=0.05,
                             merge_x_m=scenario.merge.x_m if scenario.merge else None,
                             merging_id=merging.id if merging else None)
    result = EpisodeResult("ok", {}, planner_seed=planner_seed, sumo_seed=sumo_seed)

    with SumoSession(scenario, seed=sumo_seed, extra_args=config.sumo_args,
                     backend=config.backend) as sim:
        result.sumo_version = sim.sumo_version()
        for _ in range(400):
            if sim.ego_present():
                break
            sim.step()
        sim.take_control_of_ego()
        metrics.step_s = sim.step_s
        perception = Perception(sensor, perception_rng(config.seed), interest)
        start_s = sim.time_s
        accel = 0.0  # effective EV acceleration of the last step
        action = IDM_ACTION
        decision = None
        stopped_since = None
        step = 0
        while True:
            world = sim.snapshot()
            ego = world.ego
            tracks = perception.observe(world)
            intention.observe(world.time_s, ego.position_m, ego.speed_mps, tracks)
            if config.keep_trace:
                result.trace.add_vehicles(world, tracks)
            for obj_id in stationary:
                if perception.detected(obj_id):
                    obj = world.other(obj_id)
                    gap = obj.position_m - obj.length_m - ego.position_m if obj else math.nan
                    metrics.on_detection(world.time_s, gap)
            if step % DECISION_EVERY == 0:
                if planner is not None:
                    context = BeliefContext(
                        sensor_range_m=sensor.range_m,
                        detection_at_range=config.detection_at_range,
                        phantom=config.phantom,
                        detection_width_m=sensor.detection_width_m,
                        undetected_stationary=tuple(
                            i for i in perception.undetected_objects_of_interest()
                            if i in stationary))
                    belief = build_belief(spec.belief,
                                          EgoState(ego.position_m, ego.speed_mps, accel),
                                          tracks, context, truth=world,
                                          objects_of_interest=interest)
                    belief = intention.cross(belief, spec.belief)
                    decision = planner.decide(belief)
                    action = decision.action
                    result.decisions_ms.append(decision.planning_ms)
                    if config.keep_trace:
                        result.trace.add_decision(world.time_s, decision, LANE_KEEP_FIVE.labels)
                metrics.on_decision(accel)
            gap, lead_speed = _lead_from_tracks(ego.position_m, tracks,
                                                include_merging=planner is None)
            command = motion.command(action, ego.speed_mps, accel, gap, lead_speed)
            v_next = sim.apply_ego_acceleration(command)
            accel = (v_next - ego.speed_mps) / sim.step_s
            sim.step()
            step += 1
            if not sim.ego_present():
                result.end_reason = "ego left the network"
                break
            after = sim.snapshot()
            true_gap = metrics.on_step(after, accel)
            intention.on_step(after)
            if config.keep_trace:
                result.trace.add_step(after, accel, action, gap, lead_speed, true_gap,
                                      decision if step % DECISION_EVERY == 1 else None,
                                      _merging_columns(after, merging.id, tracks)
                                      if merging is not None else None)
            if sim.colliding_with_ego():
                metrics.crashed = True
            if metrics.crashed:
                result.status = "ok"  # a collision ends a finished episode: metrics.crashed
                result.end_reason = "collision"
                break
            elapsed = after.time_s - start_s
            if elapsed >= scenario.episode.max_time_s:
                result.end_reason = "time limit"
                break
            if stationary and all(perception.detected(i) for i in stationary):
                if after.ego.speed_mps < STOPPED_MPS:
                    stopped_since = stopped_since if stopped_since is not None else after.time_s
                    if after.time_s - stopped_since >= STOPPED_HOLD_S:
                        result.end_reason = "stopped behind the object"
                        break
                else:
                    stopped_since = None
            if metrics.merged and scenario.episode.end_after_merge_s is not None:
                last = max(metrics.ev_merge_s, metrics.mv_merge_s)
                if after.time_s - last >= scenario.episode.end_after_merge_s:
                    result.end_reason = "after the merge"
                    break
    result.metrics = metrics.summary()
    result.metrics["end_reason"] = result.end_reason
    result.metrics.update(intention.columns())
    return result


def _merging_columns(world, merging_id: str, tracks) -> dict:
    """The merging vehicle in the trace: its true speed, the tracker's estimate and its
    std (sigma_N), and the signed gap from the EV's front to its rear (> 0: MV ahead)."""
    mv = world.other(merging_id)
    track = next((t for t in tracks if t.id == merging_id), None)
    return {
        "mv_speed_mps": mv.speed_mps if mv else None,
        "mv_speed_estimate_mps": track.speed_mps if track else None,
        "mv_speed_std_mps": math.sqrt(track.speed_var_mps2) if track else None,
        "mv_gap_m": mv.position_m - mv.length_m - world.ego.position_m if mv else None,
    }
