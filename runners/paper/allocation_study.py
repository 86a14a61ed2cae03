"""Spending the queries where the risk is: agreement and regret vs budget (issue 14, part 1).

A fixed set of beliefs recorded from real episodes of both experiments' scenarios and of
the lane scenarios (each decided with its episode's action space)
(tests/data/recorded_beliefs.json, made by `python -m runners.paper.allocation_study
--record`) is decided by RA-QMDP(0.01) with each query-spending rule at budgets of 2K, 5K,
10K and 20K queries, and by a reference with 10x the paper's budget (200K queries,
epsilon = 1, even split). Agreement: the share of beliefs whose chosen action is the
reference's; regret: the reference's score of its own choice minus its score of the
chosen action (cost units, >= 0). The beliefs come in two halves (`halves`): the settings
of root_rule "halving" were chosen on the tuning half (`runners.paper.halving_calibration`),
the figures that judge it are the held-out half's. Outputs (results/): allocation.csv,
allocation.md, allocation.png; `raqmdp reproduce --only allocation`.
"""

from __future__ import annotations

import argparse
import math
import os
import sys
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd

from raqmdp import Belief, PlannerConfig, RAQMDPPlanner
from raqmdp.actions import ACTION_SPACES
from raqmdp.planning.allocation import HALVING, HalvingSettings

# The beliefs, their halves and their recording live in recorded_beliefs.py; the study's
# users (halving_calibration, the tests, docs/allocation.md) name them from here too.
from .recorded_beliefs import (
    BELIEFS_PATH,
    HALF_BLOCK,
    HALF_SEED,
    halves,
    load_beliefs,
    record,
)
from .stats import markdown_table

BUDGETS = (2_000, 5_000, 10_000, 20_000)
REFERENCE_QUERIES = 200_000
RULES = {  # name -> PlannerConfig fields
    "epsilon 0": {"epsilon": 0.0},
    "epsilon 0.5": {"epsilon": 0.5},
    "epsilon 1": {"epsilon": 1.0},
    "racing": {"root_rule": "racing"},
    "adaptive split": {"split": "adaptive"},
    "racing + adaptive split": {"root_rule": "racing", "split": "adaptive"},
    "halving": {"root_rule": "halving"},  # the settings chosen on the tuning half (HALVING)
}
if HALVING != HalvingSettings():  # and Karnin's own, untuned, beside them
    RULES["halving, Karnin's settings"] = {"root_rule": "halving", "halving": HalvingSettings()}
NEW_RULES = ("racing", "adaptive split", "racing + adaptive split", "halving")


# ------------------------------------------------------------------ the study


def _decide(
    belief: Belief,
    queries: int,
    seed: int,
    actions: str = "lane-keep",
    halving: HalvingSettings = HALVING,
    **fields,
):
    return RAQMDPPlanner(
        PlannerConfig(queries=queries, seed=seed, **fields), ACTION_SPACES[actions], halving=halving
    ).decide(belief)


def regret_of(ref, decision) -> float:
    """The reference's score of its choice minus its score of the decision's (>= 0)."""
    regret = float(ref.score[ref.action_index] - ref.score[decision.action_index])
    return max(0.0, regret) if math.isfinite(regret) else math.nan


def reference(belief: Belief, k: int, actions: str):
    """The 200K-query epsilon 1 decision of belief k (its seed 10_000 + k)."""
    return _decide(belief, REFERENCE_QUERIES, 10_000 + k, actions)


def _belief_rows(item) -> list[dict]:
    k, (source, belief, actions), half = item
    ref = reference(belief, k, actions)
    rows = []
    for name, fields in RULES.items():
        for budget in BUDGETS:
            d = _decide(belief, budget, k, actions, **fields)
            rows.append(
                {
                    "belief": k,
                    "source": source.split(" t=")[0],
                    "half": half,
                    "rule": name,
                    "queries": budget,
                    "agree": d.action_index == ref.action_index,
                    "regret": regret_of(ref, d),
                    "planning_ms": d.planning_ms,
                }
            )
    return rows


def workers_default() -> int:
    return max(1, min(len(os.sched_getaffinity(0)), 8))


