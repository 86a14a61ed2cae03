"""The merging vehicle's intention (docs/intention.md): the scenario variant, the estimate,
the belief crossing, the baselines' beliefs and the config keys."""

import json
import math

import numpy as np
import pytest
from repo_paths import DATA as TESTS_DATA

from raqmdp.perception import SensorParams
from raqmdp.perception.intention_filter import IntentionEstimator, IntentionModel, hypothesis_accels
from raqmdp.planning.belief import Belief, EgoState, ObjectEstimate
from raqmdp.planning.intention import (
    YIELD_SUFFIX,
    intention_of,
    intention_probability,
    with_intention,
)
from raqmdp.planning.unscented import SamplingConfig, belief_samples
from raqmdp.world import NEVER_IN_LANE
from runners.checks.intention_calibration import (
    CONFIG,
    PROBES,
    expected_calibration_error,
    reliability,
)

DATA = TESTS_DATA / "intention_calibration.json"
MERGE_X = 300.0


def merger_belief(speed_var=4.0):
    objects = (
        ObjectEstimate("lead", 260.0, 22.0),
        ObjectEstimate("merger", 200.0, 20.0, lane_from_m=MERGE_X),
    )
    return Belief(EgoState(192.0, 20.0), objects, np.diag([0.0, 0.0, 0.0, speed_var]))


# ------------------------------------------------------------------ belief crossing


@pytest.mark.parametrize("p", [0.0, 0.3, 0.5, 0.97, 1.0])
def test_crossed_belief_weights_sum_to_one(p):
    samples = belief_samples(
        with_intention(merger_belief(), "merger", p), SamplingConfig(w0=0.5)
    ).samples
    assert sum(s.weight for s in samples) == pytest.approx(1.0, abs=1e-12)
    # goes: the merger at the merge point, its 3 speed sigma points, weights (1 - p) W_i;
    # yields: one sample (its sigma points differ only in the absent goes alternative)
    goes = [s for s in samples if any(row[3] == MERGE_X for row in s.objects)]
    yields = [s for s in samples if not any(row[3] == MERGE_X for row in s.objects)]
    assert sum(s.weight for s in goes) == pytest.approx(1.0 - p, abs=1e-12)
    assert sum(s.weight for s in yields) == pytest.approx(p, abs=1e-12)
    assert len(goes) == (3 if p < 1.0 else 0) and len(yields) == (1 if p > 0.0 else 0)
    if goes:
        assert sorted(s.weight for s in goes) == pytest.approx(
            sorted([(1 - p) * 0.25, (1 - p) * 0.25, (1 - p) * 0.5])
        )


def test_yield_alternative_never_enters_the_lane():
    belief = with_intention(merger_belief(), "merger", 0.4)
    alternative = next(o for o in belief.objects if o.id == "merger" + YIELD_SUFFIX)
    assert alternative.lane_from_m == NEVER_IN_LANE
    assert intention_of(belief, "merger") == pytest.approx(0.4)
    assert belief.covariance[3, 3] == 4.0 and belief.covariance[5, 5] == 0.0


def test_crossing_leaves_a_merged_or_missing_merger_alone():
    belief = merger_belief()
    assert with_intention(belief, "nobody", 0.5) is belief
    assert with_intention(belief, "merger", 0.0) is belief
    merged = Belief(belief.ego, (ObjectEstimate("merger", 310.0, 20.0, lane_from_m=MERGE_X),))
    assert with_intention(merged, "merger", 0.5) is merged
    with pytest.raises(ValueError, match="p_yield"):
        with_intention(belief, "merger", 1.5)


def test_a_belief_without_intention_samples_as_before():
    """The merge of same-sample points changes nothing for an existence-only belief."""
    phantom = ObjectEstimate("phantom", 80.0, 0.0, existence_prob=0.1)
    belief = Belief(
        EgoState(0.0, 20.0),
        (ObjectEstimate("a", 40.0, 20.0), phantom),
        np.diag([1.0, 2.0, 0.0, 0.0]),
    )
    samples = belief_samples(belief).samples
    assert len(samples) == 10  # 5 sigma points x (present, absent)
    assert sum(s.weight for s in samples) == pytest.approx(1.0)


