"""Other risk measures beside the paper's mean-variance (issue 14, part 3).

RA-QMDP with the score of `raqmdp.planning.risk` set to mean-variance (alpha), CVaR_beta or the
lower confidence bound (kappa), each at three levels, on experiment 1 (R = 40, 60, 80 m)
and experiment 2 (the Monte Carlo noise seeds), seed-matched with the experiments.
Outputs (results/): risk_episodes.csv, risk_measures.csv, risk_measures.md,
risk_measures.png; `raqmdp reproduce --only risk`.
"""

from __future__ import annotations

import math
from pathlib import Path

import matplotlib.pyplot as plt
import pandas as pd

from raqmdp.tree.models import safe_distance

from ..sweeps.statuses import OK, latest
from .exp1 import SCENARIO as EXP1_SCENARIO
from .exp2 import SCENARIO as EXP2_SCENARIO
from .stats import markdown_table, mean_ci

# (label, config keys of the risk measure)
VARIANTS = (
    ("mean-variance alpha 0", {"risk": "mean-variance", "alpha": 0.0}),
    ("mean-variance alpha 0.01", {"risk": "mean-variance", "alpha": 0.01}),
    ("mean-variance alpha 0.1", {"risk": "mean-variance", "alpha": 0.1}),
    ("cvar beta 0.6", {"risk": "cvar", "risk_beta": 0.6}),
    ("cvar beta 0.3", {"risk": "cvar", "risk_beta": 0.3}),
    ("cvar beta 0.1", {"risk": "cvar", "risk_beta": 0.1}),
    ("lcb kappa 0.5", {"risk": "lcb", "risk_kappa": 0.5}),
    ("lcb kappa 1", {"risk": "lcb", "risk_kappa": 1.0}),
    ("lcb kappa 2", {"risk": "lcb", "risk_kappa": 2.0}),
)
RANGES_M = (40.0, 60.0, 80.0)
SEEDS_E1, SEEDS_E1_QUICK = 10, 3


def label_of(row: pd.Series) -> str:
    for name, keys in VARIANTS:
        if all(_eq(row.get(k), v) for k, v in keys.items()):
            return name
    return ""


def _eq(a, b) -> bool:
    return a == b or (isinstance(a, float) and isinstance(b, float) and math.isclose(a, b))


def configs(exp1_seeds: int, exp2_seeds: list[int]) -> list[dict]:
    out = []
    for _, keys in VARIANTS:
        for r in RANGES_M:
            for seed in range(exp1_seeds):
                out.append(
                    {
                        "scenario": EXP1_SCENARIO,
                        "planner": "ra-qmdp",
                        "epsilon": 1.0,
                        "sensor_range_m": r,
                        "seed": seed,
                        **keys,
                    }
                )
        for seed in exp2_seeds:
            out.append(
                {
                    "scenario": EXP2_SCENARIO,
                    "planner": "ra-qmdp",
                    "epsilon": 1.0,
                    "seed": seed,
                    **keys,
                }
            )
    return out


def load(path: Path) -> pd.DataFrame:
    df = latest(pd.read_csv(path))
    for col in (
        "alpha",
        "risk_beta",
        "risk_kappa",
        "sensor_range_m",
        "v_mean_mps",
        "headway_at_merge_s",
        "gap_at_merge_m",
        "min_time_headway_s",
        "min_gap_m",
    ):
        df[col] = pd.to_numeric(df[col], errors="coerce")
    df["crashed"] = df["crashed"].astype(str).str.lower() == "true"
    df["variant"] = [label_of(r) for _, r in df.iterrows()]
    return df


def summarise(df: pd.DataFrame) -> pd.DataFrame:
    rows = []
    for name, _ in VARIANTS:
        g = df[(df["variant"] == name) & (df["status"] == OK)]
        e1, e2 = g[g["scenario"] == EXP1_SCENARIO], g[g["scenario"] == EXP2_SCENARIO]
        row = {
            "variant": name,
            "failed": int(((df["variant"] == name) & (df["status"] != OK)).sum()),
        }
        for r in RANGES_M:
            v = mean_ci(e1.loc[e1["sensor_range_m"] == r, "v_mean_mps"])[0]
            row[f"v{r:g}"] = v
            row[f"s*{r:g}"] = safe_distance(v, 0.0) if math.isfinite(v) else math.nan
        row["exp1_crashes"] = int(e1["crashed"].sum())
        hw = mean_ci(e2["headway_at_merge_s"])
        row.update(
            {
                "exp2_v_mean": mean_ci(e2["v_mean_mps"])[0],
                "exp2_headway": hw[0],
                "exp2_headway_lo": hw[1],
                "exp2_headway_hi": hw[2],
                "exp2_min_th": mean_ci(e2["min_time_headway_s"])[0],
                "exp2_crashes": int(e2["crashed"].sum()),
                "exp2_n": len(e2),
            }
        )
        rows.append(row)
    return pd.DataFrame(rows)


def pareto(table: pd.DataFrame, faster: str, safer: str) -> list[str]:
    """Variants that no other variant beats in both columns (higher is better in both)."""
    keep = []
    for i, row in table.iterrows():
        beaten = any(
            o[faster] >= row[faster]
            and o[safer] >= row[safer]
            and (o[faster] > row[faster] or o[safer] > row[safer])
            for j, o in table.iterrows()
            if j != i
        )
        if not beaten:
            keep.append(row["variant"])
    return keep


