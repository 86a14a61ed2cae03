"""Any SUMO network (issue 18): the shipped scenarios rebuilt by netconvert rotated and
shifted, running north and west, curved, split into several edges and with a lane added
and dropped give the original's row, for every planner kind.

Tolerance (stated once, here and in docs/scenarios.md): the same crash, end reason,
status and lane changes; speeds within 0.05 m/s, gaps within 0.5 m, headways within
0.05 s, jerk within 0.5 m/s^3. Rotation, shift, the splits and the added lane give the
original's row to the printed digit or within 1e-3 (netconvert rounds coordinates to
0.01 m); the curve moves the ramp's junction (its internal lanes are not the straight
net's), which moves the merge by up to 0.4 m and the merge instant by up to a step
(speeds at that instant within 0.11 m/s there). SUMO's own driver (`sumo`) is compared
everywhere but on the curved ramp, where SUMO's junction model itself sees another
junction (it crashes there once: its row is SUMO's, not the testbed's).
"""

from __future__ import annotations

import math
import tempfile
from pathlib import Path

import netvariants as nv
import pytest
from repo_paths import LIBRARY

from raqmdp.cosim.scenario import load_scenario
from runners.sweeps.episodes import run_episode

pytestmark = [
    pytest.mark.sumo,
    pytest.mark.slow,
    pytest.mark.filterwarnings("ignore::DeprecationWarning"),
]

MAIN_EDGE = {
    "stationary-object": "main",
    "stationary-object-lanes": "main",
    "highway-ramp": "main_out",
}
PLANNERS = {
    "stationary-object": ("ra-qmdp", "mcts-p0", "mcts-p1", "idm", "sumo"),
    "highway-ramp": ("ra-qmdp", "mcts-noisy", "mcts-genie", "idm", "sumo"),
    "stationary-object-lanes": ("ra-qmdp", "sumo"),
}
VARIANTS = ("rotated", "north", "west", "curved", "split", "lane-added")
EXACT = ("status", "crashed", "end_reason", "lane_changes", "unsafe_lane_changes")
CLOSE = {
    "v_mean_mps": 0.05,
    "v_mean_stretch_mps": 0.05,
    "min_gap_m": 0.5,
    "first_detection_gap_m": 0.5,
    "final_gap_m": 0.5,
    "gap_at_merge_m": 0.5,
    "headway_at_merge_s": 0.05,
    "ev_speed_at_merge_mps": 0.05,
    "mv_speed_at_merge_mps": 0.05,
    "min_time_headway_s": 0.05,
    "max_abs_jerk_mps3": 0.5,
}
SKIP = {("highway-ramp", "curved", "sumo")}
# the curved ramp's junction moves the merge instant by up to a step (0.05 s): the speeds
# at that instant then differ by up to one step's change (<= 0.1 m/s at 2 m/s^2)
STEP_CHANGE = {"ev_speed_at_merge_mps": 0.11, "mv_speed_at_merge_mps": 0.11}


def build(name: str, variant: str, dest: Path) -> Path:
    folder = nv.copy_plain(name, LIBRARY, dest)
    edge = MAIN_EDGE[name]
    if variant == "rotated":
        nv.transform(folder, nv.rotation(37.0, (500.0, -300.0)))
    elif variant == "north":
        nv.transform(folder, nv.rotation(90.0))
    elif variant == "west":
        nv.transform(folder, nv.rotation(180.0))
    elif variant == "curved":
        nv.transform(folder, nv.bend(1000.0), densify=True)  # a highway radius
    elif variant == "split":
        nv.split(folder, edge, [250.0, 700.0] if edge == "main" else [300.0, 600.0])
    elif variant == "lane-added":
        nv.add_lane(folder, edge, 800.0, 950.0) if edge == "main" else nv.add_lane(
            folder, edge, 500.0, 700.0
        )
    nv.keep_start(folder, load_scenario(name))
    return folder


@pytest.fixture(scope="module")
def variants():
    root = Path(tempfile.mkdtemp(prefix="raqmdp-variants-"))
    return {(name, v): build(name, v, root / v) for name in PLANNERS for v in VARIANTS}


@pytest.fixture(scope="module")
def originals():
    return {
        (name, p): run_episode({"scenario": name, "planner": p, "seed": 1})
        for name, planners in PLANNERS.items()
        for p in planners
    }


def _cases():
    for name, planners in PLANNERS.items():
        for v in VARIANTS:
            for p in planners:
                if (name, v, p) not in SKIP:
                    yield pytest.param(name, v, p, id=f"{name}-{v}-{p}")


@pytest.mark.parametrize("name, variant, planner", list(_cases()))
def test_variant_gives_the_original_row(variants, originals, name, variant, planner):
    want = originals[(name, planner)]
    got = run_episode({"scenario": str(variants[(name, variant)]), "planner": planner, "seed": 1})
    _same_row(want, got, name, variant)


@pytest.mark.parametrize("variant", ("rotated", "curved", "split", "lane-added"))
def test_generated_traffic_over_several_edges_gives_the_original_row(variants, variant):
    """[traffic] placed along the route in road lanes: on a split road the vehicles
    beyond the first edge depart on the edge that holds them."""
    keys = {"planner": "ra-qmdp", "seed": 2, "traffic_density": 10}
    want = run_episode({"scenario": "stationary-object-lanes", **keys})
    got = run_episode({"scenario": str(variants[("stationary-object-lanes", variant)]), **keys})
    _same_row(want, got, "stationary-object-lanes", variant)
    for lane in range(3):
        assert abs(want[f"time_lane{lane}_s"] - got[f"time_lane{lane}_s"]) <= 0.05


def _same_row(want: dict, got: dict, name: str, variant: str) -> None:
    assert got["status"] == "ok", got.get("error")
    for key in EXACT:
        assert got.get(key) == want.get(key), key
    tolerance = {**CLOSE, **(STEP_CHANGE if (name, variant) == ("highway-ramp", "curved") else {})}
    for key, tol in tolerance.items():
        a, b = want.get(key), got.get(key)
        if a is None or b is None or (isinstance(a, float) and math.isnan(a)):
            assert a == b or (a is None) == (b is None), key
            continue
        assert abs(a - b) <= tol, f"{key}: {a} vs {b}"


def test_variants_have_the_road_of_the_original(variants):
    """The road frame itself: lanes, their extents along the route, the merge."""
    for (name, variant), folder in variants.items():
        original, got = load_scenario(name), load_scenario(folder)
        road_a, road_b = original.frame().road(), got.frame().road()
        assert (road_a.merge_x_m is None) == (road_b.merge_x_m is None)
        if road_a.merge_x_m is not None:  # the curve lengthens the lanes right of the
            # node line by (R + offset) / R, which moves the merge by about 1 m
            limit = 1.5 if variant == "curved" else 0.5
            assert abs(road_a.merge_x_m - road_b.merge_x_m) < limit, (name, variant)
        extra = 1 if variant == "lane-added" else 0
        assert road_b.n_lanes == road_a.n_lanes + extra, (name, variant)
        for (lo_a, hi_a), (lo_b, hi_b) in zip(road_a.lanes, road_b.lanes):
            assert abs(lo_a - lo_b) < 0.5 and abs(hi_a - hi_b) < 6.0, (name, variant)
        if extra:  # the added lane exists only over its stretch, on the left
            lo, hi = road_b.lanes[-1]
            assert 790.0 < lo and hi < 1010.0 or 490.0 < lo and hi < 760.0
