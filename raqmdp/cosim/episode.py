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

import numpy as np


from ..actions import ACTION_SPACES, LANE_KEEP_FIVE, Action, ActionSpace, HighLevel
from ..baselines import PHANTOM_MODELS, BeliefContext, build_belief, track_lane
from ..belief import Belief, EgoState, ObjectEstimate
from ..params import CostWeights, IDMParams, PlannerConfig, StopParams
from ..perception import Perception, SensorParams, episode_seed_sequences, perception_rng
from ..perception.sensor import PLANNER_STREAM
from ..planner import RAQMDPPlanner
from ..planners import PlannerContext, planner_spec
from ..road import LEAD_SWITCH
from ..unscented import SamplingConfig
from .intention import IntentionConfig, IntentionRuntime
from .kinds import STOPPED_HOLD_S, STOPPED_MPS  # noqa: F401 (API)
from .metrics import EpisodeMetrics
from .motion import MotionConfig, MotionPlanner
from .occluders import read_occluders
from .scenario import Scenario
from .session import SumoBackend, SumoSession
from .traffic import with_traffic
from .trace import EpisodeTrace

logger = logging.getLogger(__name__)

SUMO_STREAM = 2
DECISION_EVERY = 10  # simulation steps per behavior decision (0.5 s at 0.05 s)
IDM_ACTION = Action(HighLevel.LANE_KEEP, -8.0, 2.0)  # the `idm` policy: IDM unconstrained
TRUTH_RANGE_FACTOR = 2.0  # snapshots hold vehicles within 2 x the tracking range (in x)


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
    actions: str = ""  # the action space, one of ACTION_SPACES; "": the scenario's default
    intention: IntentionConfig = IntentionConfig()  # the merger's (raqmdp.cosim.intention)

    def __post_init__(self) -> None:
        planner_spec(self.planner)  # ValueError says what is allowed
        if self.actions and self.actions not in ACTION_SPACES:
            raise ValueError(f"actions = {self.actions!r}: must be one of "
                             f"{', '.join(ACTION_SPACES)}")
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


def episode_actions(config: EpisodeConfig) -> ActionSpace:
    """The episode's action space: the `actions` key, else the scenario's default."""
    name = config.actions or getattr(config.scenario, "actions", "") or "lane-keep"
    return ACTION_SPACES[name]


def lane_changes_enabled(config: EpisodeConfig) -> bool:
    """Whether SUMO runs with continuous lane changes (`--lanechange.duration`): when the
    episode's or the scenario's action space changes lanes, so that every planner of a
    lane scenario meets the same traffic."""
    scenario_actions = getattr(config.scenario, "actions", "") or "lane-keep"
    return episode_actions(config).changes_lanes or \
        ACTION_SPACES[scenario_actions].changes_lanes


def _lead_from_tracks(ego_x: float, tracks, lanes: tuple[int, ...] | set[int] = (0,),
                      include_merging: bool = False) -> tuple[float, float]:
    """Gap and speed of the nearest tracked vehicle ahead in the lanes the EV occupies.

    include_merging: also a vehicle that will merge into one of them and is ahead of the EV
    (projected to the merge point), the usual virtual lead of a merge. The `idm` policy
    uses it; with a tree planner the behavior planner owns the merge decision, and the
    motion planner guards only the lane as it is.
    """
    gap, speed = math.inf, 0.0
    for t in tracks:
        lane, lane_from = track_lane(t)
        if t.position_m <= ego_x or lane not in lanes:
            continue
        if t.position_m < lane_from and not include_merging:
            continue
        g = t.position_m - t.length_m - ego_x
        if g < gap:
            gap, speed = g, t.speed_mps
    return gap, speed


@dataclass
class _LaneChange:
    """A lane change under way in SUMO: from, to, and when it ends [s]."""

    from_lane: int
    to_lane: int
    end_s: float

    def remaining_steps(self, now_s: float, step_s: float) -> int:
        return max(0, math.ceil((self.end_s - now_s) / step_s - 1e-9))

    def lead_lanes(self, now_s: float, duration_s: float) -> set[int]:
        """Whose lead the motion planner follows: both lanes' nearer one in the first
        LEAD_SWITCH of the change, the target lane's after (as the tree, raqmdp.road)."""
        done = 1.0 - (self.end_s - now_s) / duration_s
        return {self.to_lane} if done >= LEAD_SWITCH else {self.from_lane, self.to_lane}


