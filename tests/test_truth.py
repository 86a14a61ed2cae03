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
