"""An episode's configuration and result, and its seeds (the parts the stepping core
`raqmdp.cosim.stepping`, the driver `raqmdp.cosim.episode.run_episode` and the Gymnasium
environments `raqmdp.envs` share).
"""

from __future__ import annotations

from dataclasses import dataclass, field

from ..actions import ACTION_SPACES, ActionSpace
from ..params import CostWeights, IDMParams, PlannerConfig, StopParams
from ..perception import episode_seed_sequences
from ..perception.sensor import PLANNER_STREAM
from ..planning.baselines import PHANTOM_MODELS
from ..planning.registry import planner_spec
from ..planning.unscented import SamplingConfig
from ..rules import Rule, check_fields, ruled
from .merger_intention import IntentionConfig
from .motion import MotionConfig
from .scenario import Scenario
from .sumo_command import SumoBackend
from .trace import EpisodeTrace

SUMO_STREAM = 2


# Seeds are stored and read back as 64-bit integers (pandas, numpy); SUMO's own seed is
# derived from SeedSequence(seed) (a 31-bit draw: the row's sumo_seed), never truncated.
SEED_MAX = 2**63 - 1


@dataclass(frozen=True)
class EpisodeConfig:
    """One episode; the rules of its own settings (seed, phantom, actions) are declared
    with them (raqmdp.rules), the planner's in PlannerConfig, the sensor's in SensorParams."""

    scenario: Scenario
    planner: str = "ra-qmdp"
    planner_config: PlannerConfig = PlannerConfig()
    seed: int = ruled(
        0, Rule("int", 0, SEED_MAX, help="episode seed (every random stream of the episode)")
    )
    detection_at_range: float = 0.1  # p(R): the definition of the sensor range R
    keep_trace: bool = False
    idm: IDMParams = IDMParams()
    cost: CostWeights = CostWeights()
    sampling: SamplingConfig = SamplingConfig()
    motion: MotionConfig = MotionConfig()
    stop: StopParams = StopParams()
    phantom: str = ruled(
        "at-range",
        Rule(
            "choice",
            choices=PHANTOM_MODELS,
            help="where an undetected stationary object is assumed",
        ),
    )
    cost_profile: str = ""  # the name of the profile `cost` came from (for the record)
    sumo_args: tuple[str, ...] = ()  # further SUMO options (outputs, devices), appended last
    backend: SumoBackend = SumoBackend()  # how SUMO is reached; the episode is the same
    actions: str = ruled(  # "": the scenario's [planner] actions
        "",
        Rule(
            "choice",
            choices=tuple(ACTION_SPACES),
            unset="",
            help="the planner's action space: lane-keep (the paper's five intervals), "
            "lane-change (+ LaneChange_L/R), lane-change-yield (+ Yield) (docs/lanes.md)",
        ),
    )
    intention: IntentionConfig = IntentionConfig()  # the merger's (raqmdp.cosim.merger_intention)

    def __post_init__(self) -> None:
        planner_spec(self.planner)  # ValueError says what is allowed
        check_fields(self)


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
    # where the step loop's time went [s] (raqmdp.cosim.stepping.PHASES); not a row column
    phase_s: dict = field(default_factory=dict)


def stream_seeds(seed: int) -> tuple[int, int]:
    """(planner seed, SUMO seed) of an episode."""
    seqs = episode_seed_sequences(seed)
    planner_seed = int(seqs[PLANNER_STREAM].generate_state(1)[0])
    sumo_seed = int(seqs[SUMO_STREAM].generate_state(1)[0] % (2**31 - 1))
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
    return episode_actions(config).changes_lanes or ACTION_SPACES[scenario_actions].changes_lanes