def _warm_up(config: EpisodeConfig, actions: ActionSpace = LANE_KEEP_FIVE) -> None:
    """Load the compiled kernels before the clock starts (own planner: the episode's
    random stream is untouched), so decision times measure planning, not the cache."""
    planner = RAQMDPPlanner(replace(config.planner_config, queries=50), actions,
                            config.idm, config.cost, config.sampling, config.stop)
    planner.decide(Belief(EgoState(0.0, 20.0), (ObjectEstimate("warm-up", 60.0, 0.0),)))


def run_episode(config: EpisodeConfig) -> EpisodeResult:
    planner_seed, sumo_seed = stream_seeds(config.seed)
    scenario = with_traffic(config.scenario, sumo_seed)  # [traffic]: generated vehicles
    scenario, intention = IntentionRuntime.setup(scenario, config.seed, config.intention)
    sensor = SensorParams(**scenario.sensor)
    interest = {o.id for o in scenario.objects}
    stationary = {o.id for o in scenario.objects if o.role == "stationary-object"}
    merging = scenario.object_with_role("merging-vehicle")
    motion = MotionPlanner(config.idm, config.motion, config.stop)
    spec = planner_spec(config.planner)
    actions = episode_actions(config)
    sumo_args = config.sumo_args
    if lane_changes_enabled(config):
        sumo_args = ("--lanechange.duration", repr(actions.lane_change_s)) + tuple(sumo_args)
    planner = None
    if spec.make is not None:
        # The MCTS baselines are risk-neutral: argmax of the Q mean (alpha = 0). With one
        # sample, as in the paper, alpha could not act anyway; with several (phantom
        # "spread" for MCTS-P1) it must not.
        pc = config.planner_config
        if not spec.risk_averse:
            pc = replace(pc, alpha=0.0, risk="mean-variance")
        planner = spec.make(PlannerContext(replace(pc, seed=planner_seed % (2 ** 63)),
                                           actions, config.idm, config.cost,
                                           config.sampling, config.stop))
        _warm_up(config, actions)
    kind = scenario.kind_rules
    metrics = EpisodeMetrics(step_s=0.05, kind=kind,
                             merge_x_m=scenario.merge.x_m if scenario.merge else None,
                             merging_id=merging.id if merging else None)
    ending = kind.end_condition(scenario)  # the kind's end rule and its state
    result = EpisodeResult("ok", {}, planner_seed=planner_seed, sumo_seed=sumo_seed)

    with SumoSession(scenario, seed=sumo_seed, extra_args=sumo_args,
                     backend=config.backend) as sim:
        result.sumo_version = sim.sumo_version()
        for _ in range(400):
            if sim.ego_present():
                break
            sim.step()
        if spec.sumo_drives:
            sim.let_sumo_drive_ego(config.idm)
        else:
            sim.take_control_of_ego()
        metrics.step_s = sim.step_s
        occluders = read_occluders(scenario.additional) if sensor.line_of_sight else None
        perception = Perception(sensor, perception_rng(config.seed), interest,
                                occluders=occluders)
        road = sim.road()
        change: _LaneChange | None = None  # the lane change under way
        start_s = sim.time_s
        accel = 0.0  # effective EV acceleration of the last step
        action = IDM_ACTION
        decision = None
        after = None
        step = 0
        if math.isfinite(sensor.tracking_range_m):
            sim.truth_range_m = TRUTH_RANGE_FACTOR * sensor.tracking_range_m
        while True:
            world = after if after is not None else sim.snapshot()  # no step in between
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
            if change is not None and world.time_s >= change.end_s - 1e-9:
                change = None
            if step % DECISION_EVERY == 0:
                if planner is not None:
                    ego_state = _ego_state(ego, accel, change, world.time_s,
                                           config.planner_config.step_s)
                    lanes = _planner_lanes(ego_state, road, actions)
                    context = BeliefContext(
                        sensor_range_m=sensor.range_m,
                        detection_at_range=config.detection_at_range,
                        phantom=config.phantom,
                        detection_width_m=sensor.detection_width_m,
                        phantom_lanes=lanes,
                        lanes=None if actions.changes_lanes else
                        tuple(sorted(set(ego_state.lateral[:2]))),
                        road=road,
                        hidden_from_m=_hidden_from(perception, sim.frame, ego, lanes,
                                                   sensor) if sensor.line_of_sight else None)
                    belief = build_belief(spec.belief, ego_state, tracks, context, truth=world,
                                          objects_of_interest=interest)
                    belief = intention.cross(belief, spec.belief)
                    decision = planner.decide(belief)
                    action = decision.action
                    result.decisions_ms.append(decision.planning_ms)
                    if action.lane_offset != 0 and change is None:
                        target = ego_state.lane + action.lane_offset
                        sim.change_ego_lane(target, 2.0 * actions.lane_change_s)
                        change = _LaneChange(ego_state.lane, target,
                                             world.time_s + actions.lane_change_s)
                        metrics.on_lane_change_command(world.time_s, ego_state.lane, target,
                                                       duration_s=actions.lane_change_s)
                    if config.keep_trace:
                        result.trace.add_decision(
                            world.time_s, decision, actions.labels,
                            planner.first_step_costs(decision)
                            if hasattr(planner, "first_step_costs") else None)
                metrics.on_decision(accel)
            occupied = {ego.road_lane} if change is None else \
                change.lead_lanes(world.time_s, actions.lane_change_s)
            gap, lead_speed = _lead_from_tracks(ego.position_m, tracks, occupied,
                                                include_merging=planner is None)
            if not spec.sumo_drives:
                command = motion.command(action, ego.speed_mps, accel, gap, lead_speed)
                v_next = sim.apply_ego_acceleration(command)
                accel = (v_next - ego.speed_mps) / sim.step_s
            sim.step()
            step += 1
            if not sim.ego_present():
                result.end_reason = "ego left the network"
                break
            after = sim.snapshot()
            if spec.sumo_drives:  # SUMO drove: the acceleration it applied
                accel = (after.ego.speed_mps - ego.speed_mps) / sim.step_s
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
            reason = ending.check(after, metrics, perception.detected)
            if reason is not None:
                result.end_reason = reason
                break
    result.metrics = metrics.summary()
    result.metrics["end_reason"] = result.end_reason
    result.metrics.update(intention.columns())
    return result


