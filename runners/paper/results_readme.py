"""results/README.md: where every number comes from (each episode table's episodes,
seeds and revisions, the failed episodes), the paper's claims with their verdicts
(`runners.paper.claims`) and the studies' sections (`runners.paper.readme_sections`).
"""

from __future__ import annotations

from pathlib import Path

import pandas as pd

from ..sweeps.statuses import OK, latest
from .claims import exp1_claims, exp2_claims, read_if_exists, tradeoff_lines
from .readme_sections import (
    allocation_lines,
    calibration_lines,
    exp3_lines,
    exp4_lines,
    intention_lines,
    network_lines,
    risk_lines,
)


def _failures(out: Path) -> str:
    """Failed episodes per table (last row per episode): never counted as safe episodes."""
    parts = []
    for name in ("exp1_episodes.csv", "exp2_episodes.csv"):
        df = read_if_exists(out / name)
        if df is not None and "status" in df.columns:
            status = latest(df)["status"]
            counts = status[status != OK].value_counts()
            detail = ", ".join(f"{n} {s}" for s, n in counts.items())
            parts.append(f"{name} {int(counts.sum())}" + (f" ({detail})" if detail else ""))
    return "- failed episodes (killed, timeout, error; counted apart, never as safe episodes): " + (
        "; ".join(parts) or "-"
    )


def _revision(sha, dirty) -> str:
    sha = "" if not isinstance(sha, str) else sha
    return (sha[:12] or "unknown") + (" (dirty)" if str(dirty) == "True" else "")


def _seeds(df: pd.DataFrame) -> str:
    """How many seeds a table holds: "2 seeds (0-1)", per scenario when it has several."""
    if "seed" not in df.columns:
        return "no seed column"

    def count(g: pd.DataFrame) -> str:
        seeds = pd.to_numeric(g["seed"], errors="coerce").dropna().astype(int)
        n = seeds.nunique()
        return f"{n} seed{'s' if n != 1 else ''} ({seeds.min()}-{seeds.max()})" if n else "-"

    if "scenario" not in df.columns or df["scenario"].nunique() < 2:
        return count(df)
    return "seeds per scenario: " + ", ".join(
        f"{name} {count(g)}" for name, g in df.groupby("scenario")
    )


def table_provenance(out: Path, info: dict) -> list[str]:
    """Per episode table: the episodes the summaries read (last row per key), their seeds
    and the revision(s) that wrote them; a table of several revisions, or of another
    revision than this run's, says so with counts."""
    this = _revision(info.get("git_sha", ""), info.get("git_dirty", ""))
    lines = []
    for path in sorted(out.glob("*_episodes.csv")):
        df = latest(pd.read_csv(path, low_memory=False))
        if df.empty:
            continue
        seen = _seeds(df)
        revs = pd.Series(
            [
                _revision(a, b)
                for a, b in zip(
                    df.get("git_sha", [""] * len(df)), df.get("git_dirty", [""] * len(df))
                )
            ]
        )
        counts = revs.value_counts()
        if len(counts) > 1:
            detail = ", ".join(
                f"{n} of {rev}" + (" (this run's)" if rev == this else "")
                for rev, n in counts.items()
            )
            where = f"**mixed revisions**: {detail}"
        elif counts.index[0] != this:
            where = (
                f"revision {counts.index[0]}, **not this README's {this}** (rows of an "
                "earlier run, reused)"
            )
        else:
            where = f"revision {this}"
        lines.append(f"- `{path.name}`: {len(df)} episodes, {seen}; {where}")
    alloc = info.get("allocation")
    if alloc and (out / "allocation.csv").exists():
        lines.append(
            f"- `allocation.csv`: {alloc.get('beliefs', '-')} of "
            f"{alloc.get('recorded_beliefs', alloc.get('beliefs', '-'))} recorded "
            f"beliefs; revision {this} (written by the last run of that part)"
        )
    return lines


def _quick_banner(info: dict) -> list[str]:
    if not info.get("quick"):
        return []
    return [
        "**Quick run (`raqmdp reproduce --quick`)**: every part with fewer seeds, values, "
        'calibration candidates and beliefs (docs/sweeps.md, "A quick reproduce"). '
        "Its verdicts are indicative only: they check that the pipeline runs and point "
        "the way, with wide intervals; the numbers of record are the full run's in "
        "results/.",
        "",
    ]