def parallel_map(fn, items: list, workers: int | None = None, on_done=None) -> list:
    """fn over items, in order, in `workers` processes (1: in this one); on_done() after
    each item's result arrives (in order)."""
    workers = workers_default() if workers is None else workers
    out = []
    if workers <= 1 or len(items) < 2:
        results = map(fn, items)
        pool = None
    else:
        pool = ProcessPoolExecutor(workers)
        results = pool.map(fn, items, chunksize=max(1, len(items) // (8 * workers)))
    try:
        for result in results:
            out.append(result)
            if on_done is not None:
                on_done()
    finally:
        if pool is not None:
            pool.shutdown(cancel_futures=True)
    return out


def run(
    beliefs: list[tuple[str, Belief, str]], workers: int | None = None, on_done=None
) -> pd.DataFrame:
    """Every rule at every budget on every belief, with its half (`halves`); on_done()
    after each belief."""
    items = list(zip(range(len(beliefs)), beliefs, halves(beliefs)))
    return pd.DataFrame(
        [row for rows in parallel_map(_belief_rows, items, workers, on_done) for row in rows]
    )


def summary(df: pd.DataFrame) -> pd.DataFrame:
    """Agreement and regret per rule and budget, for each half and for "all" beliefs."""
    both = pd.concat([df, df.assign(half="all")]) if "half" in df else df.assign(half="all")
    g = both.groupby(["half", "rule", "queries"], sort=False)
    out = g.agg(
        beliefs=("belief", "nunique"),
        agreement=("agree", "mean"),
        regret_mean=("regret", "mean"),
        regret_p95=("regret", lambda x: float(np.nanpercentile(x, 95))),
        planning_ms=("planning_ms", "median"),
    ).reset_index()
    return out


def matching_budget(table: pd.DataFrame, column: str = "agreement") -> dict[str, int | None]:
    """Per rule: the smallest budget whose agreement reaches epsilon = 1's at 20K (column
    "regret_mean": whose mean regret is at most epsilon = 1's at 20K). One half's table."""
    target = _eps1_at_20k(table, column)
    out = {}
    for rule, g in table.groupby("rule", sort=False):
        ok = (
            g[g[column] >= target - 1e-12].queries
            if column == "agreement"
            else g[g[column] <= target + 1e-12].queries
        )
        out[rule] = int(ok.min()) if len(ok) else None
    return out


def _eps1_at_20k(table: pd.DataFrame, column: str) -> float:
    return float(
        table[(table.rule == "epsilon 1") & (table.queries == BUDGETS[-1])][column].iloc[0]
    )


def allocation_figure(table: pd.DataFrame, n_beliefs: int, half: str = "held-out"):
    """Agreement with the reference and mean regret against the queries, per rule (one
    half's `summary` table); regret on a symlog axis (it spans orders of magnitude, and is
    0 where a rule always agrees)."""
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(10, 4))
    for rule in RULES:
        g = table[table.rule == rule]
        a1.plot(g.queries / 1000, g.agreement, "-o", label=rule)
        a2.plot(g.queries / 1000, g.regret_mean, "-o", label=rule)
    a1.set_ylabel("agreement with the 200K reference")
    positive = table.regret_mean[table.regret_mean > 0]
    a2.set_yscale("symlog", linthresh=float(positive.min()) if len(positive) else 1.0)
    a2.set_ylabel("mean regret [cost units] (log; linear near 0)")
    for ax in (a1, a2):
        ax.set_xlabel("queries per decision [thousands]")
        ax.grid(alpha=0.3)
    a1.legend(fontsize=7)
    fig.suptitle(
        f"Spending the queries: each rule against a 200K-query reference, the "
        f"{half} half ({n_beliefs} recorded beliefs)",
        fontsize=10,
    )
    fig.tight_layout()
    return fig


def rule_table(table: pd.DataFrame) -> pd.DataFrame:
    """One half's rules x budgets: agreement / mean regret, and the budgets that reach
    epsilon = 1's 20K agreement (issue 14) and mean regret (issue 22)."""
    agree, regret = matching_budget(table), matching_budget(table, "regret_mean")
    wide = table.pivot(index="rule", columns="queries", values="agreement").reindex(RULES)
    reg = table.pivot(index="rule", columns="queries", values="regret_mean").reindex(RULES)

    def k(x):
        return "-" if x is None else f"{x // 1000}K"

    return pd.DataFrame(
        {
            "rule": list(RULES),
            **{
                f"{b // 1000}K agreement / regret": [
                    f"{wide.loc[r, b]:.3f} / {reg.loc[r, b]:.3f}" for r in RULES
                ]
                for b in BUDGETS
            },
            "queries to epsilon 1's 20K agreement": [k(agree[r]) for r in RULES],
            "queries to epsilon 1's 20K regret": [k(regret[r]) for r in RULES],
        }
    )


def verdict(table: pd.DataFrame) -> list[str]:
    """The targets on one half's table: issue 22's (halving's mean regret at 5K <= epsilon
    1's at 20K) and issue 14's (a new rule's agreement at <= 5K >= epsilon 1's at 20K)."""
    target = _eps1_at_20k(table, "regret_mean")
    got = float(table[(table.rule == "halving") & (table.queries == 5_000)].regret_mean.iloc[0])
    agree = matching_budget(table)
    return [
        f"Target of issue 22 (held-out half): halving's mean regret at 5K ({got:.4f}) "
        f"<= epsilon 1's at 20K ({target:.4f}): "
        + ("reached." if got <= target + 1e-12 else "not reached."),
        "",
        f"Target of issue 14 (held-out half): a new rule reaches epsilon 1's agreement "
        f"at 20K ({_eps1_at_20k(table, 'agreement'):.3f}) with at most 5K queries: "
        + ", ".join(
            f"{r}: {'-' if agree[r] is None else str(agree[r] // 1000) + 'K'}" for r in NEW_RULES
        )
        + ".",
    ]


SOURCE_COLUMNS = (("epsilon 1", 5_000), ("halving", 5_000), ("epsilon 1", 20_000))


def regret_sources(df: pd.DataFrame, half: str = "held-out") -> pd.DataFrame:
    """Per recorded episode (source) of one half: its beliefs and its part of the half's
    mean regret (its regret sum over the half's beliefs) for SOURCE_COLUMNS' rule and
    budget, largest part first."""
    part = df[df.half == half] if "half" in df else df
    n = part["belief"].nunique()
    out = part.drop_duplicates("belief").groupby("source", sort=False).size().rename("beliefs")
    cols = [out]
    for rule, budget in SOURCE_COLUMNS:
        g = part[(part.rule == rule) & (part.queries == budget)]
        cols.append((g.groupby("source").regret.sum() / n).rename(f"{rule} {budget // 1000}K"))
    table = pd.concat(cols, axis=1).fillna(0.0).reset_index()
    return table.sort_values(f"halving {SOURCE_COLUMNS[1][1] // 1000}K", ascending=False)


def sources_text(df: pd.DataFrame) -> list[str]:
    """The held-out half's regret by source, as markdown (nothing without regret rows)."""
    table = regret_sources(df)
    if not len(table) or "regret" not in df:
        return []
    shown = table.copy()
    for rule, budget in SOURCE_COLUMNS:
        shown[f"{rule} {budget // 1000}K"] = shown[f"{rule} {budget // 1000}K"].map("{:.4f}".format)
    return [
        "### Where the held-out half's mean regret comes from",
        "",
        "Each recorded episode's part of the mean regret (its beliefs' regret summed, over "
        "all the half's beliefs; a column sums to the table's mean regret).",
        "",
        markdown_table(shown),
        "",
    ]


def write(df: pd.DataFrame, out_dir: Path) -> pd.DataFrame:
    table = summary(df)
    table.to_csv(out_dir / "allocation.csv", index=False)
    n = df["belief"].nunique()
    sources = df.drop_duplicates("belief")["source"].value_counts().to_dict()
    per_half = {h: table[table.half == h] for h in ("held-out", "tuning", "all")}
    size = {h: int(t.beliefs.max()) if len(t) else 0 for h, t in per_half.items()}
    held = per_half["held-out"]
    text = [
        "# Spending the queries: agreement with a 10x reference, and regret",
        "",
        f"{n} beliefs recorded from RA-QMDP's own episodes ("
        + ", ".join(f"{v} from {k}" for k, v in sources.items())
        + "; tests/data/recorded_beliefs.json). Reference: 200K queries, epsilon 1, "
        "even split. Regret in cost units (the reference's score of its choice minus "
        "of the rule's). Rules: raqmdp/planning/allocation.py, docs/allocation.md. Written by "
        "`raqmdp reproduce` (runners/paper/allocation_study.py).",
        "",
        f"The halves: within each recorded episode, blocks of {HALF_BLOCK} consecutive "
        f"decisions alternate between a tuning half ({size['tuning']} beliefs) and a "
        f"held-out half ({size['held-out']}), the first block's half drawn with seed "
        f"{HALF_SEED} (`allocation_study.halves`). Halving's settings "
        f"({_settings_text(HALVING)}) were chosen on the tuning half only "
        "(tests/data/halving_calibration.csv, `python -m "
        "runners.paper.halving_calibration`).",
        "",
    ]
    if len(held):
        text += [
            f"## Held-out half ({size['held-out']} beliefs)",
            "",
            markdown_table(rule_table(held)),
            "",
            *verdict(held),
            "",
            *sources_text(df),
        ]
    for half in ("tuning", "all"):
        if len(per_half[half]):
            text += [
                f"## {half.capitalize()} {'half ' if half == 'tuning' else ''}"
                f"({size[half]} beliefs)",
                "",
                markdown_table(rule_table(per_half[half])),
                "",
            ]
    (out_dir / "allocation.md").write_text("\n".join(text))
    shown = held if len(held) else per_half["all"]
    fig = allocation_figure(shown, size["held-out"] or n, "held-out" if len(held) else "all")
    fig.savefig(out_dir / "allocation.png", dpi=120)
    plt.close(fig)
    return table


def _settings_text(s: HalvingSettings) -> str:
    return f"first {s.first:g}, floor {s.floor}, halve {s.halve}, final {s.final}, ties {s.ties}"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m runners.paper.allocation_study",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument(
        "--record",
        action="store_true",
        help="re-record the beliefs into tests/data/recorded_beliefs.json",
    )
    parser.add_argument("--out-dir", default="results")
    parser.add_argument(
        "--workers",
        type=int,
        default=None,
        help="processes over the beliefs (default: the usable cores, <= 8)",
    )
    args = parser.parse_args(argv)
    if args.record:
        print(f"recorded {record()} beliefs into {BELIEFS_PATH}")
        return 0
    out = Path(args.out_dir)
    out.mkdir(parents=True, exist_ok=True)
    table = write(run(load_beliefs(), args.workers), out)
    print(markdown_table(rule_table(table[table.half == "held-out"])))
    return 0


if __name__ == "__main__":
    sys.exit(main())
