"""The merge's cost as a function of the merger's speed, and what three sigma points see.

    python -m runners.checks.merge_peak [--ev-x 192] [--offset 3] [--mean 20] [--sd 2.5]

On experiment 2's belief (EV at --ev-x m, 20 m/s; the merger's front --offset m ahead of
the EV's, on the ramp until the merge point at 300 m), prints the Q per action of a tree
planned on one merger speed (the mean-only planner's Q), for speeds mean +- 4 sd; then the
expected Q and its std per action under the belief N(mean, sd^2) (81 points) beside the
three sigma points' Q_hat and std (eq. 2-4, W0 = 0.5), and each one's choice at alpha 0
and 0.01. docs/results_notes.md (issue 20) uses it: the cost peaks at the mean.
"""

from __future__ import annotations

import argparse
import sys

import numpy as np

from raqmdp import Belief, EgoState, ObjectEstimate, PlannerConfig, RAQMDPPlanner
from raqmdp.planning.planner import combine

MERGE_M = 300.0
QUERIES = 6667  # one sample's share of 20K over three sigma points


def q_of_speed(v_mv: float, ev_x: float, offset_m: float) -> np.ndarray:
    belief = Belief(
        EgoState(ev_x, 20.0, 0.0),
        (ObjectEstimate("merger", ev_x + offset_m, v_mv, 5.0, lane_from_m=MERGE_M),),
        np.zeros((2, 2)),
    )
    return RAQMDPPlanner(PlannerConfig(alpha=0.0, queries=QUERIES)).decide(belief).q_mean


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--ev-x", type=float, default=192.0)
    ap.add_argument("--offset", type=float, default=3.0)
    ap.add_argument("--mean", type=float, default=20.0)
    ap.add_argument("--sd", type=float, default=2.5)
    a = ap.parse_args(argv)
    np.set_printoptions(precision=2, suppress=True, linewidth=120)
    grid = np.linspace(a.mean - 4 * a.sd, a.mean + 4 * a.sd, 81)
    q = np.array([q_of_speed(v, a.ev_x, a.offset) for v in grid])
    print("merger speed [m/s] -> Q per action ([-8,-2] ... [1,2]):")
    for v, row in zip(grid[::4], q[::4]):
        print(f"  {v:5.1f} {row}")
    w = np.exp(-0.5 * ((grid - a.mean) / a.sd) ** 2)
    w /= w.sum()
    points = [a.mean, a.mean + np.sqrt(2.0) * a.sd, a.mean - np.sqrt(2.0) * a.sd]
    q3 = np.array([q_of_speed(v, a.ev_x, a.offset) for v in points])
    for name, qs, ws in (
        ("belief, 81 points", q, w),
        ("three sigma points", q3, np.array([0.5, 0.25, 0.25])),
    ):
        mean, var, _, best0 = combine(qs, ws, 0.0)
        best1 = combine(qs, ws, 0.01)[3]
        print(f"{name:<20} Q {mean}  std {np.sqrt(var)}  choice alpha 0: {best0}, 0.01: {best1}")
    print(f"mean only            choice: {int(np.argmax(q_of_speed(a.mean, a.ev_x, a.offset)))}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
