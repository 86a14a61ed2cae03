"""The road model in lanes: offered actions, footprints, costs per term, and lane-change
decisions through the real planner (issue 12)."""

import math

import numpy as np
import pytest

from raqmdp import PlannerConfig, RAQMDPPlanner
from raqmdp.actions import (
    LANE_CHANGE_SEVEN,
    LANE_CHANGE_YIELD,
    LANE_KEEP_FIVE,
    Action,
    ActionSpace,
    HighLevel,
)
from raqmdp.params import kernel_params
from raqmdp.perception import Track
from raqmdp.planning.baselines import BeliefContext, build_belief
from raqmdp.planning.belief import Belief, EgoState, ObjectEstimate
from raqmdp.planning.unscented import belief_samples
from raqmdp.tree.costs import TERMS
from raqmdp.tree.jit import BIG
from raqmdp.tree.mcts import search
from raqmdp.tree.road import Road, lane_rows
from raqmdp.tree.rollout import step_k, step_terms_k

LEFT, RIGHT, YIELD = 5, 6, 7  # indices in LANE_CHANGE_YIELD
TWO = Road.straight(2)


def decide(belief, actions=LANE_CHANGE_SEVEN, **config):
    return RAQMDPPlanner(PlannerConfig(seed=3, **config), actions).decide(belief)


def test_action_space_checks_its_lane_changes():
    assert len(LANE_CHANGE_SEVEN) == 7 and len(LANE_CHANGE_YIELD) == 8
    assert LANE_CHANGE_SEVEN.changes_lanes and not LANE_KEEP_FIVE.changes_lanes
    with pytest.raises(ValueError, match="lane_offset = 0 must be 1"):
        ActionSpace((Action(HighLevel.LANE_CHANGE_LEFT, -1.0, 1.0),))
    with pytest.raises(NotImplementedError):
        ActionSpace((Action(HighLevel.NEGOTIATE, -1.0, 1.0),))
    with pytest.raises(ValueError, match="lane_change_s"):
        ActionSpace(LANE_KEEP_FIVE.actions, lane_change_s=0.0)
    table = LANE_CHANGE_YIELD.table()
    assert (
        table.shape == (8, 4)
        and list(table[LEFT, 2:]) == [1.0, 1.0]
        and list(table[RIGHT, 2:]) == [-1.0, 1.0]
        and list(table[YIELD, 2:]) == [0.0, 2.0]
    )


def test_a_lane_that_does_not_exist_is_not_offered():
    # rightmost lane: no LaneChange_R; the left lane ends 50 m ahead: no LaneChange_L at
    # 25 m/s (the change needs 75 m); no merge: no Yield
    road = Road(((-math.inf, math.inf), (-math.inf, 150.0)))
    d = decide(Belief(EgoState(100.0, 25.0), (), road=road), LANE_CHANGE_YIELD)
    assert np.isnan(d.q_mean[[LEFT, RIGHT, YIELD]]).all()
    assert (d.visits[:, [LEFT, RIGHT, YIELD]] == 0).all() and np.isfinite(d.q_mean[:5]).all()
    # a merge into lane 0 ahead offers Yield; lane 1 unbounded offers LaneChange_L
    road = Road.straight(2)
    merge = Road(road.lanes, merge_x_m=300.0, merge_lane=0)
    d = decide(Belief(EgoState(100.0, 25.0), (), road=merge), LANE_CHANGE_YIELD)
    assert np.isfinite(d.q_mean[[LEFT, YIELD]]).all() and np.isnan(d.q_mean[RIGHT])


def test_no_second_lane_change_while_one_runs():
    ego = EgoState(100.0, 25.0, lane=0, target_lane=1, lane_change_steps=3)
    d = decide(Belief(ego, (), road=TWO))
    assert np.isnan(d.q_mean[[LEFT, RIGHT]]).all()
    with pytest.raises(ValueError, match="adjacent target_lane"):
        EgoState(100.0, 25.0, lane=0, target_lane=2, lane_change_steps=3)


