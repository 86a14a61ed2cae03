"""Experiment 3 (issue 12, beyond the paper): lane changes planned under uncertainty.

Three lane scenarios (runners/grids/exp3_object.toml, exp3_highway.toml, exp3_ramp.toml):
passing a stationary object on three lanes with traffic beside it, a dense three-lane
highway, and the ramp merge with a free left lane. Each with RA-QMDP (lane changes), its
baselines (MCTS-P0/P1 on the object and the highway, Genie/Noisy on the ramp), the
LaneKeep-only RA-QMDP (the same planner with `actions = lane-keep`: what lane changes
buy) and `sumo` (SUMO's IDM + LC2013 drive the EV, seeing the truth), seed-matched.

Outputs (results/): exp3_episodes.csv, exp3_lanes.csv/.md (per scenario, traffic
density, sensor range and planner: crashes, mean speed over the stretch, min time to
collision in the EV's lane, lane changes, unsafe and aborted ones, time per lane) and
exp3_speed_ttc.png (speed vs min TTC, crashes marked); and Yield on experiment 2's ramp
(runners/grids/exp3_ramp_yield.toml, 50 seeds with and without Yield: exp3_yield.csv and
its section of exp3_lanes.md); `raqmdp reproduce --only exp3`.
"""

from __future__ import annotations

import math
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
from matplotlib.ticker import MaxNLocator

from ..sweeps.statuses import OK, latest
from .stats import markdown_table, mean_ci
from .study_grids import grid_configs

GRIDS = ("exp3_object.toml", "exp3_highway.toml", "exp3_ramp.toml")
YIELD_GRID = "exp3_ramp_yield.toml"  # experiment 2's ramp with Yield, and without (paired)
YIELD_SCENARIO = "highway-ramp"
SEEDS, SEEDS_QUICK = 10, 3
YIELD_SEEDS_QUICK = 10
LANE_KEEP = "ra-qmdp (lane-keep)"
METRICS = (
    "v_mean_stretch_mps",
    "min_ttc_lane_s",
    "lane_changes",
    "unsafe_lane_changes",
    "aborted_lane_changes",
    "time_lane0_s",
    "time_lane1_s",
    "time_lane2_s",
    "min_gap_m",
    "sim_time_s",
    "traffic_density",
    "sensor_range_m",
    "headway_at_merge_s",
    "v_mean_mps",
    "min_time_headway_s",
    "seed",
)
ORDER = ("ra-qmdp", LANE_KEEP, "mcts-p0", "mcts-p1", "mcts-genie", "mcts-noisy", "sumo")


def configs(quick: bool = False) -> list[dict]:
    """Every episode of experiment 3: each grid, and each grid's LaneKeep-only RA-QMDP."""
    seeds = tuple(range(SEEDS_QUICK if quick else SEEDS))
    out = []
    for name in GRIDS:
        out += grid_configs(name, seeds=seeds)
        out += grid_configs(name, seeds=seeds, planner=("ra-qmdp",), actions=("lane-keep",))
    yield_seeds = {"seeds": tuple(range(YIELD_SEEDS_QUICK))} if quick else {}
    out += grid_configs(YIELD_GRID, **yield_seeds)
    out += grid_configs(YIELD_GRID, actions=("lane-keep",), **yield_seeds)
    return out


