"""One episode's trace in long form, and its figure (raqmdp run --trace/--plot, raqmdp plot)."""

import subprocess
import sys

import pandas as pd
import pytest

from runners.episode_plot import plot_trace, read_trace, sibling, write_trace
from runners.sweeps.episodes import run_episode


@pytest.fixture(scope="module")
def ramp_trace(tmp_path_factory):
    _, trace = run_episode(
        {"scenario": "highway-ramp", "planner": "ra-qmdp", "seed": 1}, keep_trace=True
    )
    path = tmp_path_factory.mktemp("trace") / "t.csv"
    write_trace(path, trace)
    return path, trace


@pytest.mark.sumo
def test_trace_is_long_form(ramp_trace):
    path, trace = ramp_trace
    steps, decisions, vehicles = read_trace(path)
    assert len(steps) == len(trace) and "weights" not in steps and "visits" not in steps
    n_decisions = decisions["decision"].nunique()
    # one row per decision x action x sample: 5 actions, 3 sigma points of the MV's speed
    assert len(decisions) == n_decisions * 5 * 3
    assert set(decisions["action"]) == {
        "LaneKeep[-8,-2]",
        "LaneKeep[-2,-1]",
        "LaneKeep[-1,0]",
        "LaneKeep[0,1]",
        "LaneKeep[1,2]",
    }
    one = decisions[decisions["decision"] == 0]
    assert one.drop_duplicates("sample")["weight"].sum() == pytest.approx(1.0)
    assert (one.groupby("action")["chosen"].first().sum()) == 1
    merger = vehicles[vehicles["id"] == "merger"]
    assert len(merger) == len(steps) and merger["tracked"].any()
    tracked = merger[merger["tracked"]]
    assert (tracked["est_speed_std_mps"] > 0).all()


@pytest.mark.sumo
def test_plot_writes_a_png_from_a_real_trace(ramp_trace, tmp_path):
    path, _ = ramp_trace
    out = plot_trace(path, tmp_path / "e.png")
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and out.stat().st_size > 20_000


@pytest.mark.sumo
def test_plot_command_and_a_bad_trace(ramp_trace, tmp_path):
    path, _ = ramp_trace
    done = subprocess.run(
        [sys.executable, "-m", "runners.cli", "plot", str(path), "--out", str(tmp_path / "x.png")],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert done.returncode == 0 and (tmp_path / "x.png").exists(), done.stderr
    bad = tmp_path / "bad.csv"
    bad.write_text("a,b\n1,2\n")
    for name in ("decisions", "vehicles"):
        sibling(bad, name).write_text("a\n1\n")
    done = subprocess.run(
        [sys.executable, "-m", "runners.cli", "plot", str(bad)],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert done.returncode == 2 and "not a trace file" in done.stderr
    assert "Traceback" not in done.stderr
    assert pd.read_csv(bad).shape == (1, 2)  # untouched


def test_a_long_title_is_wrapped_not_cut_and_no_title_says_what_the_trace_holds():
    import pandas as pd

    from runners.episode_plot import TITLE_WIDTH, trace_title

    steps = pd.DataFrame({"time_s": [0.0, 12.5]})
    decisions = pd.DataFrame({"decision": [0, 0, 1]})
    long = "highway-ramp ra-qmdp seed=2  status=ok  " + "v_mean=19.67 m/s  " * 8
    wrapped = trace_title(long, steps, decisions, "t.csv")
    assert wrapped.replace("\n", " ").split() == long.split()
    assert all(len(line) <= TITLE_WIDTH for line in wrapped.splitlines())
    assert trace_title("", steps, decisions, "runs/t.csv") == "t: 12.5 s, 2 decisions"


def test_a_planner_without_q_values_gets_a_note_not_an_empty_panel(tmp_path):
    import matplotlib

    matplotlib.use("Agg")
    import pandas as pd

    from runners import episode_plot

    trace = tmp_path / "t.csv"
    pd.DataFrame(
        {"time_s": [0.0, 0.05], "ev_position_m": [0.0, 1.0], "ev_speed_mps": [20.0, 20.0]}
    ).to_csv(trace, index=False)
    pd.DataFrame(
        {
            "time_s": [0.0],
            "decision": [0],
            "action": ["LaneKeep[0,1]"],
            "q_mean": [float("nan")],
            "q_var": [float("nan")],
            "chosen": [True],
        }
    ).to_csv(tmp_path / "t.decisions.csv", index=False)
    pd.DataFrame({"time_s": [], "id": [], "speed_mps": []}).to_csv(
        tmp_path / "t.vehicles.csv", index=False
    )
    texts = []
    original = matplotlib.axes.Axes.text
    matplotlib.axes.Axes.text = lambda self, *a, **k: texts.append(a[2]) or original(self, *a, **k)
    try:
        episode_plot.plot_trace(trace, tmp_path / "t.png")
    finally:
        matplotlib.axes.Axes.text = original
    assert any("no Q values" in t for t in texts)
    assert (tmp_path / "t.png").stat().st_size > 0
