"""A planner of one's own, as docs/planner_plugins.md shows it (used by test_plugins.py)."""

import time

from raqmdp.planning.planner import Decision
from raqmdp.planning.registry import PlannerContext


class HeadwayKeeper:
    """Keeps speed unless something is within 3 s ahead, then brakes gently."""

    belief = "mcts-noisy"  # plan on the tracker's means, no phantom
    risk_averse = False

    def __init__(self, context: PlannerContext):
        self.actions = context.actions
        labels = self.actions.labels
        self.keep = labels.index("LaneKeep[0,1]")
        self.brake = labels.index("LaneKeep[-2,-1]")

    def decide(self, belief) -> Decision:
        start = time.perf_counter()
        ego = belief.ego
        gaps = [
            o.position_m - o.length_m - ego.position_m
            for o in belief.objects
            if o.position_m > ego.position_m and o.lane_from_m <= ego.position_m
        ]
        near = any(g < 3.0 * max(ego.speed_mps, 1.0) for g in gaps)
        index = self.brake if near else self.keep
        return Decision.of_action(self.actions, index, (time.perf_counter() - start) * 1e3)


not_a_planner = 42


def marked_factory(context: PlannerContext) -> HeadwayKeeper:
    """A factory that declares itself one (docs/planner_plugins.md)."""
    return HeadwayKeeper(context)


marked_factory.raqmdp_planner_factory = True
marked_factory.belief = "mcts-noisy"
marked_factory.risk_averse = False


def unmarked_factory(context: PlannerContext) -> HeadwayKeeper:
    """A callable without the mark: refused, never called."""
    raise AssertionError("an unmarked factory was called")
