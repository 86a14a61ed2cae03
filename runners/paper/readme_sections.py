"""results/README.md's sections of the studies beside the paper: the calibration and
the sensitivity study, the risk measures, the merger's intention, the query allocation,
the curved-ramp network and experiments 3 and 4, each read from the files its study
wrote (nothing when it was not run).
"""

from __future__ import annotations

from pathlib import Path

from .claims import read_if_exists


def calibration_lines(out: Path, info: dict) -> list[str]:
    cal = read_if_exists(out / "exp1_calibration.csv")
    sens = read_if_exists(out / "exp1_sensitivity.csv")
    lines = []
    if cal is not None and len(cal):
        best = cal.iloc[0]
        lines.append(
            f"- Calibration search (`exp1_calibration.md`, rule in docs/cost.md): {len(cal)} "
            f"candidates; the best (score {best['score']:.2f}) has speed {best['cost_speed']:g}, "
            f"hard brake {best['cost_hard_brake']:g} above "
            f"{best['cost_hard_brake_threshold_mps2']:g} m/s^2, jerk {best['cost_jerk']:g}; "
            "it is the default profile: "
            + ("yes." if info.get("calibration", {}).get("best_is_default") else "**no**.")
        )
    if sens is not None and len(sens):
        for _, row in sens.iterrows():
            shown = (
                "yes"
                if row["all_shown"]
                else "where s*(v_des) > R"
                if row["all_shown_where_needed"]
                else "no"
            )
            lines.append(
                f"- `{row['configuration']}`: trade-off shown: {shown} (a: "
                f"{'yes' if row['a_alpha_crosses_r'] else 'no'}, b: "
                f"{int(row['b_order_hits'])}/{int(row['b_order_ranges'])}, c: "
                f"{int(row['c_p1_ra_crashes'])} crashes, d: "
                f"{'yes' if row['d_p1_monotone'] else 'no'}); at 60 m P0 / P1 / RA(0,1) / "
                f"RA(0.01,1) / RA(0.1,1) = {row['v60 P0']:.2f} / {row['v60 P1']:.2f} / "
                f"{row['v60 RA(0,1)']:.2f} / {row['v60 RA(0.01,1)']:.2f} / "
                f"{row['v60 RA(0.1,1)']:.2f} m/s."
            )
    return lines


def allocation_lines(out: Path) -> list[str]:
    path = out / "allocation.md"
    if not path.exists():
        return []
    target = [line for line in path.read_text().splitlines() if line.startswith("Target")]
    return [
        "## Spending the queries: racing, an adaptive split, Sequential Halving",
        "",
        "Files: `allocation.md/.csv/.png` (agreement with a 10x-budget reference and "
        "regret vs the budget, per rule, on the recorded beliefs; docs/allocation.md).",
        "",
        *target,
        "",
    ]


def risk_lines(out: Path) -> list[str]:
    path = out / "risk_measures.md"
    if not path.exists():
        return []
    text = path.read_text()
    verdicts = text.split("## Which measure gives the better trade-off", 1)[-1].strip()
    return [
        "## Risk measures beside mean-variance (CVaR, lower confidence bound)",
        "",
        "Files: `risk_measures.md/.csv/.png` (RA-QMDP with each measure at three levels, "
        "experiments 1 and 2). The rule and the answer:",
        "",
        verdicts,
        "",
    ]


def exp3_lines(out: Path) -> list[str]:
    from .exp3 import readme_lines

    return readme_lines(out)


def intention_lines(out: Path) -> list[str]:
    path = out / "intention.md"
    if not path.exists():
        return []
    text = path.read_text()
    findings = text.split("## Findings", 1)[-1].strip()
    ece = [line for line in text.splitlines() if line.startswith("Expected calibration error")]
    return [
        "## The merging vehicle's intention (highway-ramp-yield)",
        "",
        "Files: `intention.md/.csv/.png` (RA-QMDP with and without the intention "
        "variable, MCTS-Genie with the true and MCTS-Noisy with the most likely intention, "
        "at yield shares 0, 0.3, 0.7; the reliability of p(yield); docs/intention.md).",
        "",
        findings,
        "",
        *[f"- reliability of p(yield): {line}" for line in ece],
        "",
    ]


def exp4_lines(out: Path) -> list[str]:
    from .exp4 import readme_lines

    return readme_lines(out)


def network_lines(out: Path) -> list[str]:
    path = out / "exp2_curved_ramp.md"
    if not path.exists():
        return []
    findings = [line for line in path.read_text().splitlines() if line.startswith("- ")]
    return [
        "## Experiment 2 on a real-world-shaped network (curved-ramp)",
        "",
        "Files: `exp2_curved_ramp.md/.csv`, `exp2_curved_ramp_episodes.csv` (the same "
        "planners and seeds as experiment 2 on curves, several edges and a slip road "
        "through a junction; docs/scenarios.md).",
        "",
        *findings,
        "",
    ]
