"""Experiment 1's sensitivity to the choices the paper leaves open (issue 10, item 2).

Configurations: cost profile (raqmdp/data/cost_profiles.toml) x tree backup x where the
undetected object is placed (`raqmdp.planning.baselines.PHANTOM_MODELS`); in each, the planners of
`VARIANTS` at the sensor ranges `RANGES_M`, seed-matched. Every configuration's claims of
section 4.1 get their verdicts from `runners.paper.claims.exp1_verdicts`, the rules of
results/README.md, plus the trade-off criteria of `tradeoff` (what the testbed must show
for alpha to matter) and the headline numbers at R = 60 m.

Outputs (results/): exp1_sensitivity_episodes.csv, exp1_sensitivity.csv,
exp1_sensitivity.md, exp1_sensitivity.png.
"""

from __future__ import annotations

import math
from pathlib import Path

import matplotlib.pyplot as plt
import pandas as pd

from raqmdp.params import BACKUPS, IDMParams
from raqmdp.tree.models import safe_distance

from ..sweeps.statuses import latest
from .claims import exp1_verdicts
from .exp1 import SCENARIO, TABLE_RANGE_M, _summarise
from .stats import markdown_table

PROFILES = ("calibrated", "testbed-v1", "plain")
PHANTOMS = ("at-range", "spread")
CONFIGURATIONS = tuple(
    {"cost_profile": c, "backup": b, "phantom": p}
    for c in PROFILES
    for b in BACKUPS
    for p in PHANTOMS
)
# (label, planner, alpha, epsilon): the MCTS baselines are risk-neutral (alpha None).
VARIANTS = (
    ("P0", "mcts-p0", None, 1.0),
    ("P1", "mcts-p1", None, 1.0),
    ("RA(0,1)", "ra-qmdp", 0.0, 1.0),
    ("RA(0.01,1)", "ra-qmdp", 0.01, 1.0),
    ("RA(0.1,1)", "ra-qmdp", 0.1, 1.0),
    ("RA(0.01,0)", "ra-qmdp", 0.01, 0.0),
    ("RA(0.01,0.5)", "ra-qmdp", 0.01, 0.5),
)
RANGES_M = (40.0, 60.0, 80.0, 120.0)
SEEDS, SEEDS_QUICK = 5, 2
MARGIN_MPS = 0.5  # "each by more than 0.5 m/s"; P1 monotone "within 0.5 m/s"
V_DESIRED = IDMParams().v_desired_mps


def label(config: dict) -> str:
    return f"{config['cost_profile']}/{config['backup']}/{config['phantom']}"


def configs(seeds: int) -> list[dict]:
    """Every episode of the study. MCTS-P0 has no phantom, so its rows are shared by
    both phantom models (the key is left out and the episode runs once)."""
    out = []
    for conf in CONFIGURATIONS:
        for _, planner, alpha, epsilon in VARIANTS:
            if planner == "mcts-p0" and conf["phantom"] != PHANTOMS[0]:
                continue
            for r in RANGES_M:
                for seed in range(seeds):
                    cfg = {
                        "scenario": SCENARIO,
                        "planner": planner,
                        "epsilon": epsilon,
                        "sensor_range_m": r,
                        "seed": seed,
                        "cost_profile": conf["cost_profile"],
                        "backup": conf["backup"],
                    }
                    if alpha is not None:
                        cfg["alpha"] = alpha
                    if planner != "mcts-p0":
                        cfg["phantom"] = conf["phantom"]
                    out.append(cfg)
    return out


