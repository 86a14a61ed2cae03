"""runners.checks.sumo_cost: SUMO alone with the episode's options and their variants."""

import pytest

from runners.checks.sumo_cost import VARIANTS, main, time_steps, variant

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
