"""The episode as a stepping core: SUMO truth -> perception -> (a decision every
DECISION_EVERY steps) -> motion planner (20 Hz) -> libsumo.

`Episode` owns one episode's SUMO session, perception, metrics and trace. It runs the
simulation up to the next decision point and hands over a `DecisionPoint` (the truth, the
tracks and the belief a behavior planner gets, raqmdp.cosim.decision_point); the rules that
need no episode state are raqmdp.cosim.step_rules'. `act(decision)` executes the decision
there and runs on to the next point. Whoever decides drives it: the planner of the episode
(`raqmdp.cosim.episode.run_episode`) or an agent (`raqmdp.envs`). The same decisions give
the same episode, bit for bit, whoever makes them.

    with Episode(config) as episode:
        point = episode.start()
        while point is not None:
            point = episode.act(planner.decide(point.belief))
    result = episode.result
"""

from __future__ import annotations

import logging
import math
from collections.abc import Sequence
from pathlib import Path
from time import perf_counter

import numpy as np

from ..actions import Action, ActionSpace, HighLevel
from ..perception import Perception, SensorParams, Track, perception_rng
from ..planning.planner import Decision
from ..planning.registry import planner_spec
from ..world import WorldSnapshot
from .decision_point import DecisionBelief, DecisionPoint
from .episode_config import (
    EpisodeConfig,
    EpisodeResult,
    episode_actions,
    lane_changes_enabled,
    stream_seeds,
)
from .gui import GuiView
from .merger_intention import IntentionRuntime
from .metrics import EpisodeMetrics
from .motion import MotionPlanner
from .occluders import read_occluders
from .session import SumoSession
from .step_rules import (
    _ego_state,
    _lane_here,
    _LaneChange,
    _lead_from_tracks,
    _merging_columns,
)
from .traffic import with_traffic

logger = logging.getLogger(__name__)

DECISION_EVERY = 10  # simulation steps per behavior decision (0.5 s at 0.05 s)
IDM_ACTION = Action(HighLevel.LANE_KEEP, -8.0, 2.0)  # the `idm` policy: IDM unconstrained
TRUTH_RANGE_FACTOR = 2.0  # snapshots hold vehicles within 2 x the tracking range (in x)
START_STEPS = 400  # steps SUMO may take to insert the ego
# the step loop's phases, timed into EpisodeResult.phase_s [s]: SUMO's start and the ego's
# insertion, simulation steps, snapshots, perception (sensor, tracker, intention),
# belief building, metrics and end rules, the trace
PHASES = ("start", "sumo_step", "snapshot", "perception", "belief", "metrics", "trace")