def write_readme(out: Path, info: dict) -> None:
    e1 = info.get("exp1", {})
    e2 = info.get("exp2", {})
    sens = info.get("sensitivity", {})
    text = [
        "# Results" + (" (quick, indicative)" if info.get("quick") else ""),
        "",
        *_quick_banner(info),
        "Everything in this folder is written by `raqmdp reproduce` (see `run_info.json` for "
        "the command, git sha, versions and wall times); nothing here is edited by hand.",
        "",
        "## Where the numbers come from",
        "",
        "Each episode table with the episodes its summaries read (the last row per "
        "episode), their seeds and the revision that simulated them:",
        "",
        *table_provenance(out, info),
        "",
        f"- last command: `{info.get('command', '')}`, finished {info.get('finished_at', '')}, "
        f"git {info.get('git_sha', '')[:12]}"
        f"{' (dirty)' if info.get('git_dirty') == 'True' else ''}",
        f"- experiment 1: {e1.get('episodes', '-')} episodes, {e1.get('seeds', '-')} seeds "
        f"per configuration; experiment 2: {e2.get('episodes', '-')} episodes, "
        f"{e2.get('seeds', '-')} noise seeds; the last run that simulated episodes took "
        f"{e1.get('episodes_wall_s_last', '-')} s and {e2.get('episodes_wall_s_last', '-')} s "
        f"with {e1.get('workers', '-')} worker processes on {info.get('host_cpus', '-')} cores",
        _failures(out),
        "",
        "Definitions (docs/metrics.md): `v_mean_mps` is the mean EV speed over the 10 s before "
        "the object is first detected (experiment 1) or from the start to the merge "
        "(experiment 2); `max_abs_jerk_mps3` is the largest |jerk| of the EV acceleration "
        "sampled at the 2 Hz decision instants (the paper's magnitudes), the 20 Hz figure is "
        "beside it; the merge instant is when the second of EV and MV passes the merge point.",
        "",
        "## Experiment 1: stationary object beyond sensor range",
        "",
        "Files: `exp1_episodes.csv` (every episode), `exp1_table1.md` (the paper's Table 1 "
        "beside ours), `exp1_range_summary.md`, `exp1_fig1_velocity_jerk.png` (Fig. 1), "
        "`exp1_speed_r60.png`, `exp1_detection_width.md`.",
        "",
        "Calibrated (docs/cost.md, `exp1_calibration.md`): MCTS-P1's behaviour (claim 9) and "
        "the risk-neutral row's s*(v_mean) > R (claim 6, first half). Every other claim, and "
        "all of experiment 2, is held out.",
        "",
        *exp1_claims(out),
        *tradeoff_lines(out),
        "",
        "## Experiment 1: calibration and sensitivity to the open choices",
        "",
        "Files: `exp1_calibration.md/.csv`, `exp1_sensitivity.md/.csv`, `exp1_sensitivity.png`"
        " (speed vs R per planner, one panel per configuration). Criteria a-d are defined in "
        f"`exp1_sensitivity.md` ({sens.get('seeds', '-')} seeds, R in 40, 60, 80, 120 m; "
        f"configurations: {sens.get('configurations', 'all')}).",
        "",
        *calibration_lines(out, info),
        "",
        *risk_lines(out),
        *intention_lines(out),
        *allocation_lines(out),
        "## Experiment 2: highway ramp with limited field of view",
        "",
        "Files: `exp2_episodes.csv`, `exp2_table2.md` (Table 2 beside ours), "
        "`exp2_fig3_speed.png` (Fig. 3), `exp2_mc_summary.md` and `exp2_distributions.png` "
        "(Monte Carlo), `exp2_offset_sweep.md/.png` (the dilemma).",
        "",
        *exp2_claims(out, info),
        "",
        *network_lines(out),
        *exp3_lines(out),
        *exp4_lines(out),
    ]
    notes = out.parent / "docs" / "results_notes.md"
    if notes.exists():
        text += ["## Notes", "", "Interpretation and explanations: `docs/results_notes.md`.", ""]
    (out / "README.md").write_text("\n".join(text))