def test_vehicles_of_other_lanes_only_count_where_the_ev_is():
    p = kernel_params()
    objs, start = lane_rows(np.array([[103.0, 25.0, 5.0, -BIG, 1.0]]), 2)  # beside the EV
    keep = step_k(100.0, 25.0, 0.0, 0, 0, 0, 0.0, 0.0, 0.0, 0, 0, objs, start, 5.0, p)
    change = step_k(100.0, 25.0, 0.0, 0, 0, 0, 0.0, -2.0, 1.0, 1, 1, objs, start, 5.0, p)
    assert not keep[7] and keep[6] < 1.0  # lane keeping: the car beside costs nothing
    assert change[7] and change[6] > 1000.0  # changing into it: a crash in the new lane
    assert change[3:6] == (0, 1, 5)  # occupies lanes 0 and 1, 5 more steps (of 6)
    # during the change both lanes count; after it only the new one
    objs, start = lane_rows(np.array([[200.0, 0.0, 5.0, -BIG, 0.0]]), 2)  # ahead in lane 0
    lane, target, rem = 0, 1, 1
    x1, v1, a1, lane, target, rem, cost, _ = step_k(
        100.0, 25.0, 0.0, lane, target, rem, 0.0, -1.0, 1.0, 0, 0, objs, start, 5.0, p
    )
    assert (lane, target, rem) == (1, 1, 0)


def test_step_terms_add_up_to_the_step_cost():
    p = kernel_params()
    objs, start = lane_rows(
        np.array([[130.0, 20.0, 5.0, -BIG, 0.0], [104.0, 26.0, 5.0, -BIG, 1.0]]), 2
    )
    for lo, hi, kind, offset in ((-8.0, -2.0, 0, 0), (-2.0, 1.0, 1, 1), (1.0, 2.0, 0, 0)):
        full = step_k(100.0, 24.0, 1.5, 0, 0, 0, 0.0, lo, hi, kind, offset, objs, start, 5.0, p)
        terms = step_terms_k(
            100.0, 24.0, 1.5, 0, 0, 0, 0.0, lo, hi, kind, offset, objs, start, 5.0, p
        )
        assert len(terms) == len(TERMS)
        assert terms.sum() == pytest.approx(full[6], rel=1e-12)
        assert (terms[TERMS.index("lane_change")] > 0) == (kind == 1)


def test_single_lane_objects_of_four_columns_still_search():
    q4, n4, _ = search(
        0.0,
        20.0,
        0.0,
        np.array([[60.0, 0.0, 5.0, -BIG]]),
        5.0,
        LANE_KEEP_FIVE,
        15,
        2000,
        np.ones(2000),
        kernel_params(),
    )
    q5, n5, _ = search(
        0.0,
        20.0,
        0.0,
        np.array([[60.0, 0.0, 5.0, -BIG, 0.0]]),
        5.0,
        LANE_KEEP_FIVE.bounds(),
        15,
        2000,
        np.ones(2000),
        kernel_params(),
    )
    assert (n4 == n5).all() and np.array_equal(q4, q5)


def stationary_ahead(alongside: bool) -> Belief:
    objects = [ObjectEstimate("obj", 100.0 + 80.0, 0.0, 5.0)]
    if alongside:
        objects.append(ObjectEstimate("side", 103.0, 25.0, 5.0, lane=1))
    return Belief(EgoState(100.0, 25.0), tuple(objects), road=TWO)


def test_passes_a_stationary_object_when_the_next_lane_is_free():
    d = decide(stationary_ahead(alongside=False))
    assert d.action.high_level is HighLevel.LANE_CHANGE_LEFT
    assert d.q_mean[LEFT] > np.nanmax(d.q_mean[:5]) + 10.0  # braking to a stop costs more


def test_does_not_change_into_a_vehicle_alongside():
    d = decide(stationary_ahead(alongside=True))
    assert d.action.high_level is HighLevel.LANE_KEEP
    assert d.q_mean[LEFT] < -1000.0  # the tree saw the crash


