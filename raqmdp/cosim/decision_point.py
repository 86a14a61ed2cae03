"""What a behavior planner gets at a decision point of the stepping core
(raqmdp.cosim.stepping): the `DecisionPoint` record, and `DecisionBelief`, which builds
the belief of the episode's planner kind there from the tracks.

The belief is built from what perception reports (raqmdp.planning.baselines), with the
lanes the planner can occupy, where the sensor's view of each lane is blocked (line of
sight on) and the merger's intention crossed in (raqmdp.cosim.merger_intention).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

from ..planning.baselines import BeliefContext, build_belief
from ..planning.belief import Belief, EgoState
from ..world import WorldSnapshot
from .step_rules import _hidden_from, _planner_lanes

if TYPE_CHECKING:
    from ..actions import ActionSpace
    from ..perception import Perception, SensorParams
    from ..tree.road import Road
    from .episode_config import EpisodeConfig
    from .merger_intention import IntentionRuntime
    from .roadframe import RouteFrame


@dataclass(frozen=True)
class DecisionPoint:
    """What a behavior planner gets at one decision.

    time_s: simulation time [s]. ego: the EV as the planner sees it (lane, a change under
    way, the last step's acceleration). tracks: the sensor model's tracks (raqmdp.perception
    Track, road frame, SI units). belief: the belief of the episode's planner kind (None
    without a behavior planner). world: SUMO's truth (for metrics, genie beliefs and
    rewards; a planner gets the belief).
    """

    time_s: float
    ego: EgoState
    tracks: tuple
    belief: Belief | None
    world: WorldSnapshot


@dataclass(frozen=True, eq=False)
class DecisionBelief:
    """The belief of one episode's planner kind at its decision points.

    kind: the belief's name (raqmdp.planning.baselines.BELIEFS); the rest is the episode's
    and fixed once SUMO runs (`Episode.start` makes it): its config, sensor, action space,
    the planner's road, the perception (for the line of sight), the road frame, the
    merger's intention and the objects of interest (what mcts-genie sees).
    """

    kind: str
    config: EpisodeConfig
    sensor: SensorParams
    actions: ActionSpace
    road: Road
    perception: Perception
    frame: RouteFrame
    intention: IntentionRuntime
    interest: set[str]

    def build(self, ego_state: EgoState, tracks, world: WorldSnapshot) -> Belief:
        """The belief at a decision point with the EV at ego_state, from these tracks
        (world: the truth, which only mcts-genie's belief reads)."""
        config, sensor, actions = self.config, self.sensor, self.actions
        lanes = _planner_lanes(ego_state, self.road, actions)
        context = BeliefContext(
            sensor_range_m=sensor.range_m,
            detection_at_range=config.detection_at_range,
            phantom=config.phantom,
            detection_width_m=sensor.detection_width_m,
            phantom_lanes=lanes,
            lanes=None if actions.changes_lanes else tuple(sorted(set(ego_state.lateral[:2]))),
            road=self.road,
            hidden_from_m=_hidden_from(self.perception, self.frame, world.ego, lanes, sensor)
            if sensor.line_of_sight
            else None,
        )
        belief = build_belief(
            self.kind,
            ego_state,
            tracks,
            context,
            truth=world,
            objects_of_interest=self.interest,
        )
        return self.intention.cross(belief, self.kind)
