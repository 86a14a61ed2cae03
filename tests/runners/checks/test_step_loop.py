"""runners.checks.step_loop's figures from its runs' measurements (hand-computed)."""

from __future__ import annotations

import math

import pytest

import raqmdp.cosim.session as session
import raqmdp.planning.planner as planner
from runners.checks.step_loop import PHASES, floor, frame_times, frames_lines, summary


def _run(wall, search, decide, **phases):
    return {
        "wall_s": wall,
        "search_s": search,
        "decide_s": decide,
        "phase_s": {p: phases.get(p, 0.0) for p in PHASES},
    }


def test_floor_is_decide_and_sumo_over_search():
    run = _run(1.5, 1.0, 1.05, start=0.04, sumo_step=0.06, snapshot=0.2, perception=0.1)
    assert math.isclose(floor(run), (1.05 + 0.04 + 0.06) / 1.0)
    assert floor(_run(1.0, 0.0, 0.0, sumo_step=0.5)) == math.inf  # `sumo`: no search


def test_summary_takes_medians_over_rounds_and_splits_the_rest():
    rows = [
        _run(1.5, 1.0, 1.05, start=0.04, sumo_step=0.06, snapshot=0.2),
        _run(1.6, 1.0, 1.10, start=0.04, sumo_step=0.06, snapshot=0.2),
        _run(1.7, 1.0, 1.20, start=0.04, sumo_step=0.06, snapshot=0.3),
    ]
    s = summary(rows)
    assert math.isclose(s["ratio"], 1.6)
    assert math.isclose(s["floor"], 1.2)  # (1.10 + 0.10) / 1.0, the median run's
    assert math.isclose(s["decide+"], 0.10)
    # other = wall - search - phases: 0.20, 0.30, 0.30
    assert math.isclose(s["other"], 0.30)


def test_frames_lines_count_the_first_frames_excess_over_the_steady_ones():
    frame = [100.0, 90.0, 60.0, 50.0, 50.0, 40.0, 50.0, 60.0, 50.0, 50.0]
    line, snap = frames_lines("x", {"frame": frame, "snapshot": [20.0] * 5 + [10.0] * 5})
    # steady: the median of the second half (40, 50, 60, 50, 50) = 50; excess 50 + 40 + 10
    assert "steady 50 us" in line and "excess 100 us a decision" in line
    assert line.startswith("x: frame by index after a decision [us] 0:100 1:90 2:60")
    assert "steady 10 us" in snap and "excess 50 us a decision" in snap


@pytest.mark.sumo
def test_frame_times_are_one_per_index_after_a_decision_and_restore_the_methods():
    decide, snapshot = planner.RAQMDPPlanner.decide, session.SumoSession.snapshot
    config = {"scenario": "highway-ramp", "planner": "ra-qmdp", "seed": 0, "queries": 200}
    times = frame_times(config, episodes=1)
    assert set(times) == {"frame", "snapshot"}
    for us in times.values():
        assert len(us) == 10 and all(0.0 < t < 1e5 for t in us)
    assert all(s < f for s, f in zip(times["snapshot"], times["frame"]))  # a part of it
    assert planner.RAQMDPPlanner.decide is decide
    assert session.SumoSession.snapshot is snapshot