def test_lane_keep_only_never_changes():
    d = RAQMDPPlanner(PlannerConfig(seed=3)).decide(stationary_ahead(alongside=False))
    assert d.action.high_level is HighLevel.LANE_KEEP and len(d.q_mean) == 5


def hidden_lane_belief(
    lead_gap_m: float, lead_speed: float, range_m: float = 60.0, p: float = 0.1
) -> Belief:
    """The EV at 27 m/s behind a slower lead in lane 0; lane 1 is empty within the sensor
    range, so a stationary object may stand at R in it (the phantom, probability p)."""
    lead = Track(
        "lead", 100.0 + lead_gap_m + 5.0, lead_speed, 0.0, 5.0, -math.inf, 0.0, 1.0, 1.0, lane=0
    )
    context = BeliefContext(
        sensor_range_m=range_m, detection_at_range=p, phantom_lanes=(0, 1), road=TWO
    )
    return build_belief("ra-qmdp", EgoState(100.0, 27.0), [lead], context)


def test_the_hidden_vehicle_prior_enters_the_lane_change_belief():
    belief = hidden_lane_belief(40.0, 15.0)
    phantoms = [o for o in belief.objects if o.id.startswith("phantom")]
    assert [(o.id, o.lane, o.existence_prob) for o in phantoms] == [("phantom@lane1", 1, 0.1)]
    samples = belief_samples(belief).samples
    assert sum(s.weight for s in samples) == pytest.approx(1.0)
    assert sorted(round(s.weight, 12) for s in samples) == [0.1, 0.9]


def test_risk_aversion_avoids_a_lane_that_may_hide_a_vehicle():
    """Over situations where changing left gains speed but lane 1 may hide a stationary
    object at R = 100 m, RA-QMDP with alpha > 0 changes lanes less often than with alpha = 0, and
    the change is the action whose Q varies most over the samples (Decision record)."""
    cases = [(gap, v) for gap in (30.0, 45.0, 60.0) for v in (12.0, 18.0, 22.0)]
    counts = {}
    for alpha in (0.0, 0.1):
        n = 0
        for gap, v in cases:
            d = decide(hidden_lane_belief(gap, v, range_m=100.0), alpha=alpha)
            n += d.action_index == LEFT
            if alpha == 0.0 and d.action_index == LEFT:
                lk = int(np.nanargmax(d.q_mean[:5]))
                assert d.q_var[LEFT] > d.q_var[lk]
        counts[alpha] = n
    assert counts[0.0] >= 3  # the change pays off on the mean in most of them
    assert counts[0.1] < counts[0.0]


def test_beliefs_hold_the_planners_lanes_only():
    far = Track("far", 160.0, 25.0, 0.0, 5.0, -math.inf, 0.0, 1.0, 1.0, lane=2)
    near = Track("near", 150.0, 25.0, 0.0, 5.0, -math.inf, 0.0, 1.0, 1.0, lane=0)
    ego = EgoState(100.0, 25.0, lane=0)
    keep = build_belief("ra-qmdp", ego, [far, near], BeliefContext(lanes=(0,)))
    every = build_belief("ra-qmdp", ego, [far, near], BeliefContext(lanes=None))
    assert [o.id for o in keep.objects] == ["near"]
    assert [o.id for o in every.objects] == ["far", "near"]
    assert every.objects[0].lane == 2


def test_phantoms_in_three_lanes_cross_to_eight_realizations():
    context = BeliefContext(sensor_range_m=80.0, phantom_lanes=(0, 1, 2), road=Road.straight(3))
    belief = build_belief("ra-qmdp", EgoState(100.0, 25.0, lane=1), [], context)
    samples = belief_samples(belief).samples
    assert len(samples) == 8
    assert sum(s.weight for s in samples) == pytest.approx(1.0)
    assert max(s.weight for s in samples) == pytest.approx(0.9**3)


