"""Experiment 2 (paper section 4.2): highway ramp with limited field of view.

Episodes: a Monte Carlo study, seed-matched, of MCTS-Genie, MCTS-Noisy and
RA-QMDP(0.01, 1) (all epsilon 1, so they differ only in belief); the paper's realization
(the first seed whose first 20 standardized speed-noise draws average -0.4 or less, chosen
on the draws, never on the outcome); a sweep of the EV's start offset (the dilemma).
Outputs (results/): exp2_episodes.csv, exp2_table2.{csv,md}, exp2_mc_summary.{csv,md},
exp2_paired.{csv,md}, exp2_offset_sweep.{csv,md,png}, exp2_fig3_speed.png,
exp2_distributions.png.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd

from ..sweeps.statuses import OK, latest
from .plots import merge_over_time
from .stats import fmt_ci, markdown_table, mean_ci, proportion_ci
from .study_grids import grid_configs

SCENARIO = "highway-ramp"
PLANNERS = ("mcts-genie", "mcts-noisy", "ra-qmdp")
LABELS = {"mcts-genie": "MCTS-Genie", "mcts-noisy": "MCTS-Noisy", "ra-qmdp": "RA-QMDP(0.01, 1)"}
PAPER_TABLE2 = {  # metric -> (Genie, Noisy, RA-QMDP)
    "gap_at_merge_m": (28.57, 15.8, 30.67),
    "headway_at_merge_s": (1.27, 0.54, 1.41),
    "max_abs_jerk_mps3": (2.0, 6.8, 4.0),
    "ev_speed_at_merge_mps": (19.64, 20.38, 18.32),
    "mv_speed_at_merge_mps": (25.46, 25.46, 25.46),
}
METRICS = (
    "gap_at_merge_m",
    "headway_at_merge_s",
    "ev_speed_at_merge_mps",
    "mv_speed_at_merge_mps",
    "max_abs_jerk_mps3",
    "max_abs_jerk_20hz_mps3",
    "min_time_headway_s",
    "min_gap_m",
)
OFFSETS_QUICK_M = (-5.0, 0.0, 3.0)


def base(planner: str, seed: int) -> dict:
    cfg = {"scenario": SCENARIO, "planner": planner, "epsilon": 1.0, "seed": seed}
    if planner == "ra-qmdp":
        cfg["alpha"] = 0.01  # the baselines are risk-neutral: alpha does not apply
    return cfg


def mc_seeds(n: int, paper_seed: int) -> list[int]:
    seeds = list(range(n))
    if paper_seed not in seeds:
        seeds.append(paper_seed)
    return seeds


def configs(seeds: list[int], offset_seeds: int, quick: bool) -> list[dict]:
    """Every episode of experiment 2: the grid files are the one source (exp2_mc.toml with
    these seeds, exp2_offset.toml with seeds 0..offset_seeds-1, --quick: OFFSETS_QUICK_M)."""
    offsets = {"ego_start_offset_m": tuple(o for o in OFFSETS_QUICK_M if o != 0.0)} if quick else {}
    return grid_configs("exp2_mc.toml", seeds=tuple(seeds)) + grid_configs(
        "exp2_offset.toml", seeds=tuple(range(offset_seeds)), **offsets
    )


def _load(path: Path) -> pd.DataFrame:
    df = latest(pd.read_csv(path))  # last row per episode, old statuses normalized
    for col in METRICS + ("seed", "ego_start_offset_m"):
        df[col] = pd.to_numeric(df[col], errors="coerce")
    df["ego_start_offset_m"] = df["ego_start_offset_m"].fillna(0.0)
    df["crashed"] = df["crashed"].astype(str).str.lower() == "true"
    return df


def table2(df: pd.DataFrame, paper_seed: int, out_dir: Path) -> pd.DataFrame:
    rows = df[(df["seed"] == paper_seed) & (df["ego_start_offset_m"] == 0.0) & (df["status"] == OK)]
    out = []
    for metric, paper in PAPER_TABLE2.items():
        entry = {"metric": metric}
        for planner, value in zip(PLANNERS, paper):
            r = rows[rows["planner"] == planner]
            entry[f"paper {LABELS[planner]}"] = value
            entry[f"ours {LABELS[planner]}"] = float(r[metric].iloc[0]) if len(r) else np.nan
        out.append(entry)
    crashed = {"metric": "crashed"}
    for planner in PLANNERS:
        r = rows[rows["planner"] == planner]
        crashed[f"paper {LABELS[planner]}"] = "no"
        crashed[f"ours {LABELS[planner]}"] = (
            ("yes" if bool(r["crashed"].iloc[0]) else "no") if len(r) else "-"
        )
    out.append(crashed)
    frame = pd.DataFrame(out)
    frame.to_csv(out_dir / "exp2_table2.csv", index=False)
    (out_dir / "exp2_table2.md").write_text(
        f"# Experiment 2: the paper's Table 2 (at the merge point), "
        f"realization seed {paper_seed}\n\n"
        "Seed chosen by the rule: the first seed whose first 20 standardized speed-noise "
        "draws average -0.4 or less (initial MV speed measurements too low).\n\n"
        + markdown_table(frame)
    )
    return frame


def mc_summary(df: pd.DataFrame, out_dir: Path) -> tuple[pd.DataFrame, pd.DataFrame]:
    """The Monte Carlo summary per planner and RA-QMDP's paired differences by seed
    (exp2_mc_summary.csv/.md, exp2_paired.csv), over the episodes at offset 0."""
    mc = df[df["ego_start_offset_m"] == 0.0]
    summary = pd.DataFrame([_planner_summary(mc, planner) for planner in PLANNERS])
    summary.to_csv(out_dir / "exp2_mc_summary.csv", index=False)
    md = pd.DataFrame(
        {
            "planner": [LABELS[p] for p in summary.planner],
            "episodes": summary.episodes,
            "crashes": summary.crashes,
            **{
                m: [fmt_ci(r[m], r[m + "_lo"], r[m + "_hi"]) for _, r in summary.iterrows()]
                for m in METRICS
            },
            "headway < 1 s": [
                f"{r.headway_below_1s} ("
                + fmt_ci(r.headway_below_1s_share, r.headway_below_1s_lo, r.headway_below_1s_hi)
                + ")"
                for r in summary.itertuples()
            ],
        }
    )
    paired = _paired(mc)
    paired.to_csv(out_dir / "exp2_paired.csv", index=False)
    (out_dir / "exp2_mc_summary.md").write_text(
        "# Experiment 2: Monte Carlo over noise seeds (mean [95% CI])\n\n"
        "Seed-matched: the same seed gives every planner the same noise draws. Units m, s, "
        "m/s, m/s^3.\n\n"
        + markdown_table(md)
        + "\n## Paired differences (same seed)\n\n"
        + markdown_table(
            paired.assign(diff=[fmt_ci(r.mean_diff, r.lo, r.hi) for r in paired.itertuples()])[
                ["comparison", "metric", "diff", "pairs", "ra_better_share"]
            ]
        )
    )
    return summary, paired


def _planner_summary(mc: pd.DataFrame, planner: str) -> dict:
    """One planner's row: episodes, crashes, failures, each metric's mean and CI, and the
    merges with a headway below 1 s."""
    g = mc[mc["planner"] == planner]
    done = g[g["status"] == OK]  # finished episodes; failures are counted apart
    entry = {
        "planner": planner,
        "episodes": len(g),
        "crashes": int(done["crashed"].sum()),
        "failed": int(len(g) - len(done)),
    }
    for metric in METRICS:
        m, lo, hi, _ = mean_ci(done[metric])
        entry[metric] = m
        entry[metric + "_lo"] = lo
        entry[metric + "_hi"] = hi
    below = int((done["headway_at_merge_s"] < 1.0).sum())
    share, lo, hi = proportion_ci(below, int(done["headway_at_merge_s"].notna().sum()))
    entry.update(
        {
            "headway_below_1s": below,
            "headway_below_1s_share": share,
            "headway_below_1s_lo": lo,
            "headway_below_1s_hi": hi,
        }
    )
    return entry


def _paired(mc: pd.DataFrame) -> pd.DataFrame:
    """RA-QMDP minus each MCTS baseline, per metric, over the seeds both ran."""
    paired_rows = []
    for other in ("mcts-noisy", "mcts-genie"):
        a = mc[mc["planner"] == "ra-qmdp"].set_index("seed")
        b = mc[mc["planner"] == other].set_index("seed")
        common = a.index.intersection(b.index)
        for metric in (
            "headway_at_merge_s",
            "gap_at_merge_m",
            "min_time_headway_s",
            "max_abs_jerk_mps3",
        ):
            diff = a.loc[common, metric] - b.loc[common, metric]
            m, lo, hi, n = mean_ci(diff)
            paired_rows.append(
                {
                    "comparison": f"RA-QMDP - {LABELS[other]}",
                    "metric": metric,
                    "mean_diff": m,
                    "lo": lo,
                    "hi": hi,
                    "pairs": n,
                    "ra_better_share": float((diff > 0).mean()) if n else np.nan,
                }
            )
    return pd.DataFrame(paired_rows)


def offset_sweep(df: pd.DataFrame, out_dir: Path) -> pd.DataFrame:
    rows = []
    seeds_in_sweep = set(df.loc[df["ego_start_offset_m"] != 0.0, "seed"])
    for (planner, offset), g in df.groupby(["planner", "ego_start_offset_m"]):
        if offset == 0.0:
            g = g[g["seed"].isin(seeds_in_sweep)] if seeds_in_sweep else g
        done = g[g["status"] == OK]  # finished episodes; failures are counted apart
        m, lo, hi, n = mean_ci(done["headway_at_merge_s"])
        gm = mean_ci(done["gap_at_merge_m"])
        rows.append(
            {
                "planner": planner,
                "ego_start_offset_m": offset,
                "mv_lead_at_start_m": 3.0 - offset,
                "episodes": len(g),
                "failed": len(g) - len(done),
                "crashes": int(done["crashed"].sum()),
                "headway_at_merge_s": m,
                "headway_lo": lo,
                "headway_hi": hi,
                "gap_at_merge_m": gm[0],
            }
        )
    sweep = pd.DataFrame(rows).sort_values(["planner", "ego_start_offset_m"])
    sweep.to_csv(out_dir / "exp2_offset_sweep.csv", index=False)
    (out_dir / "exp2_offset_sweep.md").write_text(
        "# Experiment 2: start-offset sweep (the merge dilemma)\n\n"
        "ego_start_offset_m shifts the EV's departPos in the scenario XML; "
        "mv_lead_at_start_m is how far the MV starts ahead of the EV, projected to the merge "
        "point (3 m in the scenario as shipped).\n\n" + markdown_table(sweep)
    )
    fig, ax = plt.subplots(figsize=(7, 4))
    for planner in PLANNERS:
        g = sweep[sweep["planner"] == planner]
        ax.errorbar(
            g["mv_lead_at_start_m"],
            g["headway_at_merge_s"],
            yerr=[
                g["headway_at_merge_s"] - g["headway_lo"],
                g["headway_hi"] - g["headway_at_merge_s"],
            ],
            marker="o",
            capsize=3,
            label=LABELS[planner],
        )
    ax.axhline(1.0, color="grey", lw=0.8, ls="--")
    ax.set_xlabel("MV start lead over the EV, projected to the merge point [m]")
    ax.set_ylabel("time headway at the merge [s]")
    ax.set_title("Experiment 2: headway at the merge vs start geometry")
    ax.grid(alpha=0.3)
    ax.legend()
    fig.tight_layout()
    fig.savefig(out_dir / "exp2_offset_sweep.png", dpi=130)
    plt.close(fig)
    return sweep


def distributions(df: pd.DataFrame, out_dir: Path) -> None:
    fig = distributions_figure(df)
    fig.savefig(out_dir / "exp2_distributions.png", dpi=130)
    plt.close(fig)


def distributions_figure(df: pd.DataFrame):
    """Headway, gap and jerk at the merge per planner over the Monte Carlo seeds: a box
    (mean as a triangle) over every episode's dot."""
    mc = df[(df["ego_start_offset_m"] == 0.0) & (df["status"] == OK)]
    fig, axes = plt.subplots(1, 3, figsize=(11, 4))
    for ax, metric, label in zip(
        axes,
        ("headway_at_merge_s", "gap_at_merge_m", "max_abs_jerk_mps3"),
        ("time headway at merge [s]", "gap at merge [m]", "max |jerk| (2 Hz) [m/s$^3$]"),
    ):
        data = [mc.loc[mc["planner"] == p, metric].dropna().to_numpy() for p in PLANNERS]
        # Every episode is a dot; the box has no flier markers of its own, so an outlier
        # is drawn once.
        ax.boxplot(data, showmeans=True, showfliers=False)
        ax.set_xticks(range(1, len(PLANNERS) + 1), [LABELS[p].split("(")[0] for p in PLANNERS])
        for i, d in enumerate(data, start=1):
            ax.scatter(
                np.full(d.size, i) + np.linspace(-0.15, 0.15, d.size), d, s=6, alpha=0.4, zorder=3
            )
        ax.set_title(label, fontsize=9)
        ax.grid(alpha=0.3)
    from matplotlib.lines import Line2D

    marks = [
        Line2D([], [], color="C1", label="median (line)"),
        Line2D([], [], marker="^", color="C2", ls="none", label="mean (triangle)"),
        Line2D(
            [], [], marker="o", color="grey", alpha=0.5, ls="none", ms=3, label="one episode (dot)"
        ),
    ]
    axes[0].legend(handles=marks, fontsize=7, loc="best")
    fig.suptitle("Experiment 2: distributions over noise seeds")
    fig.tight_layout()
    return fig


def speed_figure(traces: dict[str, list[dict]], out_dir: Path, seed: int) -> None:
    merge_over_time(
        traces,
        LABELS,
        f"Experiment 2: the paper's noise realization (seed {seed}): EV and merging vehicle (MV)",
        out_dir / "exp2_fig3_speed.png",
    )
