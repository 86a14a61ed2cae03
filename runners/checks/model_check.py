"""How far the executed step is from the step the tree planned: \
`python -m runners.checks.model_check`.

The tree and the motion planner share one acceleration model (`raqmdp.tree.models`), but the
motion planner also limits jerk, may override an interval's lower bound for safety, and
re-evaluates the model at 20 Hz where the tree holds the acceleration for the 0.5 s step;
SUMO integrates the result. For every decision of a few real episodes this compares the
tree's one-step prediction of the EV (the chosen action on the decision-time state, toward
the lead that perception reported then) with the EV's state 0.5 s later in SUMO, and
counts the 20 Hz steps in which the safety override was active. docs/planner.md quotes
the figures.
"""

from __future__ import annotations

import argparse
import math
import sys

import numpy as np

from raqmdp.actions import LANE_KEEP_FIVE
from raqmdp.tree.models import advance, lane_keep_acceleration, reference_acceleration

from ..sweeps.episodes import run_episode

EPISODES = (
    {"scenario": "stationary-object", "planner": "mcts-p1", "sensor_range_m": 60.0},
    {"scenario": "stationary-object", "planner": "ra-qmdp", "sensor_range_m": 60.0},
    {"scenario": "stationary-object", "planner": "ra-qmdp", "sensor_range_m": 40.0},
    {"scenario": "highway-ramp", "planner": "ra-qmdp"},
    {"scenario": "highway-ramp", "planner": "mcts-noisy"},
)
STEPS_PER_DECISION = 10
BOUNDS = {a.label: (a.accel_min_mps2, a.accel_max_mps2) for a in LANE_KEEP_FIVE.actions}


def _num(value) -> float:
    return math.nan if value is None or value == "" else float(value)


def compare(trace: list[dict]) -> dict:
    """Prediction errors after one planner step, and the override's share of steps."""
    dx, dv, led, overrides, steps = [], [], [], 0, 0
    for i, row in enumerate(trace):
        gap, lead = _num(row.get("known_gap_m")), _num(row.get("known_lead_speed_mps"))
        lo, hi = BOUNDS[row["action"]]
        if i > 0 and math.isfinite(gap):
            v_prev = trace[i - 1]["ev_speed_mps"]
            overrides += reference_acceleration(v_prev, gap, lead) < lo
        steps += 1
        if "decision_ms" not in row or i == 0 or i + STEPS_PER_DECISION - 1 >= len(trace):
            continue
        start, end = trace[i - 1], trace[i + STEPS_PER_DECISION - 1]
        led.append(math.isfinite(gap))
        gap = gap if math.isfinite(gap) else math.inf
        a = lane_keep_acceleration(
            start["ev_speed_mps"], lo, hi, gap, 0.0 if math.isnan(lead) else lead
        )
        x1, v1, _ = advance(start["ev_position_m"], start["ev_speed_mps"], a, 0.5)
        dx.append(end["ev_position_m"] - x1)
        dv.append(end["ev_speed_mps"] - v1)
    return {
        "dx": np.array(dx),
        "dv": np.array(dv),
        "led": np.array(led, dtype=bool),
        "override_steps": int(overrides),
        "steps": steps,
    }


def _stats(x: np.ndarray) -> str:
    a = np.abs(x)
    if a.size == 0:
        return "-"
    return f"{np.median(a):.3f} / {np.percentile(a, 95):.3f} / {a.max():.3f}"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m runners.checks.model_check", description=__doc__
    )
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)
    print(
        "| episode | lead reported | decisions | abs dx median / p95 / max [m] | abs dv median "
        "/ p95 / max [m/s] | 20 Hz steps with the override |"
    )
    print("|---|---|---|---|---|---|")
    for cfg in EPISODES:
        config = {**cfg, "seed": args.seed}
        _, trace = run_episode(config, keep_trace=True)
        c = compare(trace)
        name = f"{cfg['scenario']} {cfg['planner']}" + (
            f" R={cfg['sensor_range_m']:g}" if "sensor_range_m" in cfg else ""
        )
        for led in (False, True):
            sel = c["led"] == led
            print(
                f"| {name} | {'yes' if led else 'no'} | {int(sel.sum())} | "
                f"{_stats(c['dx'][sel])} | {_stats(c['dv'][sel])} | "
                f"{c['override_steps'] if led else 0} of {c['steps']} |"
            )
    return 0


if __name__ == "__main__":
    sys.exit(main())
