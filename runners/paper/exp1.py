"""Experiment 1 (paper section 4.1): stationary object beyond sensor range.

Episodes: (a) sensor range R x {MCTS-P0, MCTS-P1, RA-QMDP(0.01, 1)} x seeds; (b) the
paper's Table 1 at R = 60 m (alpha in {0, 0.01, 0.1} with epsilon 1; epsilon in
{0, 0.2, 0.5} with alpha 0.01); (c) the detection curve's width k swept once at R = 60 m.
Outputs (results/): exp1_episodes.csv, exp1_range_summary.{csv,md}, exp1_table1.{csv,md},
exp1_detection_width.{csv,md}, exp1_fig1_velocity_jerk.png, exp1_speed_r60.png.
"""

from __future__ import annotations

from functools import lru_cache
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd

from raqmdp.params import IDMParams
from raqmdp.tree.models import safe_distance

from ..sweeps.statuses import OK, latest
from .plots import speed_over_time
from .stats import fmt_ci, markdown_table, mean_ci, proportion_ci
from .study_grids import axis, grid_configs

SCENARIO = "stationary-object"
GRIDS = ("exp1_range.toml", "exp1_alpha.toml", "exp1_epsilon.toml", "exp1_width.toml")
RANGES_QUICK_M = (40, 60, 80, 120)
PLANNERS = ("mcts-p0", "mcts-p1", "ra-qmdp")
LABELS = {"mcts-p0": "MCTS-P0", "mcts-p1": "MCTS-P1", "ra-qmdp": "RA-QMDP(0.01, 1)"}
TABLE1 = (  # (alpha, epsilon, paper v_mean, paper s*(v_mean, 0), paper max |jerk|)
    (0.1, 1.0, 18.93, 51.99, 4.0),
    (0.01, 1.0, 19.17, 53.19, 3.0),
    (0.0, 1.0, 23.17, 75.86, 3.6),
    (0.01, 0.5, 13.67, 28.58, 2.7),
    (0.01, 0.2, 16.42, 39.95, 4.1),
    (0.01, 0.0, 16.48, 40.22, 5.5),
)
TABLE_RANGE_M = 60.0


@lru_cache(maxsize=None)
def ranges_m() -> tuple[int, ...]:
    """Experiment 1's sensor ranges R [m], from its grid file (read when first asked)."""
    return tuple(int(r) for r in axis("exp1_range.toml", "sensor_range_m"))


def main_rows(df: pd.DataFrame) -> pd.Series:
    """The rows of the paper's main comparison: baselines, and RA-QMDP(0.01, 1)."""
    return ((df["planner"] != "ra-qmdp") | (df["alpha"] == 0.01)) & (df["epsilon"] == 1.0)


def configs(seeds: int, quick: bool) -> list[dict]:
    """Every episode of experiment 1: the grid files are the one source (`GRIDS`), with the
    seeds 0..seeds-1 and, for --quick, R in RANGES_QUICK_M."""
    quick_ranges = {"sensor_range_m": tuple(float(r) for r in RANGES_QUICK_M)} if quick else {}
    return [
        c
        for name in GRIDS
        for c in grid_configs(
            name, seeds=tuple(range(seeds)), **(quick_ranges if name == "exp1_range.toml" else {})
        )
    ]


def _load(path: Path) -> pd.DataFrame:
    df = latest(pd.read_csv(path))  # last row per episode, old statuses normalized
    for col in (
        "alpha",
        "epsilon",
        "sensor_range_m",
        "detection_width_m",
        "v_mean_mps",
        "max_abs_jerk_mps3",
        "max_abs_jerk_20hz_mps3",
        "min_gap_m",
        "s_star_v_mean_m",
        "first_detection_gap_m",
    ):
        df[col] = pd.to_numeric(df[col], errors="coerce")
    df["crashed"] = df["crashed"].astype(str).str.lower() == "true"
    return df