def yield_table(df: pd.DataFrame) -> tuple[pd.DataFrame, list[str]]:
    """Experiment 2's ramp with and without Yield: per planner and action space the
    headway and speed at the merge; and the paired headway RA-QMDP - MCTS-Noisy per seed
    (the paper's central claim of experiment 2) with each action space."""
    g = df[(df["scenario"] == YIELD_SCENARIO) & (df["status"] == OK)]
    rows, lines = [], []
    for actions in ("lane-keep", "lane-keep-yield"):
        h = g[g["actions"] == actions]
        for planner in ("mcts-genie", "mcts-noisy", "ra-qmdp"):
            k = h[h["planner"] == planner]
            hw, v = mean_ci(k["headway_at_merge_s"]), mean_ci(k["v_mean_mps"])
            rows.append(
                {
                    "actions": actions,
                    "planner": planner,
                    "n": len(k),
                    "crashes": int(k["crashed"].sum()),
                    "headway_s": hw[0],
                    "headway_lo": hw[1],
                    "headway_hi": hw[2],
                    "v_mean": v[0],
                    "min_time_headway_s": float(k["min_time_headway_s"].mean()),
                }
            )
        pivot = h.pivot_table(index="seed", columns="planner", values="headway_at_merge_s")
        if {"ra-qmdp", "mcts-noisy"} <= set(pivot.columns):
            diff = mean_ci((pivot["ra-qmdp"] - pivot["mcts-noisy"]).dropna())
            lines.append(
                f"- {actions}: paired headway at the merge RA-QMDP - MCTS-Noisy "
                f"{diff[0]:+.2f} s [{diff[1]:+.2f}, {diff[2]:+.2f}] over {diff[3]} "
                "seeds."
            )
    return pd.DataFrame(rows), lines


def variant(row: pd.Series) -> str:
    if row["planner"] == "ra-qmdp" and row.get("actions") == "lane-keep":
        return LANE_KEEP
    return str(row["planner"])


def load(path: Path) -> pd.DataFrame:
    df = latest(pd.read_csv(path))
    for col in METRICS:
        df[col] = pd.to_numeric(df[col], errors="coerce")
    df["crashed"] = df["crashed"].astype(str).str.lower() == "true"
    df["variant"] = [variant(r) for _, r in df.iterrows()]
    df["traffic_density"] = df["traffic_density"].fillna(0.0)
    df["sensor_range_m"] = df["sensor_range_m"].fillna(math.inf)
    return df


def summarise(df: pd.DataFrame) -> pd.DataFrame:
    rows = []
    keys = ["scenario", "traffic_density", "sensor_range_m"]
    for (scenario, density, r), g in df.groupby(keys, sort=True):
        for name in ORDER:
            h = g[g["variant"] == name]
            if not len(h):
                continue
            ok = h[h["status"] == OK]
            v = mean_ci(ok["v_mean_stretch_mps"])
            ttc = ok["min_ttc_lane_s"].dropna()
            rows.append(
                {
                    "scenario": scenario,
                    "traffic_density": density,
                    "sensor_range_m": r,
                    "planner": name,
                    "n": len(ok),
                    "failed": int(len(h) - len(ok)),
                    "crashes": int(ok["crashed"].sum()),
                    "v_mean": v[0],
                    "v_lo": v[1],
                    "v_hi": v[2],
                    "min_ttc_median_s": float(ttc.median()) if len(ttc) else math.nan,
                    "min_ttc_p10_s": float(ttc.quantile(0.1)) if len(ttc) else math.nan,
                    "lane_changes": float(ok["lane_changes"].mean()),
                    "unsafe_lane_changes": int(ok["unsafe_lane_changes"].sum()),
                    "aborted_lane_changes": int(ok["aborted_lane_changes"].sum()),
                    **{
                        f"time_lane{i}_share": float(
                            (
                                ok[f"time_lane{i}_s"]
                                / ok[[f"time_lane{k}_s" for k in range(3)]].sum(axis=1)
                            ).mean()
                        )
                        for i in range(3)
                    },
                }
            )
    return pd.DataFrame(rows)


