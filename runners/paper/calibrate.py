"""Calibration search of the cost weights on a stated subset of experiment 1 (issue 10, item 3).

`python -m runners.paper.calibrate [--out-dir results] [--workers N]`

The rule (docs/cost.md, "Calibration rule"), fixed before the held-out claims were looked
at for any candidate:

- calibrating behaviours: the paper's description of MCTS-P1, a planner certain of an
  object at R, which "is conservative", "settles at a much lower velocity" and "has
  sufficient time in order to decelerate and stop": no crash, s*(v_P1, 0) <= R, and v_P1
  non-decreasing in R (drops of at most 0.5 m/s) over the sweep's ten ranges; and the
  risk-neutral row of Table 1, RA-QMDP(0, 1) at R = 60 m with s*(v_mean, 0) > R.
- score (lower is better): P1's crashes x 100 + the number of ranges with
  s*(v_P1) > R x 10 + the sum of P1's drops beyond 0.5 m/s + 100 if the risk-neutral row
  is not risky; ties go to the candidate closest to the weights searched around,
  `BASE_PROFILE` (fewest changed).
- search: the grid `GRID` (54 candidates) around `BASE_PROFILE`, one seed (MCTS-P1's
  speed before detection does not depend on the seed: its belief never changes and
  epsilon = 1 makes the root split deterministic), 594 episodes.
- everything else is held out: the alpha = 0.01 and 0.1 rows, the epsilon rows, Fig. 1's
  order at every R, MCTS-P0's crash boundary, and all of experiment 2.

Writes exp1_calibration_episodes.csv, exp1_calibration.csv and exp1_calibration.md.
"""

from __future__ import annotations

import argparse
import itertools
import sys
from dataclasses import replace
from pathlib import Path

import pandas as pd

from raqmdp.planning.profiles import DEFAULT_PROFILE, cost_profile
from raqmdp.tree.models import safe_distance

from ..sweeps.sweep import run_configs
from .exp1 import SCENARIO, TABLE_RANGE_M, ranges_m
from .stats import markdown_table

GRID = {
    "cost_speed": (5.0, 10.0, 20.0),
    "cost_hard_brake_threshold_mps2": (2.0, 3.0, 4.0),
    "cost_jerk": (0.005, 0.02, 0.08),
    "cost_hard_brake": (0.5, 1.0),
}
DROP_MPS = 0.5
BASE_PROFILE = "testbed-v1"  # the default before the calibration: the weights searched around


def candidates() -> list[dict]:
    keys = list(GRID)
    return [dict(zip(keys, values)) for values in itertools.product(*GRID.values())]


def configs(candidate_list: list[dict] | None = None, ranges: tuple | None = None) -> list[dict]:
    """MCTS-P1 at each range and RA-QMDP(0, 1) at 60 m, per candidate (default: all of
    `candidates()`; --quick: a few, at fewer ranges; default ranges: experiment 1's)."""
    ranges = ranges or ranges_m()
    out = []
    base = cost_profile(BASE_PROFILE)
    fixed = {"cost_profile": BASE_PROFILE}
    assert base.uct_c == cost_profile(DEFAULT_PROFILE).uct_c
    for cand in candidates() if candidate_list is None else candidate_list:
        cand = {**fixed, **cand}
        for r in ranges:
            out.append(
                {
                    "scenario": SCENARIO,
                    "planner": "mcts-p1",
                    "epsilon": 1.0,
                    "sensor_range_m": float(r),
                    "seed": 0,
                    **cand,
                }
            )
        out.append(
            {
                "scenario": SCENARIO,
                "planner": "ra-qmdp",
                "alpha": 0.0,
                "epsilon": 1.0,
                "sensor_range_m": TABLE_RANGE_M,
                "seed": 0,
                **cand,
            }
        )
    return out


def changed(cand: dict) -> int:
    base = cost_profile(BASE_PROFILE).weights
    return sum(getattr(base, k.removeprefix("cost_")) != v for k, v in cand.items())