def test_baselines_take_the_true_or_most_likely_intention():
    assert intention_probability("mcts-genie", 0.2, True) == 1.0
    assert intention_probability("mcts-genie", 0.9, False) == 0.0
    assert intention_probability("mcts-noisy", 0.7, False) == 1.0
    assert intention_probability("mcts-noisy", 0.3, True) == 0.0
    assert intention_probability("ra-qmdp", 0.3, True) == 0.3
    genie = with_intention(merger_belief(0.0), "merger", 1.0)
    assert [o.id for o in genie.objects] == ["lead", "merger" + YIELD_SUFFIX]
    assert all(o.existence_prob == 1.0 and not o.group for o in genie.objects)
    samples = belief_samples(genie).samples
    assert len(samples) == 1 and samples[0].weight == 1.0


# ------------------------------------------------------------------ the estimate


class _Track:
    def __init__(self, time_s, x, z):
        self.position_m, self.measured_speed_mps, self.last_seen_s = x, z, time_s


def _drive(yielding: bool, prior=0.5, seed=0) -> float:
    """3 s of a merger that behaves as one hypothesis, measured with white noise."""
    model = IntentionModel()
    sensor = SensorParams(range_m=math.inf, speed_white_std_mps=0.5)
    rng = np.random.default_rng(seed)
    est = IntentionEstimator(MERGE_X, prior, model, sensor)
    x, v, ego = 195.0, 20.0, 192.0
    for k in range(60):  # 20 Hz, the EV beside it at 20 m/s
        est.update(0.05 * k, _Track(0.05 * k, x, v + rng.normal(0.0, 0.5)), ego, 20.0)
        a_go, a_yield = hypothesis_accels(model, x, v, MERGE_X, ego, 20.0)
        a = a_yield if yielding else a_go
        x, v, ego = x + v * 0.05, max(v + a * 0.05, 0.0), ego + 1.0
    return est.p_yield


def test_the_estimate_follows_the_behaviour():
    assert all(_drive(True, seed=s) > 0.9 for s in range(5))
    assert all(_drive(False, seed=s) < 0.1 for s in range(5))
    est = IntentionEstimator(MERGE_X, 0.3)
    assert est.p_yield == pytest.approx(0.3)  # the prior before any evidence


def test_the_estimate_rejects_a_bad_prior():
    for prior in (0.0, 1.0, -0.1, float("nan")):
        with pytest.raises(ValueError, match="prior"):
            IntentionEstimator(MERGE_X, prior)


def test_the_estimate_is_calibrated_over_seeds():
    """Reliability table of p(yield) at 1, 2, 3 s vs the true intention, over 60 recorded
    SUMO episodes (seeds 100-159; the model's sigma_m was chosen on seeds 0-59): the
    expected calibration error is at most 0.08, and in every bin the observed frequency
    lies within 2.5 binomial standard deviations (at least 0.1) of the mean prediction."""
    records = json.loads(DATA.read_text())["records"]
    assert len(records) >= 50
    table = reliability(records)
    assert expected_calibration_error(table) <= 0.08, table
    for row in table:
        if row["n"]:
            p, n = row["mean_p"], row["n"]
            tolerance = max(0.1, 2.5 * math.sqrt(p * (1 - p) / n))
            assert abs(p - row["observed"]) <= tolerance, row


def test_the_recorded_calibration_data_is_this_code_s():
    """Two seeds re-run in SUMO give the recorded estimates (the data is not stale)."""
    from runners.sweeps.episodes import run_episode

    recorded = {r["seed"]: r for r in json.loads(DATA.read_text())["records"]}
    for seed in (100, 101):
        row = run_episode({**CONFIG, "seed": seed})
        for key in PROBES + ("mv_yields",):
            assert row[key] == pytest.approx(recorded[seed][key], abs=1e-6), (seed, key)