def verdicts(table: pd.DataFrame) -> list[str]:
    """What lane changes buy, by stated rules, per scenario x density x range: RA-QMDP
    against the LaneKeep-only RA-QMDP (mean speed, crashes) and against sumo."""
    lines = []
    for (scenario, density, r), g in table.groupby(
        ["scenario", "traffic_density", "sensor_range_m"], sort=True
    ):
        by = {row["planner"]: row for _, row in g.iterrows()}
        ra, lk, sumo = by.get("ra-qmdp"), by.get(LANE_KEEP), by.get("sumo")
        if ra is None or lk is None:
            continue
        where = f"{scenario}, {density:g} veh/km/lane" + (
            f", R = {r:g} m" if math.isfinite(r) else ""
        )
        dv = ra["v_mean"] - lk["v_mean"]
        text = (
            f"- {where}: RA-QMDP {ra['v_mean']:.2f} m/s with {ra['lane_changes']:.1f} "
            f"lane changes per episode, {ra['crashes']} crashes, "
            f"{ra['unsafe_lane_changes']} unsafe changes; LaneKeep-only "
            f"{lk['v_mean']:.2f} m/s, {lk['crashes']} crashes: lane changes buy "
            f"{dv:+.2f} m/s"
        )
        if sumo is not None:
            text += (
                f"; sumo {sumo['v_mean']:.2f} m/s, {sumo['crashes']} crashes, "
                f"{sumo['lane_changes']:.1f} changes"
            )
        lines.append(text + ".")
    return lines


NONE_AT = 1.2  # the "none" column sits at 1.2 x the largest TTC of the panel
NONE_JITTER = 0.04  # its points spread over +-4% of that x (fixed seed: no overlap)


def ttc_positions(ttc: pd.Series, none_x: float, seed: int = 0) -> pd.Series:
    """x of each episode: its min TTC [s], or, without one (SUMO's lane never closed in),
    the "none" column at none_x, spread deterministically so the points stay apart."""
    rng = np.random.default_rng(seed)
    spread = pd.Series(
        none_x * (1.0 + rng.uniform(-NONE_JITTER, NONE_JITTER, len(ttc))), index=ttc.index
    )
    return ttc.where(ttc.notna(), spread)


def figure(df: pd.DataFrame, out_dir: Path) -> Path:
    """Mean speed against the min TTC in the EV's lane, per episode; an episode without
    a TTC (no closing vehicle) is in a "none" column right of the axis, not at a value."""
    scenarios = sorted(df["scenario"].unique())
    fig, axes = plt.subplots(1, len(scenarios), figsize=(5.2 * len(scenarios), 4.2), squeeze=False)
    colors = dict(zip(ORDER, plt.rcParams["axes.prop_cycle"].by_key()["color"]))
    for ax, scenario in zip(axes[0], scenarios):
        g = df[(df["scenario"] == scenario) & (df["status"] == OK)]
        largest = g["min_ttc_lane_s"].max()
        none_x = NONE_AT * (largest if np.isfinite(largest) and largest > 0 else 10.0)
        for k, name in enumerate(ORDER):
            h = g[g["variant"] == name]
            if not len(h):
                continue
            x = ttc_positions(h["min_ttc_lane_s"], none_x, seed=k)
            none = int(h["min_ttc_lane_s"].isna().sum())
            ax.scatter(
                x,
                h["v_mean_stretch_mps"],
                s=14,
                alpha=0.6,
                color=colors[name],
                label=f"{name} ({int(h['crashed'].sum())} crashes, {none} none)",
            )
            crashed = h["crashed"].astype(bool)
            ax.scatter(
                x[crashed],
                h.loc[crashed, "v_mean_stretch_mps"],
                marker="x",
                s=40,
                color=colors[name],
            )
        separator = none_x / (1 + 2 * NONE_JITTER)
        ax.axvline(separator, color="grey", lw=0.8, ls=":")
        ax.set_xlim(0.0, none_x * (1 + 3 * NONE_JITTER))
        ticks = [t for t in MaxNLocator(6).tick_values(0.0, separator) if 0 <= t < separator]
        ax.set_xticks(ticks + [none_x], [f"{t:g}" for t in ticks] + ["none"])
        ax.set_title(scenario)
        ax.set_xlabel("min time to collision in the EV's lane [s]")
        ax.set_ylabel("mean speed over the episode [m/s]")
        ax.legend(fontsize=7)
    fig.suptitle("Experiment 3: speed vs min TTC per episode (x: crash; none: no TTC)")
    fig.tight_layout()
    path = out_dir / "exp3_speed_ttc.png"
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def write(df: pd.DataFrame, out_dir: Path) -> pd.DataFrame:
    lanes = df[df["scenario"] != YIELD_SCENARIO]  # the Yield study has its own table
    table = summarise(lanes)
    table.to_csv(out_dir / "exp3_lanes.csv", index=False)
    shown = table.copy()
    shown["v_mean"] = [
        f"{v:.2f} [{lo:.2f}, {hi:.2f}]"
        for v, lo, hi in zip(table["v_mean"], table["v_lo"], table["v_hi"])
    ]
    cols = [
        "scenario",
        "traffic_density",
        "sensor_range_m",
        "planner",
        "n",
        "crashes",
        "v_mean",
        "min_ttc_median_s",
        "min_ttc_p10_s",
        "lane_changes",
        "unsafe_lane_changes",
        "aborted_lane_changes",
        "time_lane0_share",
        "time_lane1_share",
        "time_lane2_share",
    ]
    text = [
        "# Experiment 3: lane changes under uncertainty (issue 12)",
        "",
        "Per scenario, traffic density [veh/km/lane], sensor range [m] and planner: "
        "episodes, crashes, mean speed over the episode with its 95% CI, min time to "
        "collision in the EV's lane (median and 10th percentile over episodes; none "
        "closing: empty), lane changes per episode, unsafe and aborted changes (totals), "
        "share of time in each lane. Metrics: docs/metrics.md; planners: "
        "runners/paper/exp3.py.",
        "",
        markdown_table(shown[cols]),
        "",
        "## What lane changes buy",
        "",
        "Rule: RA-QMDP (lane changes) against the LaneKeep-only RA-QMDP, the same "
        "planner, belief and cost, seed-matched.",
        "",
        *verdicts(table),
        "",
    ]
    text += _yield_section(df, out_dir)
    (out_dir / "exp3_lanes.md").write_text("\n".join(text))
    figure(lanes, out_dir)
    return table


