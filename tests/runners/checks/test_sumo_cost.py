"""runners.checks.sumo_cost: SUMO alone with the episode's options and their variants."""

import pytest

from runners.checks.sumo_cost import SNAPSHOTS, VARIANTS, main, time_snapshots, time_steps, variant

ARGS = ["--lanechange.duration", "3.0", "--device.ssm.probability", "1"]


def test_variants_drop_an_option_with_its_value_or_add_one():
    assert variant(ARGS, VARIANTS["episode"]) == ARGS
    assert variant(ARGS, VARIANTS["no continuous lane change"]) == ARGS[2:]
    assert variant(ARGS, VARIANTS["no collision check"]) == ARGS + ["--ignore-accidents", "true"]


@pytest.mark.sumo
def test_sumo_alone_is_timed_and_its_vehicles_counted(capsys):
    config = {"scenario": "dense-highway", "planner": "sumo", "seed": 0, "traffic_density": 5}
    for change in VARIANTS.values():
        timed = time_steps(config, change, steps=20)
        assert timed["ms_per_step"] > 0 and timed["max_vehicles"] > 20
    assert main(["--scenario", "stationary-object", "--steps", "10", "--rounds", "1"]) == 0
    out = capsys.readouterr().out
    assert "--lanechange.duration" not in out.splitlines()[0]  # lane keeping: not continuous
    assert all(name in out for name in VARIANTS)


@pytest.mark.sumo
def test_snapshot_reads_are_timed_apart_from_the_step(capsys):
    config = {"scenario": "stationary-object", "planner": "sumo", "seed": 0}
    timed = {read: time_snapshots(config, read, steps=20) for read in SNAPSHOTS}
    assert timed["none"]["max_vehicles"] == 0  # nothing read
    for read in SNAPSHOTS[1:]:  # the ego, the object and the first of the flow
        assert timed[read]["max_vehicles"] >= 2 and timed[read]["read_ms"] > 0
    assert len({timed[read]["max_vehicles"] for read in SNAPSHOTS[1:]}) == 1  # the same world
    # a lane scenario's finite tracking range: the context subscription reads fewer vehicles
    lanes = {"scenario": "dense-highway", "planner": "sumo", "seed": 0, "traffic_density": 5}
    near = time_snapshots(lanes, "subscriptions", steps=20)["max_vehicles"]
    every = time_snapshots(lanes, "all subscribed", steps=20)["max_vehicles"]
    assert 1 < near < every
    assert (
        main(["--snapshot", "--scenario", "stationary-object", "--steps", "5", "--rounds", "1"])
        == 0
    )
    out = capsys.readouterr().out
    assert all(f"  {name} " in out for name in SNAPSHOTS)
