"""The merging vehicle's intention (issue 14, part 2; docs/intention.md).

highway-ramp-yield at yield shares 0, 0.3, 0.7 (seed-matched), RA-QMDP with and without
the intention variable, MCTS-Genie (true intention) and MCTS-Noisy (most likely one), and
the three planners' intention-free beliefs beside them: crashes, headway at the merge, mean
speed to the merge, the minimum time headway, and the reliability of the estimate p(yield)
over the same episodes. Grid: runners/grids/exp2_intention.toml. Outputs (results/):
intention_episodes.csv, intention.csv, intention.md, intention.png;
`raqmdp reproduce --only intention`.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd

from ..checks.intention_calibration import expected_calibration_error, reliability
from ..sweeps.statuses import OK, latest
from .stats import markdown_table, mean_ci
from .study_grids import axis, grid_configs

GRID = "exp2_intention.toml"
SEEDS, SEEDS_QUICK = 50, 10
NAMES = {
    ("ra-qmdp", "estimate"): "RA-QMDP, intention estimate",
    ("ra-qmdp", "none"): "RA-QMDP, merger always goes",
    ("mcts-genie", "estimate"): "MCTS-Genie, true intention",
    ("mcts-genie", "none"): "MCTS-Genie, merger always goes",
    ("mcts-noisy", "estimate"): "MCTS-Noisy, most likely intention",
    ("mcts-noisy", "none"): "MCTS-Noisy, merger always goes",
}


def configs(seeds: int) -> list[dict]:
    return grid_configs(GRID, seeds=tuple(range(seeds)))


def shares() -> tuple[float, ...]:
    return tuple(axis(GRID, "yield_share"))


def load(path: Path) -> pd.DataFrame:
    df = latest(pd.read_csv(path))
    for col in (
        "yield_share",
        "v_mean_mps",
        "headway_at_merge_s",
        "gap_at_merge_m",
        "min_time_headway_s",
        "p_yield_1s",
        "p_yield_2s",
        "p_yield_3s",
    ):
        df[col] = pd.to_numeric(df[col], errors="coerce")
    for col in ("crashed", "mv_yields", "mv_merged_behind"):
        df[col] = df[col].astype(str).str.lower() == "true"
    df["variant"] = [NAMES.get((p, i), f"{p}, {i}") for p, i in zip(df["planner"], df["intention"])]
    return df


def summarise(df: pd.DataFrame) -> pd.DataFrame:
    rows = []
    for name in NAMES.values():
        for share in shares():
            g = df[(df["variant"] == name) & np.isclose(df["yield_share"], share)]
            ok = g[g["status"] == OK]
            hw, v = mean_ci(ok["headway_at_merge_s"]), mean_ci(ok["v_mean_mps"])
            rows.append(
                {
                    "planner": name,
                    "yield_share": share,
                    "n": len(ok),
                    "failed": int((g["status"] != OK).sum()),
                    "crashes": int(ok["crashed"].sum()),
                    "headway_at_merge_s": hw[0],
                    "headway_lo": hw[1],
                    "headway_hi": hw[2],
                    "v_mean_mps": v[0],
                    "v_lo": v[1],
                    "v_hi": v[2],
                    "min_time_headway_s": mean_ci(ok["min_time_headway_s"])[0],
                    "headway_goers_s": mean_ci(ok.loc[~ok["mv_yields"], "headway_at_merge_s"])[0],
                    "v_mean_yielders_mps": mean_ci(ok.loc[ok["mv_yields"], "v_mean_mps"])[0],
                    "mv_yielded": int(ok["mv_yields"].sum()),
                    "ev_first": float((ok["mv_merged_behind"]).mean()) if len(ok) else float("nan"),
                }
            )
    return pd.DataFrame(rows)


def calibration(df: pd.DataFrame) -> tuple[list[dict], float, int]:
    """Reliability of p(yield) over the episodes whose driving did not use it (intention
    none, RA-QMDP) at the shares with both intentions present."""
    g = df[
        (df["planner"] == "ra-qmdp")
        & (df["intention"] == "none")
        & (df["status"] == OK)
        & (df["yield_share"] > 0)
    ]
    records = g[["mv_yields", "p_yield_1s", "p_yield_2s", "p_yield_3s"]].dropna()
    records = records.to_dict("records")
    if not records:
        return [], float("nan"), 0
    table = reliability(records)
    return table, expected_calibration_error(table), len(records)


def write(df: pd.DataFrame, out_dir: Path) -> pd.DataFrame:
    table = summarise(df)
    table.to_csv(out_dir / "intention.csv", index=False)
    show = table[
        [
            "planner",
            "yield_share",
            "n",
            "crashes",
            "headway_at_merge_s",
            "headway_lo",
            "headway_hi",
            "v_mean_mps",
            "min_time_headway_s",
            "headway_goers_s",
            "v_mean_yielders_mps",
            "mv_yielded",
            "ev_first",
            "failed",
        ]
    ]
    rel, ece, n_rel = calibration(df)
    rel_text = (
        (
            markdown_table(pd.DataFrame(rel)) + f"\nExpected calibration error "
            f"{ece:.3f} over {n_rel} episodes x 3 times.\n"
        )
        if rel
        else "No episodes.\n"
    )
    seeds = int(table["n"].max()) if len(table) else 0
    text = [
        "# The merging vehicle's intention (highway-ramp-yield)",
        "",
        f"{seeds} seed-matched seeds per yield share (the merger yields iff u(seed) < "
        "share; docs/intention.md). Headway at the merge [s] (mean, 95% CI) and the mean "
        "EV speed to the merge [m/s]; `headway_goers_s`: the headway over the episodes "
        "whose merger goes (it merges ahead of the EV: the EV follows it), "
        "`v_mean_yielders_mps`: the mean speed over those whose merger yields; "
        "`mv_yielded`: episodes whose merger yields; "
        "`ev_first`: share of episodes in which the EV passed the merge point first. "
        "Written by `raqmdp reproduce --only intention` "
        "(runners/paper/intention_study.py, grid runners/grids/exp2_intention.toml).",
        "",
        markdown_table(show),
        "## Reliability of p(yield)",
        "",
        "Predicted p(yield) 1, 2 and 3 s after the start vs the observed frequency of "
        "yielding mergers, in the RA-QMDP episodes without the intention variable (the "
        "EV's driving does not depend on the estimate) at shares 0.3 and 0.7:",
        "",
        rel_text,
        "## Findings",
        "",
        *findings(table),
        "",
    ]
    (out_dir / "intention.md").write_text("\n".join(text))
    figure(table, out_dir)
    return table


def findings(table: pd.DataFrame) -> list[str]:
    """Stated comparisons, computed from the table (no hand-written numbers)."""
    lines = []

    def cell(name, share, col):
        row = table[(table["planner"] == name) & np.isclose(table["yield_share"], share)]
        return float(row[col].iloc[0]) if len(row) else float("nan")

    with_i, without = NAMES[("ra-qmdp", "estimate")], NAMES[("ra-qmdp", "none")]
    genie, noisy = NAMES[("mcts-genie", "estimate")], NAMES[("mcts-noisy", "estimate")]

    def summary(name, share):
        return (
            f"{cell(name, share, 'v_mean_mps'):.2f} m/s, headway "
            f"{cell(name, share, 'headway_at_merge_s'):.2f} s, "
            f"{cell(name, share, 'crashes'):.0f} crashes"
        )

    for share in shares():
        lines.append(
            f"- share {share:g}: RA-QMDP with the intention variable "
            f"{summary(with_i, share)}; without it {summary(without, share)}; "
            f"MCTS-Genie (true intention) {summary(genie, share)}; MCTS-Noisy (most "
            f"likely) {summary(noisy, share)}."
        )
    for share in shares():
        if share == 0.0:
            continue
        lines.append(
            f"- share {share:g}, by the merger's intention: behind a merger that goes the "
            f"headway is {cell(with_i, share, 'headway_goers_s'):.2f} s with the intention "
            f"variable, {cell(without, share, 'headway_goers_s'):.2f} s without, "
            f"{cell(genie, share, 'headway_goers_s'):.2f} s for MCTS-Genie; before a merger "
            f"that yields the mean speed is {cell(with_i, share, 'v_mean_yielders_mps'):.2f}, "
            f"{cell(without, share, 'v_mean_yielders_mps'):.2f} and "
            f"{cell(genie, share, 'v_mean_yielders_mps'):.2f} m/s."
        )
    crashes = {n: int(table.loc[table["planner"] == n, "crashes"].sum()) for n in NAMES.values()}
    lines.append(
        "- crashes over all shares: " + ", ".join(f"{n} {c}" for n, c in crashes.items()) + "."
    )
    return lines


def figure(table: pd.DataFrame, out_dir: Path) -> None:
    fig, (a1, a2, a3) = plt.subplots(1, 3, figsize=(13, 4))
    for name in NAMES.values():
        g = table[table["planner"] == name].sort_values("yield_share")
        style = "-o" if "always goes" not in name else "--s"
        a1.errorbar(
            g["yield_share"],
            g["headway_at_merge_s"],
            yerr=[
                g["headway_at_merge_s"] - g["headway_lo"],
                g["headway_hi"] - g["headway_at_merge_s"],
            ],
            fmt=style,
            capsize=3,
            label=name,
        )
        a2.errorbar(
            g["yield_share"],
            g["v_mean_mps"],
            yerr=[g["v_mean_mps"] - g["v_lo"], g["v_hi"] - g["v_mean_mps"]],
            fmt=style,
            capsize=3,
        )
        a3.plot(g["yield_share"], g["headway_goers_s"], style)
    a1.set_ylabel("headway at the merge [s] (mean, 95% CI)")
    a2.set_ylabel("mean EV speed to the merge [m/s]")
    a3.set_ylabel("headway at the merge, mergers that go [s]")
    a3.set_title(f"crashes, all planners and shares: {int(table['crashes'].sum())}", fontsize=9)
    for ax in (a1, a2, a3):
        ax.set_xlabel("yield share")
        ax.grid(alpha=0.3)
    a1.legend(fontsize=7)
    fig.suptitle("highway-ramp-yield: the merging vehicle's intention", fontsize=10)
    fig.tight_layout()
    fig.savefig(out_dir / "intention.png", dpi=120)
    plt.close(fig)