def _yield_section(df: pd.DataFrame, out_dir: Path) -> list[str]:
    """The Yield study's lines of exp3_lanes.md and its exp3_yield.csv (none without its
    rows)."""
    ytable, ylines = yield_table(df)
    if not len(ytable):
        return []
    ytable.to_csv(out_dir / "exp3_yield.csv", index=False)
    shown = ytable.copy()
    shown["headway_s"] = [
        f"{v:.2f} [{lo:.2f}, {hi:.2f}]"
        for v, lo, hi in zip(ytable["headway_s"], ytable["headway_lo"], ytable["headway_hi"])
    ]
    return [
        "## Yield on experiment 2's ramp",
        "",
        "Experiment 2's scenario (no lane to move to) with the five LaneKeep "
        "intervals (lane-keep: experiment 2's own rows) and with Yield added "
        "(lane-keep-yield; docs/lanes.md), the same seeds; headway at the merge "
        "with its 95% CI, mean speed to the merge.",
        "",
        markdown_table(
            shown[
                [
                    "actions",
                    "planner",
                    "n",
                    "crashes",
                    "headway_s",
                    "v_mean",
                    "min_time_headway_s",
                ]
            ]
        ),
        "",
        *ylines,
        "",
    ]


def readme_lines(out: Path) -> list[str]:
    path = out / "exp3_lanes.md"
    if not path.exists():
        return []
    verdict = path.read_text().split("## What lane changes buy", 1)[-1].strip()
    verdict = verdict.replace("## Yield on experiment 2's ramp", "### Yield on experiment 2's ramp")
    return [
        "## Experiment 3: lane changes (beyond the paper)",
        "",
        "Files: `exp3_episodes.csv`, `exp3_lanes.md/.csv` (per scenario, density, range "
        "and planner), `exp3_speed_ttc.png` (speed vs min TTC). Scenarios: "
        "stationary-object-lanes, dense-highway, highway-ramp-lanes (docs/scenarios.md); "
        "the model of a lane change: docs/lanes.md.",
        "",
        verdict,
        "",
    ]
