"""MCTS-P1's closed loop without SUMO: `python -m runners.checks.phantom_loop [--depth D] R ...`.

The planner re-plans every 0.5 s against an object that is always R ahead (MCTS-P1's
belief before detection), and the EV executes the chosen interval's acceleration on a
free road (the motion planner sees no lead before detection) with the tree's own
kinematics. Prints, per R, the speed the loop settles at (mean, min and max over the last
10 s of 40 s). docs/results_notes.md uses it to show that P1's speed-vs-R map is uneven
at depth 15 and at depth 25 alike, so the 7.5 s horizon alone does not explain it.
"""

from __future__ import annotations

import argparse
import sys

from raqmdp import PlannerConfig, RAQMDPPlanner
from raqmdp.planning.baselines import BeliefContext, build_belief
from raqmdp.planning.belief import EgoState
from raqmdp.planning.profiles import DEFAULT_PROFILE, cost_profile
from raqmdp.tree.models import advance, lane_keep_acceleration

DECISIONS = 80
STEP_S = 0.5


def settle(r_m: float, depth: int, profile: str, v0: float = 29.17) -> list[float]:
    p = cost_profile(profile)
    planner = RAQMDPPlanner(PlannerConfig(depth=depth, uct_c=p.uct_c), cost=p.weights)
    context = BeliefContext(sensor_range_m=r_m)
    x, v, a = 0.0, v0, 0.0
    speeds = []
    for _ in range(DECISIONS):
        decision = planner.decide(build_belief("mcts-p1", EgoState(x, v, a), [], context))
        action = decision.action
        acc = lane_keep_acceleration(v, action.accel_min_mps2, action.accel_max_mps2)
        x, v, a = advance(x, v, acc, STEP_S)
        speeds.append(v)
    return speeds


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m runners.checks.phantom_loop",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument(
        "ranges", nargs="*", type=float, default=[30, 40, 50, 53, 60, 70, 80, 100, 120, 150]
    )
    parser.add_argument("--depth", type=int, default=15)
    parser.add_argument("--cost-profile", default=DEFAULT_PROFILE)
    args = parser.parse_args(argv)
    print(
        f"| R [m] | settled speed, depth {args.depth}, {args.cost_profile}: mean (min-max) "
        "[m/s] |\n|---|---|"
    )
    for r in args.ranges:
        tail = settle(r, args.depth, args.cost_profile)[-20:]
        print(f"| {r:g} | {sum(tail) / len(tail):.2f} ({min(tail):.2f}-{max(tail):.2f}) |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