def score(df: pd.DataFrame, ranges: tuple | None = None) -> pd.DataFrame:
    ranges = ranges or ranges_m()
    df = df.copy()
    for col in ("sensor_range_m", "v_mean_mps", "alpha", *GRID):
        df[col] = pd.to_numeric(df[col], errors="coerce")
    df["crashed"] = df["crashed"].astype(str).str.lower() == "true"
    rows = []
    for cand in candidates():
        sel = pd.Series(True, index=df.index)
        for k, v in cand.items():
            sel &= df[k] == v
        p1 = df[sel & (df["planner"] == "mcts-p1") & df["sensor_range_m"].isin(ranges)].sort_values(
            "sensor_range_m"
        )
        ra0 = df[sel & (df["planner"] == "ra-qmdp")]
        if len(p1) < len(ranges) or ra0.empty:
            continue
        v = p1["v_mean_mps"].to_numpy()
        r = p1["sensor_range_m"].to_numpy()
        drops = sum(max(0.0, v[i] - v[i + 1] - DROP_MPS) for i in range(len(v) - 1))
        unsafe = int(sum(safe_distance(vi, 0.0) > ri for vi, ri in zip(v, r)))
        crashes = int(p1["crashed"].sum())
        v0 = float(ra0["v_mean_mps"].iloc[0])
        risky = safe_distance(v0, 0.0) > TABLE_RANGE_M
        rows.append(
            {
                **cand,
                "p1_crashes": crashes,
                "p1_unsafe_ranges": unsafe,
                "p1_drop_sum_mps": round(drops, 3),
                "p1_speeds": " ".join(f"{x:.1f}" for x in v),
                "ra0_v60_mps": v0,
                "ra0_risky": risky,
                "changed": changed(cand),
                "score": 100 * crashes + 10 * unsafe + drops + (0 if risky else 100),
            }
        )
    return pd.DataFrame(rows).sort_values(["score", "changed"]).reset_index(drop=True)


def calibrated_weights(table: pd.DataFrame):
    best = table.iloc[0]
    weights = {k.removeprefix("cost_"): float(best[k]) for k in GRID}
    return replace(cost_profile(BASE_PROFILE).weights, **weights)


def best_is_default(table: pd.DataFrame) -> bool:
    """Whether the search's best candidate is the project's default profile's weights."""
    return calibrated_weights(table) == cost_profile(DEFAULT_PROFILE).weights


def write(table: pd.DataFrame, out_dir: Path, ranges: tuple | None = None) -> None:
    ranges = ranges or ranges_m()
    table.to_csv(out_dir / "exp1_calibration.csv", index=False)
    head = table.head(12)
    text = [
        "# Experiment 1: calibration search of the cost weights",
        "",
        'The rule is in docs/cost.md ("Calibration rule") and runners/paper/calibrate.py; '
        f"{len(table)} candidates, one seed, MCTS-P1 at R = "
        + ", ".join(f"{r:g}" for r in ranges)
        + " m and RA-QMDP(0, 1) at 60 m. Lower score is better; the 12 best:",
        "",
        markdown_table(head),
        "",
        f"The best candidate is the default profile `{DEFAULT_PROFILE}`: "
        f"{'yes' if best_is_default(table) else 'NO: update raqmdp/data/cost_profiles.toml'}.",
        "",
    ]
    (out_dir / "exp1_calibration.md").write_text("\n".join(text))


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m runners.paper.calibrate",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--out-dir", default="results")
    parser.add_argument("--workers", type=int, default=None)
    args = parser.parse_args(argv)
    out = Path(args.out_dir)
    out.mkdir(parents=True, exist_ok=True)
    path = out / "exp1_calibration_episodes.csv"
    run_configs(
        configs(),
        path,
        workers=args.workers,
        progress=sys.stderr.isatty(),
        source="calibration",
        timeout_s=900.0,
    )
    from .sensitivity import load

    table = score(load(path))
    write(table, out)
    print(markdown_table(table.head(5)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
