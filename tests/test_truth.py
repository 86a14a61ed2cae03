"""The snapshot through SUMO's variable subscriptions (raqmdp.cosim.truth) equals the one
through the per-vehicle getters, step by step, on scenarios with departures, arrivals,
lane changes and a ramp merge; each SUMO run in its own spawned process (libsumo holds
one simulation per process)."""

from __future__ import annotations

import math
import multiprocessing
from concurrent.futures import ProcessPoolExecutor

import pytest


def _in_own_process(function, *args):
    with ProcessPoolExecutor(1, mp_context=multiprocessing.get_context("spawn")) as pool:
        return pool.submit(function, *args).result(timeout=300)


def _compare_worker(name: str, seed: int, truth_range_m: float, steps: int) -> dict:
    """Step a scenario (SUMO drives the ego), compare the two snapshots at every step and
    count what happened: departures, arrivals, lane changes, vehicles off the route."""
    from raqmdp.cosim.scenario import load_scenario
    from raqmdp.cosim.session import SumoSession
    from raqmdp.cosim.traffic import with_traffic
    from raqmdp.params import IDMParams

    seen = {"steps": 0, "mismatches": 0, "departed": 0, "arrived": 0, "lane_changes": 0,
            "off_route": 0, "vehicles": 0}
    with SumoSession(with_traffic(load_scenario(name), seed), seed=seed) as sim:
        while not sim.ego_present():
            sim.step()
        sim.let_sumo_drive_ego(IDMParams())
        sim.truth_range_m = truth_range_m
        before: dict = {}
        for _ in range(steps):
            if not sim.ego_present():
                break
            got, want = sim.snapshot(), sim.snapshot(getters=True)
            seen["mismatches"] += got != want
            now = {v.id: v for v in (got.ego,) + got.others}
            seen["vehicles"] = max(seen["vehicles"], len(now))
            if before:
                seen["departed"] += len(now.keys() - before.keys())
                seen["arrived"] += len(before.keys() - now.keys())
            seen["lane_changes"] += sum(
                1 for k, v in now.items() if k in before and before[k].edge_id == v.edge_id
                and before[k].lane_index != v.lane_index)
            seen["off_route"] += sum(1 for v in now.values() if math.isfinite(v.road_from_m))
            before = now
            seen["steps"] += 1
            sim.step()
    return seen


@pytest.mark.parametrize("name, truth_range_m", [
    ("dense-highway", math.inf),  # every vehicle subscribed, new departures each step
    ("dense-highway", 300.0),  # the ego's context subscription (the episodes' range)
    ("highway-ramp", math.inf),  # the ramp merge: off-route lanes, the join
])
def test_subscription_snapshot_equals_the_getter_snapshot(name, truth_range_m):
    seen = _in_own_process(_compare_worker, name, 0, truth_range_m, 1200)
    assert seen["steps"] > 100
    assert seen["mismatches"] == 0, seen
    if name == "highway-ramp":
        assert seen["off_route"] > 0 and seen["arrived"] > 0, seen  # merged, then left
    else:  # in and out of the snapshot (departures, arrivals, the context's edge)
        assert seen["departed"] > 0 and seen["arrived"] > 0, seen
        assert seen["lane_changes"] > 0 and seen["vehicles"] > 10, seen


@pytest.mark.parametrize("name", ["dense-highway", "highway-ramp", "curved-ramp"])
def test_lane_position_from_cached_constants_is_bit_for_bit(name):
    """`_pos_fast` (per-lane constants, bisect) == `_pos_on` (numpy per call) on every
    lane of the network, at positions on and off the shape, the ends and beyond."""
    import numpy as np

    from raqmdp.cosim.lanegeom import _pos_fast, _pos_on, _pos_table
    from raqmdp.cosim.scenario import load_scenario

    rng = np.random.default_rng(0)
    frame = load_scenario(name).frame()
    checked = 0
    for lane in frame.net.lanes.values():
        table = _pos_table(lane)
        ends = [0.0, lane.length_m, -1.0, lane.length_m + 1.0] + [float(c) for c in lane.cum_m]
        for pos in ends + list(rng.uniform(0.0, lane.length_m, 20)):
            x, y = lane.point_at(pos)
            for dx, dy in ((0.0, 0.0), tuple(rng.normal(0.0, 2.0, 2))):
                want = _pos_on(lane, pos, x + dx, y + dy)
                assert _pos_fast(table, pos, x + dx, y + dy) == want
                checked += 1
        assert _pos_fast(table, 3.0, math.nan, 0.0) == _pos_on(lane, 3.0, math.nan, 0.0)
    assert checked > 100
