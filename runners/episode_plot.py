"""One episode's trace on disk and as a figure: `raqmdp run --trace T.csv`, `raqmdp plot T.csv`.

A trace is three CSV files (`raqmdp.cosim.trace.EpisodeTrace`): T.csv (one row per 20 Hz
step), T.decisions.csv (one row per decision x action x belief sample) and T.vehicles.csv
(one row per step x other vehicle). The figure has four panels over time: positions of
the EV and the other vehicles; speeds, with the tracker's estimate +- one sigma against
the truth; the gap the motion planner knew against the true one; and at every decision
each action's Q mean +- std (sqrt of eq. 4's variance), the chosen one marked.
"""

from __future__ import annotations

import csv
import os
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd


def sibling(path: str | Path, part: str) -> Path:
    """T.csv -> T.<part>.csv (the trace's other files)."""
    p = Path(path)
    stem = p.name[:-4] if p.name.endswith(".csv") else p.name
    return p.with_name(f"{stem}.{part}.csv")


def _write_rows(path: Path, rows: list[dict]) -> None:
    columns: list[str] = []
    for row in rows:
        for key in row:
            if key not in columns:
                columns.append(key)
    tmp = Path(str(path) + ".tmp")
    with open(tmp, "w", newline="") as handle:
        writer = csv.DictWriter(handle, fieldnames=columns)
        writer.writeheader()
        for row in rows:
            writer.writerow({k: ("" if v is None else v) for k, v in row.items()})
    os.replace(tmp, path)


def write_trace(path: str | Path, trace) -> list[Path]:
    """Write a trace's three files (each atomically); returns their paths."""
    out = [Path(path), sibling(path, "decisions"), sibling(path, "vehicles")]
    for target, rows in zip(
        out, (list(trace), getattr(trace, "decisions", []), getattr(trace, "vehicles", []))
    ):
        _write_rows(target, rows)
    return out


def read_trace(path: str | Path) -> tuple[pd.DataFrame, pd.DataFrame, pd.DataFrame]:
    """(steps, decisions, vehicles); ValueError naming the file when one is not a trace."""
    frames = []
    for target, needed in (
        (Path(path), ("time_s", "ev_position_m", "ev_speed_mps")),
        (sibling(path, "decisions"), ("time_s", "action", "q_mean")),
        (sibling(path, "vehicles"), ("time_s", "id", "speed_mps")),
    ):
        try:
            df = pd.read_csv(target)
        except FileNotFoundError:
            raise ValueError(
                f"{target}: not found (a trace is written by raqmdp run --trace)"
            ) from None
        except (pd.errors.ParserError, pd.errors.EmptyDataError, UnicodeDecodeError) as exc:
            raise ValueError(f"{target}: not a trace file ({exc})") from None
        missing = [c for c in needed if c not in df.columns]
        if missing and not (target != Path(path) and df.empty):
            raise ValueError(f"{target}: not a trace file (no column {missing[0]!r})")
        frames.append(df)
    return tuple(frames)


MAX_LABELLED = 12  # vehicles named in the legend; with more (traffic) none are


TITLE_WIDTH = 95  # characters per title line at the figure's 9 in width


def trace_title(title: str, steps, decisions, path) -> str:
    """The figure's title: `title` (e.g. the run's summary line) wrapped onto lines that
    fit the figure, else what the trace says of itself (duration, decisions, end)."""
    import textwrap

    if not title:
        duration = float(steps.time_s.max() - steps.time_s.min()) if len(steps) else 0.0
        n = decisions["decision"].nunique() if len(decisions) else 0
        title = f"{Path(path).stem}: {duration:.1f} s, {n} decisions"
    return "\n".join(textwrap.wrap(title, TITLE_WIDTH, break_on_hyphens=False))


