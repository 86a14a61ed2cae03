"""The merging vehicle's intention as a discrete variable of the belief (docs/intention.md).

The paper's state has a discrete part (its footnote on discrete variables); the testbed had
one kind, existence. The merger's intention is the second: it goes (merges at the merge
point, today's model) or it yields (gives way: it does not enter the EV's lane ahead of the
EV). `with_intention` turns the merger's one `ObjectEstimate` into two alternatives of one
categorical variable (the existing `group` mechanism: at most one present):

| alternative      | lane_from_m         | existence_prob | continuous variables     |
|------------------|---------------------|----------------|--------------------------|
| <id> (goes)      | the merge point     | 1 - p          | the track's, its variance|
| <id>/yields      | +inf (never in lane)| p              | the same mean, variance 0|

so `raqmdp.planning.unscented.belief_samples` crosses the intention with the speed sigma points and
multiplies the weights, as for existence: the goes alternative keeps the sigma points
(weights (1 - p) W_i), the yields alternative is one sample of weight p (its sigma points
differ only in the absent goes alternative's speed and are merged).

Who plans with which p (`intention_probability`):

| belief     | p(yield)                                                            |
|------------|---------------------------------------------------------------------|
| ra-qmdp    | the estimate's p (raqmdp.perception.intention_filter)                      |
| mcts-genie | 1 if the merger truly yields, else 0 (it sees the truth)            |
| mcts-noisy | the most likely intention: 1 if p > 0.5, else 0                     |
| others     | the estimate's p (a user planner on the ra-qmdp belief included)    |
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from ..world import NEVER_IN_LANE
from .belief import Belief

INTENTION_MODES = ("none", "estimate")
"""none: no planner models the intention (the merger always goes); estimate: see above."""
YIELD_SUFFIX = "/yields"
INTENTION_COLUMNS = ("mv_yields", "mv_merged_behind", "p_yield_1s", "p_yield_2s", "p_yield_3s")
"""The episode row's intention columns (raqmdp.cosim.merger_intention.IntentionRuntime.columns)."""


def intention_probability(belief_name: str, p_estimate: float, truth: bool | None) -> float:
    """p(yield) that the planner with this belief plans with (module table)."""
    if not 0.0 <= p_estimate <= 1.0:
        raise ValueError(f"p_estimate = {p_estimate!r}: must be in [0, 1]")
    if belief_name == "mcts-genie":
        return 1.0 if truth else 0.0
    if belief_name == "mcts-noisy":
        return 1.0 if p_estimate > 0.5 else 0.0
    return p_estimate


def with_intention(belief: Belief, merger_id: str, p_yield: float) -> Belief:
    """The belief with the merger's intention crossed in (module docstring).

    Unchanged when the merger is not in the belief, p_yield = 0, or the merger is in the
    EV's lane already (its intention is settled). p_yield = 1 gives the yields alternative
    alone (certain: no group).
    """
    if not (isinstance(p_yield, (int, float)) and 0.0 <= p_yield <= 1.0):
        raise ValueError(f"p_yield = {p_yield!r}: must be a number in [0, 1]")
    index = next((j for j, o in enumerate(belief.objects) if o.id == merger_id), None)
    if index is None or p_yield == 0.0:
        return belief
    goes = belief.objects[index]
    if goes.existence_prob < 1.0 or goes.group:
        raise ValueError(
            f"with_intention: object {merger_id!r} is uncertain already "
            "(existence_prob < 1 or a group); cannot cross its intention"
        )
    if not math.isfinite(goes.lane_from_m) or goes.position_m >= goes.lane_from_m:
        return belief
    yields = replace(goes, id=merger_id + YIELD_SUFFIX, lane_from_m=NEVER_IN_LANE)
    cov = belief.covariance_matrix()
    if p_yield == 1.0:  # its speed no longer matters: no sigma points along it
        objects = belief.objects[:index] + (yields,) + belief.objects[index + 1 :]
        cov = cov.copy()
        cov[2 * index : 2 * index + 2, :] = 0.0
        cov[:, 2 * index : 2 * index + 2] = 0.0
        return Belief(belief.ego, objects, cov, road=belief.road)
    group = f"intention:{merger_id}"
    alternatives = (
        replace(goes, existence_prob=1.0 - p_yield, group=group),
        replace(yields, existence_prob=p_yield, group=group),
    )
    objects = belief.objects[:index] + alternatives + belief.objects[index + 1 :]
    k = len(belief.objects)
    # insert the yields alternative's two variables (zero variance) after the goes one's
    order = list(range(2 * index + 2)) + [2 * k, 2 * k + 1] + list(range(2 * index + 2, 2 * k))
    wide = np.zeros((2 * k + 2, 2 * k + 2))
    wide[: 2 * k, : 2 * k] = cov
    return Belief(belief.ego, objects, wide[np.ix_(order, order)], road=belief.road)


def intention_of(belief: Belief, merger_id: str) -> float:
    """p(yield) that a belief carries for the merger (0 if it does not model it)."""
    p = 0.0
    for obj in belief.objects:
        if obj.id == merger_id + YIELD_SUFFIX:
            p = obj.existence_prob
    return p