# ------------------------------------------------------------------ scenario and keys


def test_yielders_are_seeded_and_seed_matched_across_shares():
    from raqmdp.cosim.merger_intention import merger_yields, yield_draw

    seeds = range(2000)
    at = {s: {seed for seed in seeds if merger_yields(seed, s)} for s in (0.0, 0.3, 0.7, 1.0)}
    assert at[0.0] == set() and at[1.0] == set(seeds)
    assert at[0.3] <= at[0.7]
    for share in (0.3, 0.7):  # binomial: 4.5 standard deviations
        assert abs(len(at[share]) / 2000 - share) < 4.5 * math.sqrt(share * (1 - share) / 2000)
    assert yield_draw(7) == yield_draw(7)


def test_bad_yield_share_names_the_field():
    from runners.sweeps.episodes import checked_config

    for bad in (1.5, -0.1, "half"):
        with pytest.raises(ValueError, match="yield_share"):
            checked_config({"scenario": "highway-ramp-yield", "yield_share": bad})
    with pytest.raises(ValueError, match="intention"):
        checked_config({"scenario": "highway-ramp-yield", "intention": "guess"})


def test_yield_share_on_a_scenario_without_intention_is_refused():
    from raqmdp.cosim.merger_intention import IntentionConfig, IntentionRuntime
    from raqmdp.cosim.scenario import load_scenario

    with pytest.raises(ValueError, match=r"yield_share.*\[intention\]"):
        IntentionRuntime.setup(load_scenario("highway-ramp"), 0, IntentionConfig(yield_share=0.3))


def test_the_type_is_set_in_a_copy_not_in_the_users_folder():
    from raqmdp.cosim.merger_intention import IntentionConfig, IntentionRuntime
    from raqmdp.cosim.scenario import load_scenario, parse_xml

    scenario = load_scenario("highway-ramp-yield")
    before = {p: p.read_bytes() for p in scenario.folder.iterdir() if p.is_file()}
    for share, expected in ((0.0, "merger-go"), (1.0, "merger-yield")):
        variant, runtime = IntentionRuntime.setup(scenario, 3, IntentionConfig(yield_share=share))
        assert runtime.yields is (share == 1.0)
        if share == 1.0:  # the go type is the file's own: no copy needed for it
            assert all(scenario.folder not in p.parents for p in variant.routes)
        merger = next(
            e for e in parse_xml(variant.routes[0]).iter("vehicle") if e.get("id") == "merger"
        )
        assert merger.get("type") == expected
    assert before == {p: p.read_bytes() for p in scenario.folder.iterdir() if p.is_file()}


def test_sumo_merger_types_behave_as_documented():
    """In SUMO the go type reaches the merge point at its free-IDM speed (about 25.5 m/s,
    as in highway-ramp); the yield type brakes and lets the EV pass first."""
    from runners.sweeps.episodes import run_episode

    base = {"scenario": "highway-ramp-yield", "planner": "ra-qmdp", "seed": 1, "queries": 2000}
    go = run_episode({**base, "yield_share": 0.0})
    stay = run_episode({**base, "yield_share": 1.0})
    assert go["mv_yields"] is False and stay["mv_yields"] is True
    assert go["mv_speed_at_merge_mps"] == pytest.approx(25.5, abs=0.3)
    assert stay["mv_merged_behind"] is True
    assert stay["mv_speed_at_merge_mps"] < 24.0


def test_the_crossed_belief_keeps_its_road():
    from raqmdp.planning.belief import Belief, EgoState, ObjectEstimate
    from raqmdp.planning.intention import with_intention
    from raqmdp.tree.road import Road

    road = Road(((0.0, 1300.0), (0.0, 1300.0)), merge_x_m=300.0, merge_lane=0)
    belief = Belief(
        EgoState(192.0, 20.0), (ObjectEstimate("mv", 195.0, 20.0, 5.0, 300.0),), road=road
    )
    for p in (0.3, 1.0):
        assert with_intention(belief, "mv", p).road == road