def plot_trace(path: str | Path, out_png: str | Path, title: str = "") -> Path:
    steps, decisions, vehicles = read_trace(path)
    fig, axes = plt.subplots(4, 1, figsize=(9, 11), sharex=True)
    ax_x, ax_v, ax_g, ax_q = axes
    ax_x.plot(steps.time_s, steps.ev_position_m, "k-", lw=2, label="EV")
    ax_v.plot(steps.time_s, steps.ev_speed_mps, "k-", lw=2, label="EV")
    _vehicles(ax_x, ax_v, vehicles)
    ax_x.set_ylabel("position [m]")
    ax_v.set_ylabel("speed [m/s]")
    _gaps(ax_g, steps)
    _q_values(ax_q, decisions)
    ax_q.set_xlabel("time [s]  (dots: the chosen action)")
    for ax in axes:
        ax.grid(alpha=0.3)
        if ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize=7, loc="best")
    fig.suptitle(trace_title(title, steps, decisions, path), fontsize=10)
    fig.tight_layout()
    out = Path(out_png)
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out


def _vehicles(ax_x, ax_v, vehicles: pd.DataFrame) -> None:
    """The other vehicles' positions and speeds, the tracker's estimate +- one sigma."""
    many = len(vehicles) and vehicles["id"].nunique() > MAX_LABELLED
    for vid, g in vehicles.groupby("id") if len(vehicles) else ():
        (line,) = ax_x.plot(g.time_s, g.position_m, lw=1, label=None if many else str(vid))
        ax_v.plot(
            g.time_s,
            g.speed_mps,
            lw=1,
            color=line.get_color(),
            label=None if many else f"{vid} (true)",
        )
        tr = g[g["tracked"].astype(str).str.lower() == "true"]
        if len(tr):
            est = pd.to_numeric(tr.est_speed_mps, errors="coerce")
            std = pd.to_numeric(tr.est_speed_std_mps, errors="coerce").fillna(0.0)
            ax_v.plot(
                tr.time_s,
                est,
                "--",
                lw=1,
                color=line.get_color(),
                label=None if many else f"{vid} (tracked)",
            )
            ax_v.fill_between(tr.time_s, est - std, est + std, color=line.get_color(), alpha=0.2)


def _gaps(ax_g, steps: pd.DataFrame) -> None:
    """The gap the motion planner knew against the true one, and the EV's lane."""
    for col, style, name in (
        ("known_gap_m", "b-", "known to the motion planner"),
        ("true_gap_m", "r:", "true"),
    ):
        if col in steps:
            ax_g.plot(steps.time_s, pd.to_numeric(steps[col], errors="coerce"), style, label=name)
    ax_g.set_ylabel("gap to the lead [m]")
    if "ev_lane" in steps and steps["ev_lane"].nunique() > 1:  # lane changes: the EV's lane
        ax_lane = ax_g.twinx()
        ax_lane.step(steps.time_s, steps.ev_lane, "g-", where="post", lw=1)
        ax_lane.set_ylabel("EV lane (green)")
        ax_lane.set_yticks(sorted(steps["ev_lane"].unique()))


def _q_values(ax_q, decisions: pd.DataFrame) -> None:
    """Each action's Q mean +- std at every decision, the chosen one marked."""
    q_values = pd.to_numeric(decisions["q_mean"], errors="coerce") if len(decisions) else []
    if len(decisions) and not np.isfinite(q_values).any():  # a planner without a tree
        ax_q.text(
            0.5,
            0.5,
            "no Q values: this planner reports none (only its actions)",
            ha="center",
            va="center",
            transform=ax_q.transAxes,
            fontsize=9,
        )
        ax_q.set_yticks([])
    elif len(decisions):
        per = decisions.drop_duplicates(["decision", "action"])
        for i, (label, g) in enumerate(per.groupby("action", sort=False)):
            mean = pd.to_numeric(g.q_mean, errors="coerce")
            std = np.sqrt(pd.to_numeric(g.q_var, errors="coerce").clip(lower=0.0))
            (line,) = ax_q.plot(g.time_s, mean, lw=1, label=label)
            ax_q.fill_between(g.time_s, mean - std, mean + std, color=line.get_color(), alpha=0.12)
            chosen = g[g["chosen"].astype(str).str.lower() == "true"]
            ax_q.plot(
                chosen.time_s,
                pd.to_numeric(chosen.q_mean, errors="coerce"),
                "o",
                ms=3,
                color=line.get_color(),
            )
    if len(decisions) and np.isfinite(q_values).any():
        ax_q.set_yscale("symlog", linthresh=10.0)
        ax_q.set_ylabel("Q mean +- std (reward, symlog)")
    else:
        ax_q.set_ylabel("Q (none)")
