"""The figures: readable by construction (no overprinted labels, no line that runs back
and forth along its axis, each point drawn once), checked on the figure objects."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402
import pytest  # noqa: E402

from raqmdp.tree.models import safe_distance  # noqa: E402
from runners.paper import exp1, exp2  # noqa: E402
from runners.paper.plots import merge_figure  # noqa: E402

RANGES = (30.0, 50.0, 53.0, 60.0, 100.0)


def _by_range() -> pd.DataFrame:
    rows = []
    for i, planner in enumerate(exp1.PLANNERS):
        for r in RANGES:
            v, jerk = 10.0 + 0.1 * r + i, 4.0 + i + (r % 7) / 3
            rows.append(
                {
                    "planner": planner,
                    "sensor_range_m": r,
                    "v_mean_mps": v,
                    "v_mean_lo": v - 1,
                    "v_mean_hi": v + 1,
                    "max_abs_jerk_mps3": jerk,
                    "jerk_lo": jerk - 1,
                    "jerk_hi": jerk + 1,
                    "crash_share": 1.0 if planner == "mcts-p0" and r < 53 else 0.0,
                }
            )
    return pd.DataFrame(rows)


def _data_lines(ax):
    return [line for line in ax.get_lines() if len(line.get_xdata()) > 1]


def test_rss_safe_speed_inverts_the_safe_distance():
    assert exp1.rss_safe_speed(53.19) == pytest.approx(19.17, abs=0.01)  # the paper's check
    for r in (20.0, 60.0, 150.0):
        assert float(safe_distance(exp1.rss_safe_speed(r), 0.0)) == pytest.approx(r, abs=1e-6)


def test_figure1_plots_speed_and_jerk_against_range_without_labels_on_points():
    fig = exp1.figure1_figure(_by_range())
    try:
        speed_ax, jerk_ax = fig.axes
        assert "speed" in speed_ax.get_ylabel() and "jerk" in jerk_ax.get_ylabel()
        assert "sensor range R" in jerk_ax.get_xlabel()
        for ax in (speed_ax, jerk_ax):
            assert len(ax.texts) == 0  # no per-point labels to overprint
            planner_lines = [ln for ln in _data_lines(ax) if ln.get_linestyle() == "-"]
            assert len(planner_lines) == len(exp1.PLANNERS)
            for line in planner_lines:  # x is R: each line runs left to right, once
                assert np.all(np.diff(np.asarray(line.get_xdata(), float)) > 0)
        # the three planners at one R sit side by side, not on top of each other
        firsts = sorted(float(ln.get_xdata()[0]) for ln in _data_lines(jerk_ax))
        assert len(set(firsts)) == len(exp1.PLANNERS)
        crossed = [c for c in speed_ax.collections if c.get_label() == "some episodes crashed"]
        assert len(crossed) == 1 and len(crossed[0].get_offsets()) == 2  # P0 at 30 and 50
    finally:
        plt.close(fig)


def _episodes() -> pd.DataFrame:
    rng = np.random.default_rng(0)
    rows = []
    for planner in exp2.PLANNERS:
        values = rng.normal(1.0, 0.2, 30)
        values[0] = 5.0  # an outlier
        for seed, value in enumerate(values):
            rows.append(
                {
                    "planner": planner,
                    "seed": seed,
                    "ego_start_offset_m": 0.0,
                    "status": "ok",
                    "headway_at_merge_s": value,
                    "gap_at_merge_m": 20 * value,
                    "max_abs_jerk_mps3": 4 * value,
                }
            )
    return pd.DataFrame(rows)


def test_distributions_draw_each_episode_once():
    fig = exp2.distributions_figure(_episodes())
    try:
        for ax in fig.axes[:3]:
            dots = sum(len(c.get_offsets()) for c in ax.collections)
            assert dots == 30 * len(exp2.PLANNERS)  # every episode, the outlier included
            markers = [
                ln
                for ln in ax.get_lines()
                if ln.get_marker() not in ("None", "", None) and len(ln.get_xdata())
            ]
            # only the mean of each box carries a marker: no flier drawn a second time
            assert all(len(ln.get_xdata()) == 1 for ln in markers)
            assert len(markers) == len(exp2.PLANNERS)
    finally:
        plt.close(fig)


def _trace(ev_speed: float, mv_estimate_offset: float = 0.0) -> list[dict]:
    return [
        {
            "time_s": 0.05 * k,
            "ev_speed_mps": ev_speed,
            "mv_speed_mps": 20.0 + 0.01 * k,
            "mv_speed_estimate_mps": 19.0 + 0.01 * k + mv_estimate_offset,
            "mv_speed_std_mps": 1.0,
            "mv_gap_m": -2.0 + 0.1 * k,
        }
        for k in range(50)
    ]


def test_merge_figure_shows_the_merging_vehicle_and_the_gap():
    traces = {"mcts-genie": _trace(20.0), "mcts-noisy": _trace(21.0), "ra-qmdp": _trace(19.0)}
    fig = merge_figure(traces, exp2.LABELS, "test")
    try:
        speed_ax, gap_ax = fig.axes
        labels = [ln.get_label() for ln in speed_ax.get_lines()]
        # identical MV columns in every trace: one line each, not three on top of another
        assert labels.count("MV, true speed (every planner)") == 1
        assert labels.count("MV as tracked (every planner)") == 1
        assert sum(label.startswith("EV, ") for label in labels) == 3
        assert "gap" in gap_ax.get_ylabel()
        gap_lines = [ln for ln in gap_ax.get_lines() if ln.get_label() in exp2.LABELS.values()]
        assert len(gap_lines) == 3
        assert float(gap_lines[0].get_ydata()[0]) == pytest.approx(-2.0)  # mv_gap_m itself
    finally:
        plt.close(fig)
    traces["ra-qmdp"] = _trace(19.0, mv_estimate_offset=0.5)  # another tracked estimate
    fig = merge_figure(traces, exp2.LABELS, "test")
    try:
        labels = [ln.get_label() for ln in fig.axes[0].get_lines()]
        assert sum(label.startswith("MV as tracked, ") for label in labels) == 3
    finally:
        plt.close(fig)


def test_an_episode_without_a_ttc_goes_to_the_none_column_not_to_a_value():
    import pandas as pd

    from runners.paper.exp3 import NONE_JITTER, ttc_positions

    ttc = pd.Series([3.0, float("nan"), 12.5, float("nan")])
    x = ttc_positions(ttc, none_x=30.0, seed=1)
    assert x[0] == 3.0 and x[2] == 12.5
    assert all(abs(x[i] / 30.0 - 1.0) <= NONE_JITTER for i in (1, 3)) and x[1] != x[3]
    assert ttc_positions(ttc, 30.0, seed=1).equals(x)  # seeded: the same figure twice


def test_allocation_figure_has_a_title_and_a_log_regret_axis():
    import pandas as pd

    from runners.paper.allocation_study import RULES, allocation_figure

    table = pd.DataFrame(
        [
            {"rule": r, "queries": q, "agreement": 0.8, "regret_mean": v}
            for r in RULES
            for q, v in ((2000, 0.5), (20000, 0.0))
        ]
    )
    fig = allocation_figure(table, 7)
    assert "7 recorded beliefs" in fig._suptitle.get_text()
    assert fig.axes[1].get_yscale() == "symlog"