def verdict(table: pd.DataFrame) -> list[str]:
    """Which measure gives the better trade-off, by stated rules: in experiment 1 the
    fastest variant at 60 m that keeps s*(v_mean) <= R at every R and never crashes; in
    experiment 2 the variants on the Pareto front of (mean speed to the merge, headway at
    the merge) among those without crashes."""
    lines = []
    safe = table[
        (table["exp1_crashes"] == 0)
        & (table[[f"s*{r:g}" for r in RANGES_M]].values <= [list(RANGES_M)] * len(table)).all(
            axis=1
        )
    ]
    if len(safe):
        best = safe.sort_values("v60", ascending=False).iloc[0]
        lines.append(
            f"- Experiment 1: of the variants that keep s*(v_mean) <= R at every R "
            f"and never crash ({', '.join(safe['variant'])}), the fastest at 60 m "
            f"is **{best['variant']}** ({best['v60']:.2f} m/s)."
        )
    else:
        lines.append("- Experiment 1: no variant keeps s*(v_mean) <= R at every R.")
    ok2 = table[table["exp2_crashes"] == 0]
    if len(ok2):
        front = pareto(ok2, "exp2_v_mean", "exp2_headway")
        per = {k: [v for v in front if v.startswith(k)] for k in ("mean-variance", "cvar", "lcb")}
        lines.append(
            "- Experiment 2: the Pareto front of (mean speed to the merge, headway at "
            "the merge), no crashes: "
            + ", ".join(
                f"{v} ({float(ok2.loc[ok2.variant == v, 'exp2_v_mean'].iloc[0]):.2f} "
                f"m/s, {float(ok2.loc[ok2.variant == v, 'exp2_headway'].iloc[0]):.2f} s)"
                for v in front
            )
            + "; on it: "
            + ", ".join(f"{k} {len(v)} of 3" for k, v in per.items())
            + f". Headways span {table['exp2_headway'].min():.2f}-"
            f"{table['exp2_headway'].max():.2f} s."
            + (
                " No variant dominates another: the measures trace one speed-headway"
                " curve, and what matters is how far along it the level puts the EV."
                if len(front) == len(ok2)
                else ""
            )
        )
    return lines


def write(df: pd.DataFrame, out_dir: Path) -> pd.DataFrame:
    table = summarise(df)
    table.to_csv(out_dir / "risk_measures.csv", index=False)
    show = table[
        ["variant"]
        + [c for r in RANGES_M for c in (f"v{r:g}", f"s*{r:g}")]
        + ["exp1_crashes", "exp2_v_mean", "exp2_headway", "exp2_min_th", "exp2_crashes", "failed"]
    ]
    n1 = (
        int(
            df[df["scenario"] == EXP1_SCENARIO]
            .groupby(["variant", "sensor_range_m"])["seed"]
            .nunique()
            .min()
        )
        if len(df)
        else 0
    )
    text = [
        "# Risk measures beside mean-variance (RA-QMDP, epsilon = 1)",
        "",
        "Formulas in `raqmdp/planning/risk.py` and docs/planner.md. Experiment 1: mean speed "
        f"before detection v [m/s] and s*(v, 0) [m] at R = 40, 60, 80 m ({n1} seeds); "
        "experiment 2: mean speed to the merge, headway at the merge and minimum time "
        f"headway [s] over {int(table['exp2_n'].max())} noise seeds. Written by "
        "`raqmdp reproduce` (runners/paper/risk_study.py).",
        "",
        markdown_table(show),
        "## Which measure gives the better trade-off",
        "",
        *verdict(table),
        "",
    ]
    (out_dir / "risk_measures.md").write_text("\n".join(text))
    figure(table, out_dir)
    return table


def figure(table: pd.DataFrame, out_dir: Path) -> None:
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(11, 4.2))
    colors = {"mean-variance": "tab:red", "cvar": "tab:blue", "lcb": "tab:green"}
    for _, row in table.iterrows():
        kind = row["variant"].split()[0]
        a1.plot(
            RANGES_M,
            [row[f"v{r:g}"] for r in RANGES_M],
            "-o",
            color=colors[kind],
            alpha=0.35 + 0.2 * (VARIANTS_INDEX[row["variant"]] % 3),
            label=row["variant"],
        )
        a2.errorbar(
            row["exp2_v_mean"],
            row["exp2_headway"],
            yerr=[
                [row["exp2_headway"] - row["exp2_headway_lo"]],
                [row["exp2_headway_hi"] - row["exp2_headway"]],
            ],
            fmt="o",
            color=colors[kind],
            alpha=0.35 + 0.2 * (VARIANTS_INDEX[row["variant"]] % 3),
            capsize=3,
        )
        a2.annotate(
            row["variant"].replace("mean-variance", "mv"),
            (row["exp2_v_mean"], row["exp2_headway"]),
            fontsize=6,
            textcoords="offset points",
            xytext=(4, 2),
        )
    a1.set_xlabel("sensor range R [m]")
    a1.set_ylabel("mean speed before detection [m/s]")
    a1.set_title("Experiment 1", fontsize=10)
    a1.grid(alpha=0.3)
    a1.legend(fontsize=6)
    a2.set_xlabel("mean EV speed to the merge [m/s]")
    a2.set_ylabel("headway at the merge [s] (mean, 95% CI)")
    a2.set_title("Experiment 2", fontsize=10)
    a2.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(out_dir / "risk_measures.png", dpi=120)
    plt.close(fig)


VARIANTS_INDEX = {name: i for i, (name, _) in enumerate(VARIANTS)}
