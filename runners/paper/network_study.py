"""Experiment 2 on a real-world-shaped network (issue 18): the same planners and seeds on
sumo_scenarios/curved-ramp (curves, several edges, a slip road through a junction, an
auxiliary lane) as on the straight highway-ramp, paired by seed.

The road frame lays both on the distance along the ego's route, so the same driving
geometry must give the same episodes: the claim is that every seed's headway at the
merge differs by less than HEADWAY_TOLERANCE_S between the networks, and so does the
paired RA-QMDP - MCTS-Noisy difference. Outputs (results/): exp2_curved_ramp_episodes.csv,
exp2_curved_ramp.csv/.md; `raqmdp reproduce --only network`.
"""

from __future__ import annotations

from pathlib import Path

import pandas as pd

from ..sweeps.statuses import OK, latest
from .stats import fmt_ci, markdown_table, mean_ci
from .study_grids import grid_configs

GRID = "exp2_curved_ramp.toml"
STRAIGHT, CURVED = "highway-ramp", "curved-ramp"
PLANNERS = ("mcts-genie", "mcts-noisy", "ra-qmdp")
HEADWAY_TOLERANCE_S = 0.05  # the stated rule: per seed, the networks' headways this close


def configs(seeds: list[int]) -> list[dict]:
    return grid_configs(GRID, seeds=tuple(seeds))


def load(path: Path) -> pd.DataFrame:
    df = latest(pd.read_csv(path))
    for col in ("seed", "headway_at_merge_s", "gap_at_merge_m", "ego_start_offset_m"):
        if col in df:
            df[col] = pd.to_numeric(df[col], errors="coerce")
    df["crashed"] = df["crashed"].astype(str).str.lower() == "true"
    return df[df["status"] == OK]


def compare(curved: pd.DataFrame, straight: pd.DataFrame) -> tuple[pd.DataFrame, list[str]]:
    """Per planner: both networks' mean headway at the merge, crashes, and the largest
    per-seed difference; the paired RA-QMDP - MCTS-Noisy difference on each; verdicts."""
    if "ego_start_offset_m" in straight:
        straight = straight[straight["ego_start_offset_m"].fillna(0.0) == 0.0]
    straight = straight[straight["scenario"] == STRAIGHT]
    key = ["planner", "seed"]
    both = curved.merge(straight, on=key, suffixes=("_curved", "_straight"))
    rows = []
    for planner in PLANNERS:
        d = both[both["planner"] == planner]
        if d.empty:
            continue
        diff = (d["headway_at_merge_s_curved"] - d["headway_at_merge_s_straight"]).abs()
        rows.append(
            {
                "planner": planner,
                "seeds": len(d),
                "headway_curved_s": round(d["headway_at_merge_s_curved"].mean(), 3),
                "headway_straight_s": round(d["headway_at_merge_s_straight"].mean(), 3),
                "max_seed_difference_s": round(diff.max(), 4),
                "seeds_within_tolerance": int((diff < HEADWAY_TOLERANCE_S).sum()),
                "crashes_curved": int(d["crashed_curved"].sum()),
                "crashes_straight": int(d["crashed_straight"].sum()),
            }
        )
    table = pd.DataFrame(rows)
    lines = []
    for name, df in (("curved-ramp", curved), ("highway-ramp", straight)):
        pivot = df.pivot_table(index="seed", columns="planner", values="headway_at_merge_s")
        if {"ra-qmdp", "mcts-noisy"} <= set(pivot.columns):
            paired = (pivot["ra-qmdp"] - pivot["mcts-noisy"]).dropna()
            mean, low, high, n = mean_ci(paired)
            lines.append(
                f"- {name}: paired headway RA-QMDP - MCTS-Noisy "
                f"{fmt_ci(mean, low, high)} s over {n} seeds."
            )
    ok = not table.empty and bool(
        (table["max_seed_difference_s"] < HEADWAY_TOLERANCE_S).all()
        and (table["crashes_curved"] == table["crashes_straight"]).all()
    )
    lines.append(
        f"- Rule (stated before the run, in this module): every seed's headway "
        f"within {HEADWAY_TOLERANCE_S} s on both networks and the same crashes: "
        f"**{'reproduced' if ok else 'not reproduced'}**."
    )
    return table, lines


def write(curved: pd.DataFrame, straight: pd.DataFrame, out_dir: Path) -> list[str]:
    table, lines = compare(curved, straight)
    table.to_csv(out_dir / "exp2_curved_ramp.csv", index=False)
    text = [
        "# Experiment 2 on a real-world-shaped network (curved-ramp)",
        "",
        "The straight ramp's planners and seeds on sumo_scenarios/curved-ramp (curves of "
        "R 900 m and 1200 m, five main-road edges, a two-edge slip road through junction "
        "M, an auxiliary lane to an exit), paired by seed with experiment 2's rows "
        "(exp2_episodes.csv, offset 0).",
        "",
        markdown_table(table),
        "",
        *lines,
        "",
    ]
    (out_dir / "exp2_curved_ramp.md").write_text("\n".join(text))
    return lines