def load(path: Path) -> pd.DataFrame:
    df = latest(pd.read_csv(path))  # last row per episode; failures are counted apart
    for col in (
        "alpha",
        "epsilon",
        "sensor_range_m",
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


def _variant(df: pd.DataFrame, conf: dict, planner: str, alpha: float, epsilon: float):
    sel = (
        (df["cost_profile"] == conf["cost_profile"])
        & (df["backup"] == conf["backup"])
        & (df["planner"] == planner)
        & (df["epsilon"] == epsilon)
    )
    if alpha is not None:
        sel &= df["alpha"] == alpha
    if planner != "mcts-p0":
        sel &= df["phantom"] == conf["phantom"]
    return df[sel]


def tradeoff(by: dict[str, pd.DataFrame]) -> dict:
    """The criteria under which alpha shows the paper's trade-off (issue 10):

    a. at R = 60 m, s*(v_mean) <= R for RA(0.01, 1) and > R for RA(0, 1);
    b. v(P0) > v(RA(0.01, 1)) > v(P1), each by more than 0.5 m/s, at every R where P0 does
       not crash (also counted where s*(v_desired) > R, i.e. where P1 has a reason to be
       slower than v_desired at all: s*(29.17, 0) = 117.4 m);
    c. P1 and every RA-QMDP variant never crash;
    d. P1's speed is non-decreasing in R within 0.5 m/s.
    by: label -> summary by sensor_range_m (index) with v_mean_mps, crash_share, crashes.
    """
    p0, p1, ra = by["P0"], by["P1"], by["RA(0.01,1)"]
    r60 = TABLE_RANGE_M
    s_ra = safe_distance(by["RA(0.01,1)"].loc[r60, "v_mean_mps"], 0.0)
    s_ra0 = safe_distance(by["RA(0,1)"].loc[r60, "v_mean_mps"], 0.0)
    a = bool(s_ra <= r60 < s_ra0)
    safe = p0.index[p0["crashes"] == 0]
    order = (p0["v_mean_mps"] > ra["v_mean_mps"] + MARGIN_MPS) & (
        ra["v_mean_mps"] > p1["v_mean_mps"] + MARGIN_MPS
    )
    b_hits, b_n = int(order[safe].sum()), len(safe)
    need = [r for r in safe if safe_distance(V_DESIRED, 0.0) > r]
    b_need = int(order[need].sum())
    crashes = int(p1["crashes"].sum()) + sum(
        int(by[k]["crashes"].sum()) for k in by if k.startswith("RA")
    )
    v1 = p1["v_mean_mps"].sort_index().to_numpy()
    d = bool(all(v1[i + 1] >= v1[i] - MARGIN_MPS for i in range(len(v1) - 1)))
    return {
        "a_alpha_crosses_r": a,
        "b_order_hits": b_hits,
        "b_order_ranges": b_n,
        "b_order_hits_where_needed": b_need,
        "b_order_ranges_where_needed": len(need),
        "c_p1_ra_crashes": crashes,
        "d_p1_monotone": d,
        "all_shown": bool(a and b_hits == b_n and crashes == 0 and d),
        "all_shown_where_needed": bool(a and b_need == len(need) and crashes == 0 and d),
    }


def analyse(df: pd.DataFrame) -> tuple[pd.DataFrame, dict[str, dict[str, pd.DataFrame]]]:
    """One row per configuration (verdicts, criteria, headline numbers), and the
    per-variant summaries by sensor range (for the figure)."""
    rows, curves = [], {}
    for conf in CONFIGURATIONS:
        by: dict[str, pd.DataFrame] = {}
        for name, planner, alpha, epsilon in VARIANTS:
            g = _variant(df, conf, planner, alpha, epsilon)
            summ = [
                {"sensor_range_m": r, **_summarise(gr)} for r, gr in g.groupby("sensor_range_m")
            ]
            by[name] = pd.DataFrame(summ).set_index("sensor_range_m") if summ else None
        if any(v is None or TABLE_RANGE_M not in v.index for v in by.values()):
            continue  # not run (yet)
        curves[label(conf)] = by
        rng = pd.concat(
            [
                by[k].assign(planner=p).reset_index()
                for k, p in (("P0", "mcts-p0"), ("P1", "mcts-p1"), ("RA(0.01,1)", "ra-qmdp"))
            ]
        )
        t1 = pd.DataFrame(
            [
                {"alpha": alpha, "epsilon": epsilon, **by[name].loc[TABLE_RANGE_M].to_dict()}
                for name, planner, alpha, epsilon in VARIANTS
                if planner == "ra-qmdp"
            ]
        )
        row = {"configuration": label(conf), **conf}
        for claim, verdict, _ in exp1_verdicts(rng, t1):
            row[claim] = verdict.replace("*", "")
        row.update(tradeoff(by))
        for name, *_ in VARIANTS:
            v = by[name].loc[TABLE_RANGE_M, "v_mean_mps"]
            row[f"v60 {name}"] = v
            row[f"s60 {name}"] = safe_distance(v, 0.0) if math.isfinite(v) else math.nan
            row[f"jerk60 {name}"] = by[name].loc[TABLE_RANGE_M, "max_abs_jerk_mps3"]
        rows.append(row)
    return pd.DataFrame(rows), curves


def write(df: pd.DataFrame, out_dir: Path) -> pd.DataFrame:
    table, curves = analyse(df)
    table.to_csv(out_dir / "exp1_sensitivity.csv", index=False)
    if table.empty:
        (out_dir / "exp1_sensitivity.md").write_text("# Experiment 1 sensitivity: not run\n")
        return table
    claims = [
        "p0_v_desired",
        "p0_worst_jerk",
        "p0_crash_below_53",
        "p1_lower",
        "p1_least_jerk",
        "ra_between",
        "alpha_crosses_r",
        "alpha_slower",
        "epsilon_unstable",
    ]
    verdicts = table[["configuration"] + claims].copy()
    crit = _criteria_table(table)
    names = [n for n, *_ in VARIANTS]
    head, eps = _headline_tables(table, names)
    seeds = int(
        df.groupby(["planner", "sensor_range_m", "cost_profile", "backup"])["seed"].nunique().min()
    )
    text = [
        "# Experiment 1: sensitivity to the choices the paper leaves open",
        "",
        f"Configurations: cost profile x backup x phantom placement; planners "
        f"{', '.join(names)}; R in {', '.join(f'{r:g}' for r in RANGES_M)} m; {seeds} "
        "seeds each (written by `raqmdp reproduce`; runners/paper/sensitivity.py).",
        "",
        "## Claims of section 4.1 (the rules of results/README.md)",
        "",
        markdown_table(verdicts),
        "## The trade-off criteria",
        "",
        "a: s*(v_mean) <= 60 m for RA(0.01,1) and > 60 m for RA(0,1); b: v(P0) > "
        "v(RA(0.01,1)) > v(P1), each by > 0.5 m/s, at the ranges where P0 does not crash "
        "(and among them where s*(v_desired, 0) = 117.4 m > R); c: crashes of P1 and of every "
        "RA-QMDP variant; d: P1's speed non-decreasing in R within 0.5 m/s.",
        "",
        markdown_table(crit),
        "## Headline numbers at R = 60 m: v_mean [m/s] (s*(v_mean, 0) [m])",
        "",
        markdown_table(head),
        "## Epsilon at R = 60 m, alpha = 0.01: v_mean [m/s] / max |jerk| [m/s^3]",
        "",
        markdown_table(eps),
    ]
    (out_dir / "exp1_sensitivity.md").write_text("\n".join(text))
    figure(curves, out_dir)
    return table


def _criteria_table(table: pd.DataFrame) -> pd.DataFrame:
    """The trade-off criteria a-d per configuration, as exp1_sensitivity.md shows them."""
    return table.assign(
        a=table["a_alpha_crosses_r"].map({True: "yes", False: "no"}),
        b=[
            f"{h}/{n} ({hn}/{nn} where s*(v_des) > R)"
            for h, n, hn, nn in zip(
                table.b_order_hits,
                table.b_order_ranges,
                table.b_order_hits_where_needed,
                table.b_order_ranges_where_needed,
            )
        ],
        c=table["c_p1_ra_crashes"],
        d=table["d_p1_monotone"].map({True: "yes", False: "no"}),
        shown=[
            ("yes" if x else ("where needed" if y else "no"))
            for x, y in zip(table.all_shown, table.all_shown_where_needed)
        ],
    )[["configuration", "a", "b", "c", "d", "shown"]]


def _headline_tables(table: pd.DataFrame, names: list[str]) -> tuple[pd.DataFrame, pd.DataFrame]:
    """At R = 60 m: each planner's v_mean (s*), and epsilon's v_mean / max |jerk|."""
    head = pd.DataFrame(
        {
            "configuration": table["configuration"],
            **{
                n: [f"{v:.2f} ({s:.1f})" for v, s in zip(table[f"v60 {n}"], table[f"s60 {n}"])]
                for n in names
            },
        }
    )
    eps = pd.DataFrame(
        {
            "configuration": table["configuration"],
            **{
                f"{n} v / jerk": [
                    f"{v:.2f} / {j:.1f}" for v, j in zip(table[f"v60 {n}"], table[f"jerk60 {n}"])
                ]
                for n in ("RA(0.01,0)", "RA(0.01,0.5)", "RA(0.01,1)")
            },
        }
    )
    return head, eps


def figure(curves: dict[str, dict[str, pd.DataFrame]], out_dir: Path) -> None:
    n = len(curves)
    cols = 4
    rows = max(1, math.ceil(n / cols))
    fig, axes = plt.subplots(
        rows, cols, figsize=(3.6 * cols, 3.2 * rows), sharex=True, sharey=True, squeeze=False
    )
    styles = dict(
        zip([n for n, *_ in VARIANTS], ["k-o", "b-s", "r--^", "r-D", "m-v", "g:x", "c-.+"])
    )
    for ax, (name, by) in zip(axes.flat, curves.items()):
        for variant, summ in by.items():
            s = summ.sort_index()
            ax.plot(s.index, s["v_mean_mps"], styles[variant], ms=4, lw=1.2, label=variant)
        ax.set_title(name, fontsize=9)
        ax.grid(alpha=0.3)
    for ax in axes.flat[n:]:
        ax.set_visible(False)
    for ax in axes[-1]:
        ax.set_xlabel("sensor range R [m]")
    for ax in axes[:, 0]:
        ax.set_ylabel("mean speed before detection [m/s]")
    axes.flat[0].legend(fontsize=7, loc="lower right")
    fig.suptitle(
        "Experiment 1 sensitivity: speed vs R per planner (cost profile / backup / phantom)",
        fontsize=11,
    )
    fig.tight_layout()
    fig.savefig(out_dir / "exp1_sensitivity.png", dpi=110)
    plt.close(fig)