def _summarise(group: pd.DataFrame) -> dict:
    ok = group[group["status"] == OK]  # finished episodes; failures are counted apart
    v = mean_ci(ok["v_mean_mps"])
    j = mean_ci(ok["max_abs_jerk_mps3"])
    j20 = mean_ci(ok["max_abs_jerk_20hz_mps3"])
    crash = proportion_ci(int(ok["crashed"].sum()), len(ok))
    gap = mean_ci(ok.loc[~ok["crashed"], "min_gap_m"])
    det = mean_ci(ok["first_detection_gap_m"])
    return {
        "episodes": len(group),
        "failed": int((group["status"] != OK).sum()),
        "crashes": int(ok["crashed"].sum()),
        "crash_share": crash[0],
        "v_mean_mps": v[0],
        "v_mean_lo": v[1],
        "v_mean_hi": v[2],
        "s_star_v_mean_m": safe_distance(v[0], 0.0) if v[3] else float("nan"),
        "max_abs_jerk_mps3": j[0],
        "jerk_lo": j[1],
        "jerk_hi": j[2],
        "max_abs_jerk_20hz_mps3": j20[0],
        "min_gap_m": gap[0],
        "first_detection_gap_m": det[0],
    }


def summaries(df: pd.DataFrame, out_dir: Path) -> dict[str, pd.DataFrame]:
    """The range sweep, Table 1 and the detection width's tables (csv and md) in out_dir."""
    width = df["detection_width_m"].fillna(3.0)
    return {
        "by_range": _range_summary(df, width, out_dir),
        "table1": _table1(df, width, out_dir),
        "widths": _detection_widths(df, out_dir),
    }


def _range_summary(df: pd.DataFrame, width: pd.Series, out_dir: Path) -> pd.DataFrame:
    """Per planner and sensor range, at the paper's detection width (Fig. 1's numbers)."""
    main = df[(width == 3.0) & main_rows(df)]
    rows = []
    for (planner, r), g in main.groupby(["planner", "sensor_range_m"]):
        rows.append({"planner": planner, "sensor_range_m": r, **_summarise(g)})
    by_range = pd.DataFrame(rows).sort_values(["planner", "sensor_range_m"])
    by_range.to_csv(out_dir / "exp1_range_summary.csv", index=False)
    md = by_range.assign(
        v_mean=[
            fmt_ci(a, b, c)
            for a, b, c in zip(by_range.v_mean_mps, by_range.v_mean_lo, by_range.v_mean_hi)
        ],
        jerk=[
            fmt_ci(a, b, c)
            for a, b, c in zip(by_range.max_abs_jerk_mps3, by_range.jerk_lo, by_range.jerk_hi)
        ],
    )[
        [
            "planner",
            "sensor_range_m",
            "episodes",
            "crashes",
            "v_mean",
            "s_star_v_mean_m",
            "jerk",
            "max_abs_jerk_20hz_mps3",
            "min_gap_m",
            "first_detection_gap_m",
        ]
    ]
    (out_dir / "exp1_range_summary.md").write_text(
        "# Experiment 1: sensor range sweep (mean [95% CI] over seeds)\n\n"
        "v_mean in m/s, jerk = max |jerk| of the 2 Hz-sampled acceleration in m/s^3, "
        "20 Hz jerk beside it; min_gap over episodes without a crash.\n\n" + markdown_table(md)
    )
    return by_range


