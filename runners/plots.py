"""Figures shared by the experiments."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def speed_over_time(traces: dict[str, list[dict]], labels: dict[str, str], title: str,
                    path: Path) -> None:
    """EV speed against time, one line per planner, from `raqmdp run --trace` rows."""
    fig, ax = plt.subplots(figsize=(7, 4))
    for planner, trace in traces.items():
        ax.plot([r["time_s"] for r in trace], [r["ev_speed_mps"] for r in trace],
                label=labels.get(planner, planner))
    ax.set_xlabel("time [s]")
    ax.set_ylabel("EV speed [m/s]")
    ax.set_title(title)
    ax.grid(alpha=0.3)
    ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=130)
    plt.close(fig)
