"""Figures shared by the experiments."""

from __future__ import annotations

from pathlib import Path

import matplotlib.pyplot as plt


def speed_over_time(
    traces: dict[str, list[dict]], labels: dict[str, str], title: str, path: Path
) -> None:
    """EV speed against time, one line per planner, from `raqmdp run --trace` rows."""
    fig, ax = plt.subplots(figsize=(7, 4))
    for planner, trace in traces.items():
        ax.plot(
            [r["time_s"] for r in trace],
            [r["ev_speed_mps"] for r in trace],
            label=labels.get(planner, planner),
        )
    ax.set_xlabel("time [s]")
    ax.set_ylabel("EV speed [m/s]")
    ax.set_title(title)
    ax.grid(alpha=0.3)
    ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=130)
    plt.close(fig)


def _column(trace: list[dict], key: str) -> list[float]:
    return [float("nan") if r.get(key) is None else r[key] for r in trace]


def _same_in_every_trace(traces: dict[str, list[dict]], key: str) -> bool:
    """True if `key` has the same values at the same times in every trace (where both
    have them): then one line stands for all planners."""
    seen: dict[float, object] = {}
    for trace in traces.values():
        for row in trace:
            value = row.get(key)
            if value is None:
                continue
            if seen.setdefault(row["time_s"], value) != value:
                return False
    return True


def merge_over_time(
    traces: dict[str, list[dict]], labels: dict[str, str], title: str, path: Path
) -> None:
    fig = merge_figure(traces, labels, title)
    fig.savefig(path, dpi=130)
    plt.close(fig)


def merge_figure(traces: dict[str, list[dict]], labels: dict[str, str], title: str):
    """Experiment 2 against time, per planner: the EV's speed beside the merging vehicle's
    (true, and as the tracker estimates it), and the signed gap from the EV's front to
    the MV's rear (> 0: the MV is ahead), from trace rows with the `mv_*` columns."""
    fig, (top, bottom) = plt.subplots(
        2, 1, figsize=(8, 6.5), sharex=True, gridspec_kw={"height_ratios": [3, 2]}
    )
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for (planner, trace), color in zip(traces.items(), colors):
        time_s = _column(trace, "time_s")
        label = labels.get(planner, planner)
        top.plot(time_s, _column(trace, "ev_speed_mps"), color=color, lw=1.8, label=f"EV, {label}")
        bottom.plot(time_s, _column(trace, "mv_gap_m"), color=color, lw=1.5, label=label)
    first = next(iter(traces.values()), [])
    for key, style, name in (
        ("mv_speed_mps", "--", "MV, true speed"),
        ("mv_speed_estimate_mps", ":", "MV as tracked"),
    ):
        if _same_in_every_trace(traces, key):  # one line, not three drawn on each other
            top.plot(
                _column(first, "time_s"),
                _column(first, key),
                color="black",
                lw=1.1,
                ls=style,
                label=f"{name} (every planner)",
            )
            continue
        for (planner, trace), color in zip(traces.items(), colors):
            top.plot(
                _column(trace, "time_s"),
                _column(trace, key),
                color=color,
                lw=0.9,
                ls=style,
                label=f"{name}, {labels.get(planner, planner)}",
            )
    top.set_ylabel("speed [m/s]")
    top.set_title(title, fontsize=10)
    top.grid(alpha=0.3)
    top.legend(fontsize=7, ncol=2, loc="lower right")
    bottom.axhline(0.0, color="grey", lw=0.8)
    bottom.set_xlabel("time [s]")
    bottom.set_ylabel("gap EV front to MV rear [m]\n(> 0: MV ahead)", fontsize=9)
    bottom.grid(alpha=0.3)
    bottom.legend(fontsize=7)
    fig.tight_layout()
    return fig
