"""Experiment 4 (issue 19, beyond the paper): the hazard library, where what the EV cannot
see is dangerous.

Each hazard (sumo_scenarios/hazard-*) has a grid (runners/grids/exp4_*.toml): RA-QMDP
(alpha 0.01), its baselines where they apply, MCTS-Genie and SUMO's own driver; this
module adds RA-QMDP with alpha 0.1 and 0 on the same seeds. The claim and its rule were
written into docs/results_notes.md before the first run; `verdicts` applies that rule.
Outputs (results/): exp4_episodes.csv, exp4_hazards.csv/.md (per hazard and planner:
crashes, conflicts and unsafe episodes with Wilson intervals, mean speed, first sight),
exp4_paired.csv (RA-QMDP 0.01 against 0 per hazard: McNemar, paired speed), exp4_rates.png.
`raqmdp reproduce --only exp4`.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib.pyplot as plt
import pandas as pd
from scipy import stats

from ..sweeps.statuses import OK, latest
from .stats import fmt_ci, markdown_table, mean_ci, proportion_ci
from .study_grids import GRID_DIR, grid_configs

GRIDS = {
    "hazard-cut-out": "exp4_cut_out.toml",
    "hazard-cut-out-near": "exp4_cut_out_near.toml",
    "hazard-curve": "exp4_curve.toml",
    "hazard-merge-late": "exp4_merge_late.toml",
    "hazard-dense-trucks": "exp4_dense_trucks.toml",
}
SEEDS, SEEDS_QUICK = 100, 10
TTC_CONFLICT_S = 1.5  # SUMO SSM: a time-to-collision below this is a conflict [s]
FOLLOWER_BRAKE_CONFLICT_MPS2 = 3.0  # a new follower braking harder: a conflict [m/s^2]
EXTRA_ALPHAS = (0.1, 0.0)  # RA-QMDP's other rows, on the same seeds
ORDER = (
    "RA-QMDP(0.01)",
    "RA-QMDP(0.1)",
    "RA-QMDP(0)",
    "MCTS-Noisy",
    "MCTS-P0",
    "MCTS-P1",
    "MCTS-Genie",
    "SUMO",
)


def hazards() -> dict[str, str]:
    """The hazards whose grid exists."""
    return {h: g for h, g in GRIDS.items() if (GRID_DIR / g).exists()}


def configs(seeds: int) -> list[dict]:
    out = []
    for grid in hazards().values():
        out += grid_configs(grid, seeds=tuple(range(seeds)))
        out += grid_configs(
            grid, seeds=tuple(range(seeds)), planner=("ra-qmdp",), alpha=EXTRA_ALPHAS
        )
    return out


def label(row) -> str:
    names = {
        "mcts-noisy": "MCTS-Noisy",
        "mcts-p0": "MCTS-P0",
        "mcts-p1": "MCTS-P1",
        "mcts-genie": "MCTS-Genie",
        "sumo": "SUMO",
    }
    if row["planner"] == "ra-qmdp":
        return f"RA-QMDP({row['alpha']:g})"
    return names.get(row["planner"], row["planner"])


def load(path: Path) -> pd.DataFrame:
    df = latest(pd.read_csv(path))
    for col in (
        "alpha",
        "seed",
        "min_ttc_s",
        "max_follower_brake_mps2",
        "v_mean_stretch_mps",
        "first_detection_gap_m",
        "min_gap_m",
    ):
        df[col] = pd.to_numeric(df[col], errors="coerce")
    df["crashed"] = df["crashed"].astype(str).str.lower() == "true"
    df["label"] = df.apply(label, axis=1)
    df["conflict"] = (df["min_ttc_s"] < TTC_CONFLICT_S) | (
        df["max_follower_brake_mps2"] > FOLLOWER_BRAKE_CONFLICT_MPS2
    )
    df["unsafe"] = df["crashed"] | df["conflict"]
    return df


def table(df: pd.DataFrame) -> pd.DataFrame:
    rows = []
    ok = df[df["status"] == OK]
    for (hazard, name), d in ok.groupby(["scenario", "label"]):
        n = len(d)
        row = {
            "hazard": hazard,
            "planner": name,
            "episodes": n,
            "failed": int(
                (df[(df["scenario"] == hazard) & (df["label"] == name)]["status"] != OK).sum()
            ),
        }
        for col in ("crashed", "conflict", "unsafe"):
            share, low, high = proportion_ci(int(d[col].sum()), n)
            row[f"{col}"] = int(d[col].sum())
            row[f"{col}_rate"] = fmt_ci(share, low, high)
        row["v_mean_mps"] = fmt_ci(*mean_ci(d["v_mean_stretch_mps"])[:3])
        row["first_sight_m"] = fmt_ci(*mean_ci(d["first_detection_gap_m"])[:3], digits=1)
        rows.append(row)
    out = pd.DataFrame(rows)
    if out.empty:
        return out
    out["order"] = out["planner"].map({n: i for i, n in enumerate(ORDER)})
    return out.sort_values(["hazard", "order"]).drop(columns="order")


def mcnemar(a: pd.Series, b: pd.Series) -> tuple[int, int, float]:
    """(pairs unsafe only with a, only with b, exact two-sided p) over seed pairs."""
    only_a, only_b = int((a & ~b).sum()), int((~a & b).sum())
    n = only_a + only_b
    p = 1.0 if n == 0 else float(stats.binomtest(only_a, n, 0.5).pvalue)
    return only_a, only_b, p


def paired(df: pd.DataFrame) -> pd.DataFrame:
    """RA-QMDP alpha 0.01 against alpha 0 per hazard, seed-matched."""
    rows = []
    ok = df[df["status"] == OK]
    for hazard, d in ok.groupby("scenario"):
        pivot = d.pivot_table(
            index="seed", columns="label", values=["unsafe", "v_mean_stretch_mps"], aggfunc="first"
        )
        if ("unsafe", "RA-QMDP(0.01)") not in pivot or ("unsafe", "RA-QMDP(0)") not in pivot:
            continue
        both = pivot.dropna(subset=[("unsafe", "RA-QMDP(0.01)"), ("unsafe", "RA-QMDP(0)")])
        ra, neutral = (both[("unsafe", c)].astype(bool) for c in ("RA-QMDP(0.01)", "RA-QMDP(0)"))
        only_ra, only_neutral, p = mcnemar(ra, neutral)
        speed = (
            both[("v_mean_stretch_mps", "RA-QMDP(0.01)")]
            - both[("v_mean_stretch_mps", "RA-QMDP(0)")]
        )
        rows.append(
            {
                "hazard": hazard,
                "pairs": len(both),
                "unsafe_ra_0.01": int(ra.sum()),
                "unsafe_ra_0": int(neutral.sum()),
                "only_ra_0.01": only_ra,
                "only_ra_0": only_neutral,
                "mcnemar_p": round(p, 4),
                "speed_difference_mps": fmt_ci(*mean_ci(speed)[:3]),
                "separates": bool(p < 0.05 and only_neutral > only_ra),
                "ra_worse": bool(p < 0.05 and only_ra > only_neutral),
            }
        )
    return pd.DataFrame(rows)


def verdicts(pairs: pd.DataFrame, n_hazards: int) -> list[str]:
    """The rule of docs/results_notes.md (experiment 4), applied."""
    if pairs.empty:
        return ["- No hazard has both RA-QMDP rows yet: no verdict."]
    sep = int(pairs["separates"].sum())
    worse = int(pairs["ra_worse"].sum())
    ok = sep >= 2 and worse == 0
    lines = [
        f"- {r['hazard']}: unsafe episodes RA-QMDP(0.01) {r['unsafe_ra_0.01']} vs "
        f"RA-QMDP(0) {r['unsafe_ra_0']} of {r['pairs']} seed pairs (discordant "
        f"{r['only_ra_0.01']} / {r['only_ra_0']}, McNemar p = {r['mcnemar_p']:.3g}); "
        f"paired speed difference {r['speed_difference_mps']} m/s"
        for r in pairs.to_dict("records")
    ]
    lines.append(
        f"- Rule (docs/results_notes.md, stated before the run): at least two of "
        f"the hazards separate the planners and none shows alpha = 0.01 worse. "
        f"{sep} of {len(pairs)} separate ({n_hazards} hazards in the library), "
        f"{worse} worse: **{'reproduced' if ok else 'not reproduced'}**."
    )
    return lines


def figure(df: pd.DataFrame, out_dir: Path) -> None:
    ok = df[df["status"] == OK]
    names = sorted(ok["scenario"].unique())
    fig, axes = plt.subplots(
        1, max(1, len(names)), figsize=(4.2 * max(1, len(names)), 4.2), squeeze=False
    )
    for ax, hazard in zip(axes[0], names):
        d = ok[ok["scenario"] == hazard]
        labels = [n for n in ORDER if n in set(d["label"])]
        for k, (col, colour) in enumerate((("crashed", "tab:red"), ("conflict", "tab:orange"))):
            for i, name in enumerate(labels):
                g = d[d["label"] == name]
                share, low, high = proportion_ci(int(g[col].sum()), len(g))
                ax.errorbar(
                    i + (k - 0.5) * 0.3,
                    share,
                    yerr=[[max(share - low, 0.0)], [max(high - share, 0.0)]],
                    fmt="o",
                    color=colour,
                    capsize=3,
                    label=("crash" if col == "crashed" else "conflict") if i == 0 else None,
                )
        ax.set_xticks(range(len(labels)), labels, rotation=45, ha="right", fontsize=8)
        ax.set_ylim(-0.02, 1.02)
        ax.set_title(hazard, fontsize=10)
        ax.set_ylabel("share of episodes (Wilson 95 %)")
        ax.legend(fontsize=8)
    fig.suptitle("Experiment 4: crashes and conflicts per planner on the hazard library")
    fig.tight_layout()
    fig.savefig(out_dir / "exp4_rates.png", dpi=120)
    plt.close(fig)


def write(df: pd.DataFrame, out_dir: Path) -> list[str]:
    summary, pairs = table(df), paired(df)
    summary.to_csv(out_dir / "exp4_hazards.csv", index=False)
    pairs.to_csv(out_dir / "exp4_paired.csv", index=False)
    figure(df, out_dir)
    lines = verdicts(pairs, len(hazards()))
    text = [
        "# Experiment 4: the hazard library",
        "",
        "Per hazard (sumo_scenarios/hazard-*, their READMEs) and planner, seed-matched: "
        "crashes, conflicts (SUMO SSM time-to-collision < 1.5 s, or a new follower "
        "braking harder than 3 m/s^2 after a lane change) and unsafe episodes (either), "
        "with Wilson 95 % intervals; mean speed over the episode; the gap at first sight "
        "of the stationary object. Rule and claim: docs/results_notes.md.",
        "",
        markdown_table(summary) if not summary.empty else "(no rows)",
        "",
        "## RA-QMDP alpha 0.01 against alpha 0 (the same belief)",
        "",
        *lines,
        "",
    ]
    (out_dir / "exp4_hazards.md").write_text("\n".join(text))
    return lines


def readme_lines(out: Path) -> list[str]:
    path = out / "exp4_hazards.md"
    if not path.exists():
        return []
    verdict = path.read_text().split("## RA-QMDP alpha 0.01 against alpha 0", 1)[-1]
    return [
        "## Experiment 4: the hazard library (beyond the paper)",
        "",
        "Files: `exp4_episodes.csv`, `exp4_hazards.md/.csv`, `exp4_paired.csv`, "
        "`exp4_rates.png`. What hides what: sumo_scenarios/hazard-*/README.md; the line "
        "of sight: docs/sensor_model.md.",
        "",
        verdict.strip(),
        "",
    ]