def _ego_state(ego, accel: float, change: _LaneChange | None, now_s: float,
               step_s: float) -> EgoState:
    """The EV's state for the planner: its lane, or the change under way."""
    if change is not None:
        steps = change.remaining_steps(now_s, step_s)
        if steps > 0:
            return EgoState(ego.position_m, ego.speed_mps, accel, lane=change.from_lane,
                            target_lane=change.to_lane, lane_change_steps=steps)
        return EgoState(ego.position_m, ego.speed_mps, accel, lane=change.to_lane)
    return EgoState(ego.position_m, ego.speed_mps, accel, lane=ego.road_lane)


def _planner_lanes(ego: EgoState, road, actions: ActionSpace) -> tuple[int, ...]:
    """The lanes the planner can occupy: its own (and target) for LaneKeep only, with
    lane changes every lane of the road that exists where the EV is (a lane added
    further on, or dropped behind, holds no prior object)."""
    if actions.changes_lanes:
        own = set(ego.lateral[:2])
        return tuple(i for i, (lo, hi) in enumerate(road.lanes)
                     if i in own or lo <= ego.position_m < hi)
    return tuple(sorted(set(ego.lateral[:2])))


LANE_SAMPLE_M = 2.0  # spacing of the lane centre-line points the line of sight checks [m]
HIDDEN_LOOKAHEAD_M = 150.0  # how far ahead they go when the sensor range is unlimited [m]


def _hidden_from(perception, frame, ego, lanes: tuple[int, ...], sensor) -> tuple[float, ...]:
    """Per road lane, the first s ahead of the EV (up to the sensor range) at which the
    sensor cannot see the lane's centre line (inf: seen; lanes the planner does not use:
    inf), for the belief's prior over what a blocked view may hide."""
    reach = sensor.range_m if math.isfinite(sensor.range_m) else HIDDEN_LOOKAHEAD_M
    s = ego.position_m + np.arange(LANE_SAMPLE_M, reach + LANE_SAMPLE_M, LANE_SAMPLE_M)
    xy = np.full((len(lanes), len(s), 2), np.nan)
    for i, lane in enumerate(lanes):
        for k, sk in enumerate(s):
            point = frame.lane_point(lane, float(sk))
            if point is not None:
                xy[i, k] = point
    out = [math.inf] * frame.n_lanes
    hidden = perception.lane_hidden_from_m(xy, np.broadcast_to(s, xy.shape[:2]))
    for lane, first in zip(lanes, hidden):
        out[lane] = float(first)
    return tuple(out)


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