def test_beliefs_keep_the_two_nearest_per_lane_ahead_and_behind():
    ego = EgoState(100.0, 25.0, lane=0)
    tracks = [
        Track(f"a{k}", 100.0 + 20.0 * (k + 1), 25.0, 0.0, 5.0, -math.inf, 0.0, 1.0, 1.0, lane=0)
        for k in range(4)
    ]
    tracks += [
        Track(f"b{k}", 100.0 - 20.0 * (k + 1), 25.0, 0.0, 5.0, -math.inf, 0.0, 1.0, 1.0, lane=1)
        for k in range(3)
    ]
    belief = build_belief("ra-qmdp", ego, tracks, BeliefContext())
    assert sorted(o.id for o in belief.objects) == ["a0", "a1", "b0", "b1"]
    every = build_belief("ra-qmdp", ego, tracks, BeliefContext(nearest_per_lane=0))
    assert len(every.objects) == 7


def test_sigma_directions_are_capped_at_the_largest_offsets():
    from raqmdp.planning.unscented import SamplingConfig, reduced_sigma_points

    cov = np.diag([0.0, 4.0, 0.0, 1.0, 0.0, 0.25, 0.0, 9.0])
    points, weights, n_used, dropped = reduced_sigma_points(np.zeros(8), cov, 0.5, 0.1, 2)
    assert n_used == 2 and len(points) == 5 and weights.sum() == pytest.approx(1.0)
    moved = {int(np.flatnonzero(p)[0]) for p in points[1:]}
    assert moved == {1, 7}  # the two largest variances: speeds of objects 0 and 3
    with pytest.raises(ValueError, match="max_directions"):
        SamplingConfig(max_directions=-1)


def test_a_track_is_lost_beyond_the_tracking_range_and_found_again():
    from raqmdp.perception import Perception, SensorParams, perception_rng
    from raqmdp.world import VehicleTruth, WorldSnapshot

    params = SensorParams(range_m=math.inf, tracking_range_m=50.0)
    perception = Perception(params, perception_rng(0), {"obj"})

    def seen(car_x):
        world = WorldSnapshot(
            0.0,
            VehicleTruth("ego", 100.0, 20.0, 0.0, 5.0, 0, "e"),
            (VehicleTruth("car", car_x, 20.0, 0.0, 5.0, 1, "e", road_lane=1),),
        )
        return [t.id for t in perception.observe(world)]

    assert seen(130.0) == ["car"]  # 25 m ahead
    assert seen(170.0) == []  # 65 m: lost
    assert seen(140.0) == ["car"]  # back within range: detected again
    assert seen(40.0) == []  # 65 m behind: lost too


def test_the_kernel_cache_follows_every_module_of_the_package(tmp_path):
    from raqmdp.tree.jit import source_key

    a, b = tmp_path / "mcts.py", tmp_path / "road.py"
    a.write_text("x = 1\n")
    b.write_text("y = 1\n")
    before = source_key([a, b])
    b.write_text("y = 2\n")  # an edit to a module whose kernels mcts.py inlines
    assert source_key([a, b]) != before


def test_the_racing_root_never_expands_an_action_the_road_does_not_offer():
    """Racing forces every root action in its first round; one the road does not offer
    (a lane change mid-change or off the road) must stay untried, with no stray Q."""
    ego = EgoState(100.0, 25.0, lane=1, target_lane=0, lane_change_steps=2)
    belief = Belief(ego, (ObjectEstimate("car", 160.0, 20.0, 5.0, lane=1),), road=TWO)
    for rule in (
        {"root_rule": "racing"},
        {"split": "adaptive"},
        {"root_rule": "racing", "split": "adaptive"},
    ):
        d = decide(belief, **rule)
        assert np.isnan(d.q_samples[:, [LEFT, RIGHT]]).all()
        assert (d.visits[:, [LEFT, RIGHT]] == 0).all()
        assert np.isfinite(d.q_mean[:5]).all() and np.abs(d.q_mean[:5]).max() < 1e6