def _table1(df: pd.DataFrame, width: pd.Series, out_dir: Path) -> pd.DataFrame:
    """The paper's Table 1 (RA-QMDP's alpha and epsilon at R = 60 m) beside ours."""
    rows = []
    at60 = df[
        (df["planner"] == "ra-qmdp") & (df["sensor_range_m"] == TABLE_RANGE_M) & (width == 3.0)
    ]
    for alpha, epsilon, pv, ps, pj in TABLE1:
        g = at60[(at60["alpha"] == alpha) & (at60["epsilon"] == epsilon)]
        s = _summarise(g)
        s_star = mean_ci(g["s_star_v_mean_m"])
        rows.append(
            {
                "alpha": alpha,
                "epsilon": epsilon,
                "paper_v_mean_mps": pv,
                "paper_s_star_m": ps,
                "paper_max_abs_jerk_mps3": pj,
                **s,
                "s_star_episode_mean_m": s_star[0],
                "s_star_lo": s_star[1],
                "s_star_hi": s_star[2],
            }
        )
    table1 = pd.DataFrame(rows)
    table1.to_csv(out_dir / "exp1_table1.csv", index=False)
    md = pd.DataFrame(
        {
            "alpha": table1.alpha,
            "epsilon": table1.epsilon,
            "paper v_mean": table1.paper_v_mean_mps,
            "ours v_mean": [
                fmt_ci(a, b, c)
                for a, b, c in zip(table1.v_mean_mps, table1.v_mean_lo, table1.v_mean_hi)
            ],
            "paper s*(v,0)": table1.paper_s_star_m,
            "ours s*(v,0) (per-episode mean)": [
                fmt_ci(a, b, c)
                for a, b, c in zip(table1.s_star_episode_mean_m, table1.s_star_lo, table1.s_star_hi)
            ],
            "paper max abs jerk": table1.paper_max_abs_jerk_mps3,
            "ours max abs jerk (2 Hz)": [
                fmt_ci(a, b, c)
                for a, b, c in zip(table1.max_abs_jerk_mps3, table1.jerk_lo, table1.jerk_hi)
            ],
            "ours 20 Hz jerk": table1.max_abs_jerk_20hz_mps3,
            "crashes": [f"{c}/{n}" for c, n in zip(table1.crashes, table1.episodes)],
        }
    )
    (out_dir / "exp1_table1.md").write_text(
        f"# Experiment 1: the paper's Table 1 at R = {TABLE_RANGE_M:g} m\n\n"
        "RA-QMDP(alpha, epsilon); ours = mean [95% CI] over seeds; units m/s, m, m/s^3.\n\n"
        + markdown_table(md)
    )
    return table1


def _detection_widths(df: pd.DataFrame, out_dir: Path) -> pd.DataFrame:
    """Per planner and detection curve width k at R = 60 m."""
    rows = []
    at = df[df["sensor_range_m"] == TABLE_RANGE_M]
    at = at[main_rows(at)]
    for (planner, k), g in at.assign(k=at["detection_width_m"].fillna(3.0)).groupby(
        ["planner", "k"]
    ):
        rows.append({"planner": planner, "detection_width_m": k, **_summarise(g)})
    widths = pd.DataFrame(rows)
    widths.to_csv(out_dir / "exp1_detection_width.csv", index=False)
    (out_dir / "exp1_detection_width.md").write_text(
        f"# Experiment 1: the detection curve's width k at R = {TABLE_RANGE_M:g} m\n\n"
        + markdown_table(
            widths[
                [
                    "planner",
                    "detection_width_m",
                    "episodes",
                    "crashes",
                    "v_mean_mps",
                    "max_abs_jerk_mps3",
                    "first_detection_gap_m",
                    "min_gap_m",
                ]
            ]
        )
    )
    return widths


def rss_safe_speed(range_m: float, params: IDMParams = IDMParams()) -> float:
    """The speed v with s*(v, 0) = R (paper eq. 8) [m/s]: faster than it, the EV cannot
    stop for an object first seen at the sensor range R (bisection; s* grows with v)."""
    low, high = 0.0, 100.0
    if float(safe_distance(low, 0.0, params)) >= range_m:
        return 0.0
    for _ in range(60):
        mid = 0.5 * (low + high)
        low, high = (mid, high) if float(safe_distance(mid, 0.0, params)) < range_m else (low, mid)
    return 0.5 * (low + high)


def figure1(by_range: pd.DataFrame, out_dir: Path) -> None:
    fig = figure1_figure(by_range)
    fig.savefig(out_dir / "exp1_fig1_velocity_jerk.png", dpi=130)
    plt.close(fig)


