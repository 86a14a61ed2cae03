"""The behavior planners an episode can run: a registry of named specs, and user planners.

A behavior planner takes a `Belief` and returns a `Decision` (`raqmdp.planning.planner`): the
interface is `BehaviorPlanner.decide`. A `PlannerSpec` says how to build one for an
episode (`make`, given a `PlannerContext`) and which belief it plans on (`belief`, one of
`raqmdp.planning.baselines.BELIEFS`). The built-in planners are specs in `REGISTRY`; a user's
planner is named "package.module:Name", where Name is a class (or any callable) taking a
`PlannerContext` and returning an object with `decide(belief) -> Decision`. Its optional
class attributes `belief` (default "ra-qmdp") and `risk_averse` (default True: alpha and
the risk measure are the user's) say the rest. docs/planner_plugins.md has an example.
"""

from __future__ import annotations

import importlib
from dataclasses import dataclass
from typing import Callable, Protocol

from ..actions import LANE_KEEP_FIVE, ActionSpace
from ..params import CostWeights, IDMParams, PlannerConfig, StopParams
from .baselines import BELIEFS
from .belief import Belief
from .planner import Decision, RAQMDPPlanner
from .unscented import SamplingConfig


class BehaviorPlanner(Protocol):
    def decide(self, belief: Belief) -> Decision:
        """The decision for this belief: the chosen Action and what it was made from."""


@dataclass(frozen=True)
class PlannerContext:
    """What a planner is built from: the episode's settings (seeded: config.seed)."""

    config: PlannerConfig
    actions: ActionSpace = LANE_KEEP_FIVE
    idm: IDMParams = IDMParams()
    cost: CostWeights = CostWeights()
    sampling: SamplingConfig = SamplingConfig()
    stop: StopParams = StopParams()


@dataclass(frozen=True)
class PlannerSpec:
    """name: the --planner value. belief: the belief it plans on (`BELIEFS`).
    make: builds the planner, or None for no behavior planner (the motion planner's IDM
    with the widest interval drives). risk_averse: False forces alpha = 0 and the mean
    (the paper's MCTS baselines are risk-neutral). sumo_drives: no behavior or motion
    planner of ours: SUMO's own car-following and lane-change models drive the ego (the
    `sumo` reference planner, make None)."""

    name: str
    belief: str
    make: Callable[[PlannerContext], BehaviorPlanner] | None
    risk_averse: bool = False
    description: str = ""
    sumo_drives: bool = False

    def __post_init__(self) -> None:
        if self.make is not None and self.belief not in BELIEFS:
            raise ValueError(
                f"planner {self.name!r}: belief = {self.belief!r}: must be one "
                f"of {', '.join(BELIEFS)}"
            )


def _ra_qmdp(context: PlannerContext) -> RAQMDPPlanner:
    return RAQMDPPlanner(
        context.config, context.actions, context.idm, context.cost, context.sampling, context.stop
    )


REGISTRY: dict[str, PlannerSpec] = {}


def register(spec: PlannerSpec) -> PlannerSpec:
    if spec.name in REGISTRY:
        raise ValueError(f"planner {spec.name!r} is registered already")
    REGISTRY[spec.name] = spec
    return spec


for _name, _risk, _text in (
    ("ra-qmdp", True, "RA-QMDP: sigma points x existence, one tree each, eq. 1"),
    ("mcts-p0", False, "MCTS, undetected object present at R with probability 0"),
    ("mcts-p1", False, "MCTS, undetected object present at R with probability 1"),
    ("mcts-genie", False, "MCTS on the true state (noise-free)"),
    ("mcts-noisy", False, "MCTS on the tracker's mean"),
):
    register(PlannerSpec(_name, _name, _ra_qmdp, _risk, _text))
register(
    PlannerSpec(
        "idm",
        "ra-qmdp",
        None,
        False,
        "no tree search: the motion planner's IDM with the widest interval",
    )
)
register(
    PlannerSpec(
        "sumo",
        "ra-qmdp",
        None,
        False,
        "reference: SUMO's own IDM (Table 1 limits) and LC2013 drive the ego, on the truth",
        sumo_drives=True,
    )
)
BUILT_IN = tuple(REGISTRY)


def is_user_planner(name: str) -> bool:
    return ":" in name


def planner_spec(name: str) -> PlannerSpec:
    """The spec of a built-in name or of "package.module:Name" (imported); ValueError with
    what is allowed otherwise."""
    if isinstance(name, str) and name in REGISTRY:
        return REGISTRY[name]
    if not isinstance(name, str) or not is_user_planner(name):
        raise ValueError(
            f"planner = {name!r}: must be one of {', '.join(BUILT_IN)} or "
            "'package.module:Name' (docs/planner_plugins.md)"
        )
    module_name, _, attr = name.partition(":")
    try:
        target = getattr(importlib.import_module(module_name), attr)
    except (ImportError, AttributeError, ValueError) as exc:
        raise ValueError(f"planner = {name!r}: cannot import it ({exc})") from None
    if not callable(target):
        raise ValueError(f"planner = {name!r}: {attr} is not a class or callable")
    return PlannerSpec(
        name,
        getattr(target, "belief", "ra-qmdp"),
        target,
        bool(getattr(target, "risk_averse", True)),
        (target.__doc__ or "").strip().splitlines()[0] if target.__doc__ else "",
    )
