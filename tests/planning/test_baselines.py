"""Baselines are beliefs: the same planner, other inputs."""

import math

import pytest

from raqmdp import EgoState
from raqmdp.perception import Track
from raqmdp.planning.baselines import BeliefContext, build_belief
from raqmdp.planning.unscented import belief_samples
from raqmdp.world import VehicleTruth, WorldSnapshot

EGO = EgoState(100.0, 25.0)
CTX = BeliefContext(sensor_range_m=60.0, detection_at_range=0.1)


def track(speed=20.0, var=4.0):
    return Track("mv", 103.0, speed, var, 5.0, 300.0, 0.0, 1.0, 1.0)


@pytest.mark.parametrize(
    "planner, weights",
    [("ra-qmdp", [0.1, 0.9]), ("mcts-p0", [1.0]), ("mcts-p1", [1.0]), ("mcts-noisy", [1.0])],
)
def test_experiment1_beliefs(planner, weights):
    belief = build_belief(planner, EGO, [], CTX)
    samples = belief_samples(belief).samples
    assert [s.weight for s in samples] == pytest.approx(weights)
    if planner in ("ra-qmdp", "mcts-p1"):
        phantom = samples[0].objects[0]
        assert phantom[0] - phantom[2] == pytest.approx(100.0 + 60.0)  # rear at R ahead
        assert phantom[1] == 0.0
    if planner in ("mcts-p0", "mcts-noisy"):
        assert samples[0].objects.shape[0] == 0


def test_no_phantom_once_detected():
    ctx = BeliefContext(sensor_range_m=60.0)
    obj = Track("obj", 150.0, 0.0, 0.0, 5.0, -math.inf, 0.0, 1.0, 1.0)
    assert len(belief_samples(build_belief("ra-qmdp", EGO, [obj], ctx)).samples) == 1
    behind = Track("car", 90.0, 25.0, 0.0, 5.0, -math.inf, 0.0, 1.0, 1.0)
    assert len(belief_samples(build_belief("ra-qmdp", EGO, [behind], ctx)).samples) == 2


def test_experiment2_beliefs():
    ctx = BeliefContext()
    ra = belief_samples(build_belief("ra-qmdp", EGO, [track(20.0, 4.0)], ctx)).samples
    assert [s.objects[0, 1] for s in ra] == pytest.approx(
        [20.0, 20 + 2 * math.sqrt(2), 20 - 2 * math.sqrt(2)]
    )
    noisy = belief_samples(build_belief("mcts-noisy", EGO, [track(20.0, 4.0)], ctx)).samples
    assert len(noisy) == 1 and noisy[0].objects[0, 1] == 20.0
    truth = WorldSnapshot(
        1.0,
        VehicleTruth("ego", 100.0, 25.0, 0.0, 5.0, 0, "m"),
        (VehicleTruth("mv", 103.0, 23.1, 0.5, 5.0, 0, "r", 300.0),),
    )
    genie = belief_samples(
        build_belief(
            "mcts-genie", EGO, [track(20.0, 4.0)], ctx, truth=truth, objects_of_interest=["mv"]
        )
    ).samples
    assert len(genie) == 1 and genie[0].objects[0, 1] == 23.1


def test_unknown_belief_refused():
    with pytest.raises(ValueError, match="belief 'mcts-p2': must be one of"):
        build_belief("mcts-p2", EGO, [], CTX)