def figure1_figure(by_range: pd.DataFrame):
    """The paper's Fig. 1 (velocity vs jerk as R varies) as two panels against R: mean EV
    speed and max |jerk| per planner, mean and 95% CI over seeds; planners side by side
    at each R; a cross marks a range where some episodes crashed."""
    fig, (speed_ax, jerk_ax) = plt.subplots(2, 1, figsize=(7.5, 7), sharex=True)
    ranges = sorted(by_range["sensor_range_m"].unique()) if len(by_range) else []
    if ranges:
        grid = np.linspace(min(ranges), max(ranges), 200)
        speed_ax.plot(
            grid,
            [rss_safe_speed(r) for r in grid],
            color="grey",
            lw=1,
            ls="--",
            label="RSS-safe speed: s*(v, 0) = R",
        )
    dodge = 0.012 * (max(ranges) - min(ranges)) if len(ranges) > 1 else 0.0
    for i, (planner, marker) in enumerate(zip(PLANNERS, "osD")):
        g = by_range[by_range["planner"] == planner].sort_values("sensor_range_m")
        if g.empty:
            continue
        x = g["sensor_range_m"] + (i - 1) * dodge
        line = speed_ax.errorbar(
            x,
            g["v_mean_mps"],
            yerr=[g["v_mean_mps"] - g["v_mean_lo"], g["v_mean_hi"] - g["v_mean_mps"]],
            marker=marker,
            ms=5,
            capsize=3,
            label=LABELS[planner],
        )
        jerk_ax.errorbar(
            x,
            g["max_abs_jerk_mps3"],
            yerr=[g["max_abs_jerk_mps3"] - g["jerk_lo"], g["jerk_hi"] - g["max_abs_jerk_mps3"]],
            marker=marker,
            ms=5,
            capsize=3,
            color=line[0].get_color(),
            label=LABELS[planner],
        )
        crashed = g["crash_share"] > 0
        if crashed.any():
            speed_ax.scatter(
                x[crashed],
                g.loc[crashed, "v_mean_mps"],
                marker="x",
                s=60,
                color="red",
                zorder=4,
                label="some episodes crashed" if i == 0 else None,
            )
    speed_ax.set_ylabel("mean EV speed before detection [m/s]", fontsize=9)
    speed_ax.set_title(
        "Experiment 1: speed and jerk against the sensor range R\n(mean and 95% CI over seeds)",
        fontsize=10,
    )
    speed_ax.legend(fontsize=8, loc="lower right")
    jerk_ax.set_ylabel("max |jerk| (2 Hz-sampled) [m/s$^3$]", fontsize=9)
    jerk_ax.set_xlabel("sensor range R [m] (10% detection probability)")
    for ax in (speed_ax, jerk_ax):
        ax.grid(alpha=0.3)
        for r in ranges:  # each R's band: its planners' dodged points belong to its tick
            ax.axvspan(r - 1.8 * dodge, r + 1.8 * dodge, color="grey", alpha=0.12, lw=0)
        # a range within 5 m of the previous one is labelled a line lower (50 and 53)
        ax.set_xticks(
            ranges,
            [
                ("\n" if i and r - ranges[i - 1] < 5 else "") + f"{r:g}"
                for i, r in enumerate(ranges)
            ],
            fontsize=8,
        )
    fig.tight_layout()
    return fig


def speed_figure(traces: dict[str, list[dict]], out_dir: Path, seed: int) -> None:
    speed_over_time(
        traces,
        LABELS,
        f"Experiment 1: EV speed, R = {TABLE_RANGE_M:g} m, seed {seed}",
        out_dir / "exp1_speed_r60.png",
    )


def trace_configs(seed: int = 0) -> dict[str, dict]:
    return {
        p: {
            "scenario": SCENARIO,
            "planner": p,
            "epsilon": 1.0,
            "sensor_range_m": TABLE_RANGE_M,
            "seed": seed,
        }
        for p in PLANNERS
    }