class Episode:
    """One episode, stepped from decision point to decision point.

    config: the episode. behavior: whether a behavior planner decides (a tree, a user's
    planner or an agent; default: the config's planner has one). Without one (`idm`,
    `sumo`) the decision points still come, and `act(None)` keeps the motion planner's
    IDM (or SUMO) driving. A context manager: the SUMO session closes in `__exit__`.
    """

    def __init__(self, config: EpisodeConfig, *, behavior: bool | None = None):
        self.config = config
        self.spec = planner_spec(config.planner)
        self.behavior = self.spec.make is not None if behavior is None else behavior
        if self.behavior and self.spec.sumo_drives:
            raise ValueError(
                f"planner = {config.planner!r}: SUMO drives the ego, no behavior planner can act"
            )
        self.planner_seed, self.sumo_seed = stream_seeds(config.seed)
        scenario = with_traffic(config.scenario, self.sumo_seed)
        self.scenario, self.intention = IntentionRuntime.setup(
            scenario, config.seed, config.intention
        )
        self.sensor = SensorParams(**self.scenario.sensor)
        self.interest = {o.id for o in self.scenario.objects}
        self._stationary = {o.id for o in self.scenario.objects if o.role == "stationary-object"}
        self._merging = self.scenario.object_with_role("merging-vehicle")
        self.motion = MotionPlanner(config.idm, config.motion, config.stop)
        self.actions: ActionSpace = episode_actions(config)
        kind = self.scenario.kind_rules
        self.metrics = EpisodeMetrics(
            step_s=0.05,
            kind=kind,
            merge_x_m=self.scenario.merge.x_m if self.scenario.merge else None,
            merging_id=self._merging.id if self._merging else None,
        )
        self._ending = kind.end_condition(self.scenario)
        self.result = EpisodeResult(
            "ok", {}, planner_seed=self.planner_seed, sumo_seed=self.sumo_seed
        )
        self.sim: SumoSession | None = None
        self.view: GuiView | None = None  # sumo-gui's view (GUI backends)
        self.video: Path | None = None  # the recorded MP4's path (a GUI backend with record_dir)
        self.done = False
        self.change: _LaneChange | None = None  # the lane change under way
        self.change_started = False  # whether the last act() started a lane change
        self.accel = 0.0  # effective EV acceleration of the last step [m/s^2]
        self.action = IDM_ACTION
        self.decision: Decision | None = None
        self.world: WorldSnapshot | None = None  # the latest snapshot
        self.step = 0
        self._after: WorldSnapshot | None = None
        self._tracks: Sequence[Track] = []
        self._point: DecisionPoint | None = None

    @property
    def tracks(self) -> tuple:
        """The tracks of the latest perceived step."""
        return tuple(self._tracks)

    @property
    def _sumo(self) -> SumoSession:
        """The SUMO session, which runs from start() to the episode's end."""
        assert self.sim is not None, "no SUMO session: before start() or after the end"
        return self.sim

    @property
    def _now(self) -> WorldSnapshot:
        """The latest snapshot, which the first step of start() takes."""
        assert self.world is not None, "no snapshot before start()"
        return self.world

    def sumo_args(self) -> tuple[str, ...]:
        """The options SUMO starts with beyond the scenario's: the config's, and
        continuous lane changes when the action space changes lanes."""
        args = tuple(self.config.sumo_args)
        if lane_changes_enabled(self.config):
            args = ("--lanechange.duration", repr(self.actions.lane_change_s)) + args
        return args

    def __enter__(self) -> Episode:
        return self

    def __exit__(self, *exc_info) -> None:
        self.close()

    def close(self) -> None:
        if self.sim is not None:
            self.sim.close()
            self.sim = None
        if self.view is not None:
            view, self.view = self.view, None
            self.video = view.finish()

    def start(self) -> DecisionPoint | None:
        """Start SUMO, insert the ego and run to the first decision point."""
        self.result.phase_s = dict.fromkeys(PHASES, 0.0)
        t0 = perf_counter()
        sim = SumoSession(
            self.scenario,
            seed=self.sumo_seed,
            extra_args=self.sumo_args(),
            backend=self.config.backend,
        )
        self.sim = sim.start()
        self.result.sumo_version = sim.sumo_version()
        for _ in range(START_STEPS):
            if sim.ego_present():
                break
            sim.step()
        if self.spec.sumo_drives:
            sim.let_sumo_drive_ego(self.config.idm)
        else:
            sim.take_control_of_ego()
        self.metrics.step_s = sim.step_s
        if self.config.backend.gui:
            self.view = GuiView(sim, self.scenario.ego_id, self.interest)
        occluders = read_occluders(self.scenario.additional) if self.sensor.line_of_sight else None
        self.perception = Perception(
            self.sensor, perception_rng(self.config.seed), self.interest, occluders=occluders
        )
        self.road = sim.road()
        self.beliefs = DecisionBelief(
            self.spec.belief,
            self.config,
            self.sensor,
            self.actions,
            self.road,
            self.perception,
            sim.frame,
            self.intention,
            self.interest,
        )
        self.start_s = sim.time_s
        if math.isfinite(self.sensor.tracking_range_m):
            sim.truth_range_m = TRUTH_RANGE_FACTOR * self.sensor.tracking_range_m
        self.result.phase_s["start"] += perf_counter() - t0
        return self._advance()

    def act(
        self, decision: Decision | None = None, step_costs: np.ndarray | None = None
    ) -> DecisionPoint | None:
        """Execute `decision` at the pending decision point (None: no behavior planner,
        or keep the last action) and run to the next point; None when the episode ended.
        step_costs: the planner's first-step cost terms, for the trace only."""
        if self._point is None:
            raise RuntimeError(
                "act() needs a pending decision point: call start() first, "
                "and not after the episode ended"
            )
        point, self._point = self._point, None
        self.change_started = False
        if decision is not None:
            self._execute(point, decision, step_costs)
        self.metrics.on_decision(self.accel)
        if self._drive():
            self._finish()
            return None
        return self._advance()

    def _execute(self, point: DecisionPoint, decision: Decision, step_costs) -> None:
        self.decision = decision
        self.action = decision.action
        self.result.decisions_ms.append(decision.planning_ms)
        ego_state, now_s = point.ego, point.time_s
        target = ego_state.lane + self.action.lane_offset
        if (
            self.action.lane_offset != 0
            and self.change is None
            and not _lane_here(self.road, target, ego_state.position_m)
        ):
            # the tree never offers a lane that is not there; an outside agent (a Gymnasium
            # policy) may ask for one: the EV keeps its lane, the interval still applies
            logger.debug(
                "lane change into road lane %d refused: no such lane at s = %.1f",
                target,
                ego_state.position_m,
            )
        elif self.action.lane_offset != 0 and self.change is None:
            self._sumo.change_ego_lane(target, 2.0 * self.actions.lane_change_s)
            self.change = _LaneChange(ego_state.lane, target, now_s + self.actions.lane_change_s)
            self.change_started = True
            self.metrics.on_lane_change_command(
                now_s, ego_state.lane, target, duration_s=self.actions.lane_change_s
            )
        if self.config.keep_trace:
            self.result.trace.add_decision(now_s, decision, self.actions.labels, step_costs)

    def _advance(self) -> DecisionPoint | None:
        """Step until the next decision point (returned) or the end (None)."""
        while True:
            self._perceive()
            if self.step % DECISION_EVERY == 0:
                self._point = self._decision_point()
                return self._point
            if self._drive():
                self._finish()
                return None

    def _perceive(self) -> None:
        """The top of a step: the snapshot, the tracks, the detections."""
        phase, t0 = self.result.phase_s, perf_counter()
        world = self._after if self._after is not None else self._sumo.snapshot()
        self.world = world
        ego = world.ego
        t1 = perf_counter()
        tracks = self.perception.observe(world)
        self._tracks = tracks
        self.intention.observe(world.time_s, ego.position_m, ego.speed_mps, tracks)
        t2 = perf_counter()
        phase["snapshot"] += t1 - t0
        phase["perception"] += t2 - t1
        if self.config.keep_trace:
            self.result.trace.add_vehicles(world, tracks)
            phase["trace"] += perf_counter() - t2
        # the first detection only (on_detection keeps the first): none searched after it
        for obj_id in self._stationary if self.metrics.first_detection_s is None else ():
            if self.perception.detected(obj_id):
                obj = world.other(obj_id)
                gap = obj.position_m - obj.length_m - ego.position_m if obj else math.nan
                self.metrics.on_detection(world.time_s, gap)
        if self.change is not None and world.time_s >= self.change.end_s - 1e-9:
            self.change = None

    def _decision_point(self) -> DecisionPoint:
        world, tracks = self._now, self._tracks
        ego_state = _ego_state(
            world.ego, self.accel, self.change, world.time_s, self.config.planner_config.step_s
        )
        belief = None
        if self.behavior:
            t0 = perf_counter()
            belief = self.beliefs.build(ego_state, tracks, world)
            self.result.phase_s["belief"] += perf_counter() - t0
        if self.view is not None:
            self.view.on_decision(world, belief)
        return DecisionPoint(world.time_s, ego_state, tuple(tracks), belief, world)

    def _drive(self) -> bool:
        """One simulation step under the current action; True when the episode ends."""
        sim, world, tracks = self._sumo, self._now, self._tracks
        ego = world.ego
        occupied = (
            {ego.road_lane}
            if self.change is None
            else self.change.lead_lanes(world.time_s, self.actions.lane_change_s)
        )
        gap, lead_speed = _lead_from_tracks(
            ego.position_m, tracks, occupied, include_merging=not self.behavior
        )
        if not self.spec.sumo_drives:
            command = self.motion.command(self.action, ego.speed_mps, self.accel, gap, lead_speed)
            v_next = sim.apply_ego_acceleration(command)
            self.accel = (v_next - ego.speed_mps) / sim.step_s
        phase, t0 = self.result.phase_s, perf_counter()
        sim.step()
        self.step += 1
        t1 = perf_counter()
        phase["sumo_step"] += t1 - t0
        if not sim.ego_present():
            self.result.end_reason = "ego left the network"
            return True
        after = self._after = sim.snapshot()
        self.world = after
        t2 = perf_counter()
        phase["snapshot"] += t2 - t1
        if self.spec.sumo_drives:  # SUMO drove: the acceleration it applied
            self.accel = (after.ego.speed_mps - ego.speed_mps) / sim.step_s
        true_gap = self.metrics.on_step(after, self.accel)
        self.intention.on_step(after)
        t3 = perf_counter()
        if self.config.keep_trace:
            merging = self._merging
            self.result.trace.add_step(
                after,
                self.accel,
                self.action,
                gap,
                lead_speed,
                true_gap,
                self.decision if self.step % DECISION_EVERY == 1 else None,
                _merging_columns(after, merging.id, tracks) if merging is not None else None,
            )
        t4 = perf_counter()
        phase["trace"] += t4 - t3
        ended = self._ended(after)
        phase["metrics"] += perf_counter() - t4 + t3 - t2
        return ended

    def _ended(self, after: WorldSnapshot) -> bool:
        """The end rules after a step: collision, time limit, the scenario kind's rule."""
        if self._sumo.colliding_with_ego():
            self.metrics.crashed = True
        if self.metrics.crashed:
            self.result.status = "ok"  # a collision ends a finished episode: crashed
            self.result.end_reason = "collision"
            return True
        if after.time_s - self.start_s >= self.scenario.episode.max_time_s:
            self.result.end_reason = "time limit"
            return True
        reason = self._ending.check(after, self.metrics, self.perception.detected)
        if reason is not None:
            self.result.end_reason = reason
            return True
        return False

    def _finish(self) -> None:
        self.done = True
        self.close()
        result = self.result
        result.metrics = self.metrics.summary()
        result.metrics["end_reason"] = result.end_reason
        result.metrics.update(self.intention.columns())
        return None
