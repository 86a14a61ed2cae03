"""The belief over what a blocked view may hide (BeliefContext.hidden_from_m).

The phantom of a lane stands at the first road coordinate the sensor cannot see on it
when that is nearer than the sensor range R, with the phantom's usual probability; the
EV's front is at 100 m, R = 60 m, the phantom 5 m long.
"""

from __future__ import annotations

import math

import pytest

from raqmdp import EgoState
from raqmdp.perception import Track
from raqmdp.planning.baselines import BeliefContext, build_belief
from raqmdp.planning.unscented import belief_samples
from raqmdp.tree.road import Road
from raqmdp.world import VehicleTruth, WorldSnapshot

EGO = EgoState(100.0, 25.0)


def phantoms(belief):
    return [
        (o.id, o.position_m, o.existence_prob, o.lane)
        for o in belief.objects
        if o.id.startswith("phantom")
    ]


@pytest.mark.parametrize(
    "hidden, front",
    [
        (130.0, 135.0),  # hidden 30 m ahead, nearer than R: rear at 130
        (math.inf, 165.0),  # seen to the range: at R as before
        (200.0, 165.0),  # hidden only beyond R: at R
        (95.0, 105.0),
    ],
)  # hidden from behind the EV's front: rear at the front (gap 0)
def test_the_phantom_stands_where_the_view_is_first_blocked(hidden, front):
    context = BeliefContext(sensor_range_m=60.0, hidden_from_m=(hidden,))
    assert phantoms(build_belief("ra-qmdp", EGO, [], context)) == [("phantom", front, 0.1, 0)]
    assert phantoms(build_belief("mcts-p1", EGO, [], context)) == [("phantom", front, 1.0, 0)]
    for planner in ("mcts-p0", "mcts-noisy"):
        assert phantoms(build_belief(planner, EGO, [], context)) == []
    samples = belief_samples(build_belief("ra-qmdp", EGO, [], context)).samples
    assert [s.weight for s in samples] == pytest.approx([0.1, 0.9])


def test_without_hidden_from_the_belief_is_as_before():
    plain = BeliefContext(sensor_range_m=60.0)
    seen = BeliefContext(sensor_range_m=60.0, hidden_from_m=(math.inf,))
    for planner in ("ra-qmdp", "mcts-p1", "mcts-p0"):
        assert build_belief(planner, EGO, [], plain) == build_belief(planner, EGO, [], seen)


def test_an_unlimited_range_still_gets_a_phantom_where_the_view_is_blocked():
    context = BeliefContext(sensor_range_m=math.inf, hidden_from_m=(150.0,))
    assert phantoms(build_belief("ra-qmdp", EGO, [], context)) == [("phantom", 155.0, 0.1, 0)]
    assert phantoms(build_belief("ra-qmdp", EGO, [], BeliefContext())) == []


def test_each_lane_gets_its_own_hidden_phantom():
    ego = EgoState(100.0, 25.0, lane=1)
    context = BeliefContext(
        sensor_range_m=100.0,
        phantom_lanes=(0, 1, 2),
        road=Road.straight(3),
        hidden_from_m=(math.inf, 150.0, 120.0),
    )
    assert phantoms(build_belief("ra-qmdp", ego, [], context)) == [
        ("phantom@lane0", 205.0, 0.1, 0),
        ("phantom", 155.0, 0.1, 1),
        ("phantom@lane2", 125.0, 0.1, 2),
    ]
    # a tracked vehicle ahead in a lane whose view is blocked: the prior stands beyond
    # its front (what it may hide), not inside it
    truck = Track("truck", 130.0, 20.0, 0.0, 12.0, -math.inf, 0.0, 1.0, 1.0, lane=2)
    assert phantoms(build_belief("ra-qmdp", ego, [truck], context))[2] == (
        "phantom@lane2",
        135.0,
        0.1,
        2,
    )
    # ... and none where nothing hides the view past it
    seen = BeliefContext(
        sensor_range_m=100.0,
        phantom_lanes=(0, 1, 2),
        road=Road.straight(3),
        hidden_from_m=(math.inf, 150.0, math.inf),
    )
    assert [p[0] for p in phantoms(build_belief("ra-qmdp", ego, [truck], seen))] == [
        "phantom@lane0",
        "phantom",
    ]


def test_the_spread_model_starts_at_the_hidden_point():
    w = 2.0 * 3.0 * math.log(9.0)
    context = BeliefContext(sensor_range_m=60.0, phantom="spread", hidden_from_m=(130.0,))
    got = phantoms(build_belief("ra-qmdp", EGO, [], context))
    assert [p[1] for p in got] == pytest.approx([135.0, 135.0 + w, 135.0 + 2 * w])
    assert [p[2] for p in got] == pytest.approx([0.1 / 3] * 3)


def test_the_truth_never_enters_the_prior():
    # a stopped car hidden 40 m ahead (truth only): the ra-qmdp belief is the same with
    # and without the truth, and its phantom stands where the view is blocked (130)
    hidden = VehicleTruth("stopped", 145.0, 0.0, 0.0, 4.5, 0, "e")
    world = WorldSnapshot(0.0, VehicleTruth("ego", 100.0, 25.0, 0.0, 5.0, 0, "e"), (hidden,))
    context = BeliefContext(sensor_range_m=60.0, hidden_from_m=(130.0,))
    with_truth = build_belief(
        "ra-qmdp", EGO, [], context, truth=world, objects_of_interest=["stopped"]
    )
    assert with_truth == build_belief("ra-qmdp", EGO, [], context)
    assert [o.id for o in with_truth.objects] == ["phantom"]


@pytest.mark.parametrize("hidden", [(130.0, 140.0), (), (math.nan,)])
def test_hidden_from_needs_one_number_per_lane(hidden):
    with pytest.raises(ValueError, match="hidden_from_m"):
        BeliefContext(sensor_range_m=60.0, hidden_from_m=hidden)
