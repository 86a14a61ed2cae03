"""runners.checks.step_loop's figures from its runs' measurements (hand-computed)."""

from __future__ import annotations

import math

from runners.checks.step_loop import PHASES, floor, summary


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
