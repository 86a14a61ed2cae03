"""raqmdp: risk-averse behavior planning (RA-QMDP) and its SUMO co-simulation testbed.

The planner API (this package's top level) never imports libsumo; the co-simulation
layer (`raqmdp.cosim`) does.
"""

from importlib.metadata import PackageNotFoundError
from importlib.metadata import version as _dist_version

from .actions import LANE_KEEP_FIVE, Action, ActionSpace, HighLevel
from .params import CostWeights, IDMParams, PlannerConfig
from .planning.belief import Belief, EgoState, ObjectEstimate, Sample
from .planning.planner import Decision, RAQMDPPlanner, combine
from .planning.unscented import SamplingConfig, belief_samples, sigma_points
from .tree.models import idm_acceleration, safe_distance

try:  # the one version source is pyproject.toml's [project] version
    __version__ = _dist_version("raqmdp")
except PackageNotFoundError:  # a source tree that was never installed
    __version__ = "0+unknown"

__all__ = [
    "Action",
    "ActionSpace",
    "Belief",
    "CostWeights",
    "Decision",
    "EgoState",
    "HighLevel",
    "IDMParams",
    "LANE_KEEP_FIVE",
    "ObjectEstimate",
    "PlannerConfig",
    "RAQMDPPlanner",
    "Sample",
    "SamplingConfig",
    "belief_samples",
    "combine",
    "idm_acceleration",
    "safe_distance",
    "sigma_points",
]
