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

    seen = {
        "steps": 0,
        "mismatches": 0,
        "departed": 0,
        "arrived": 0,
        "lane_changes": 0,
        "off_route": 0,
        "vehicles": 0,
    }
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
                1
                for k, v in now.items()
                if k in before
                and before[k].edge_id == v.edge_id
                and before[k].lane_index != v.lane_index
            )
            seen["off_route"] += sum(1 for v in now.values() if math.isfinite(v.road_from_m))
            before = now
            seen["steps"] += 1
            sim.step()
    return seen


@pytest.mark.parametrize(
    "name, truth_range_m",
    [
        ("dense-highway", math.inf),  # every vehicle subscribed, new departures each step
        ("dense-highway", 300.0),  # the ego's context subscription (the episodes' range)
        ("highway-ramp", math.inf),  # the ramp merge: off-route lanes, the join
    ],
)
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


def _reference_filter_run(sensor, z, dts):
    """The speed filter as it was before the step-loop work: F, Q built every frame,
    np.outer and np.eye in the Joseph update; returns the (mean, cov) of every frame."""
    import numpy as np

    from raqmdp.perception import SpeedFilter, TrackerParams
    from raqmdp.perception.tracker import H

    flt = SpeedFilter(z[0], sensor, TrackerParams())
    out = []
    for zk, dt in zip(z[1:], dts):
        f, q = flt.transition(dt)
        flt.mean = f @ flt.mean
        flt.cov = f @ flt.cov @ f.T + q
        flt.age_s += dt
        s = H @ flt.cov @ H + flt.r
        gain = flt.cov @ H / s
        flt.mean = flt.mean + gain * (zk - H @ flt.mean)
        i_kh = np.eye(3) - np.outer(gain, H)
        flt.cov = i_kh @ flt.cov @ i_kh.T + flt.r * np.outer(gain, gain)
        out.append((flt.mean.copy(), flt.cov.copy()))
    return out


@pytest.mark.parametrize("decays", [False, True])
def test_speed_filter_is_bit_for_bit_the_reference(decays):
    """The tracker's cached transitions and broadcast products change no bit: every frame's
    mean and covariance equal the reference's, with dt jittered as SUMO's times are."""
    import numpy as np

    from raqmdp.perception import SensorParams, SpeedFilter, TrackerParams

    sensor = SensorParams(
        range_m=60.0,
        speed_bias_std_mps=2.5,
        speed_white_std_mps=0.3,
        speed_bias_final_std_mps=0.5 if decays else 0.0,
        speed_noise_decay_s=2.0 if decays else math.inf,
    )
    rng = np.random.default_rng(3)
    z = 20.0 + rng.normal(0.0, 1.0, 300)
    times = np.round(np.cumsum(np.full(300, 0.05)), 2)  # 0.05 s, as float times differ
    dts = [float(b - a) for a, b in zip(times[:-1], times[1:])]
    want = _reference_filter_run(sensor, z, dts)
    flt = SpeedFilter(z[0], sensor, TrackerParams())
    for (mean, cov), zk, dt in zip(want, z[1:], dts):
        flt.predict(dt)
        flt.update(zk)
        assert np.array_equal(flt.mean, mean) and np.array_equal(flt.cov, cov)
    assert len(set(dts)) > 1  # the cache saw several dt


def _numpy_predict(flt, dt: float) -> None:
    """SpeedFilter.predict as numpy's products make it (the reference of the floats)."""
    if dt > 0:
        f, q = flt.transition(dt)
        flt.mean = f @ flt.mean
        flt.cov = f @ flt.cov @ f.T + q
        flt.age_s += dt


def _tracker_frames(monkeypatch, one_by_one: bool, sensor) -> list:
    """The tracks of 400 frames of 30 vehicles that come, go, hide and reappear."""
    import numpy as np

    from raqmdp.perception import Tracker, TrackerParams
    from raqmdp.perception import tracker as tracker_module
    from raqmdp.perception.sensor import Detection

    if one_by_one:  # numpy's products of F, Q and the update, one track after the other
        monkeypatch.setattr(
            tracker_module,
            "predict_many",
            lambda fs, dts: [_numpy_predict(f, dt) for f, dt in zip(fs, dts)],
        )
        monkeypatch.setattr(
            tracker_module,
            "step_many",
            lambda fs, dts, zs: [
                (_numpy_predict(f, dt), f.update(z)) for f, dt, z in zip(fs, dts, zs)
            ],
        )
    rng = np.random.default_rng(5)
    tracker, frames = Tracker(sensor, TrackerParams()), []
    for k in range(400):
        t = round(k * 0.05, 2)
        present = {f"v{i}" for i in range(30) if (i * 37 + k) % 211 > 15}
        seen = sorted(v for v in present if rng.random() < 0.8)
        dets = tuple(
            Detection(
                v,
                t,
                10.0 * int(v[1:]) + 20.0 * t,
                20.0 + rng.normal(),
                4.5,
                -math.inf,
                exact=v == "v7",
            )
            for v in seen
        )
        frames.append(tracker.update(t, dets, frozenset(present)))
    return frames


@pytest.mark.parametrize("decays", [False, True])
def test_stacked_tracker_equals_the_track_by_track_tracker(monkeypatch, decays):
    """The tracker's stacked Kalman predict and update give every track of every frame
    bit for bit as the per-track filters (coasting, fused, new, dropped and exact)."""
    from raqmdp.perception import SensorParams

    sensor = SensorParams(
        range_m=60.0,
        speed_bias_std_mps=2.5,
        speed_white_std_mps=0.3,
        speed_bias_final_std_mps=0.5 if decays else 0.0,
        speed_noise_decay_s=2.0 if decays else math.inf,
    )
    stacked = _tracker_frames(monkeypatch, False, sensor)
    one_by_one = _tracker_frames(monkeypatch, True, sensor)
    assert stacked == one_by_one
    assert max(len(f) for f in stacked) > 20


def test_tracker_covariances_looked_up_equal_those_made(monkeypatch):
    """A second run, whose every covariance and gain comes from the tracker's interned
    states (filter_steps._STATES and their steps), gives the frames of the first, which
    made them, and of numpy's per-track products."""
    from raqmdp.perception import SensorParams, filter_steps

    sensor = SensorParams(range_m=60.0, speed_bias_std_mps=2.5, speed_white_std_mps=0.3)
    monkeypatch.setattr(filter_steps, "_STATES", {})
    monkeypatch.setattr(filter_steps, "MADE", {"predicted": 0, "stepped": 0})
    made = _tracker_frames(monkeypatch, False, sensor)
    counts, states = dict(filter_steps.MADE), len(filter_steps._STATES)
    looked_up = _tracker_frames(monkeypatch, False, sensor)
    assert filter_steps.MADE == counts and len(filter_steps._STATES) == states  # all found
    assert counts["predicted"] > 100 and counts["stepped"] > 100
    assert not next(iter(filter_steps._STATES.values())).cov.flags.writeable  # shared
    assert made == looked_up == _tracker_frames(monkeypatch, True, sensor)


def test_interned_states_are_bounded_and_keep_live_filters_exact(monkeypatch):
    """With room for few states the tables are cleared again and again mid-run: every
    frame still equals numpy's per-track products."""
    from raqmdp.perception import SensorParams, filter_steps

    sensor = SensorParams(range_m=60.0, speed_bias_std_mps=2.5, speed_white_std_mps=0.3)
    monkeypatch.setattr(filter_steps, "_STATES", {})
    monkeypatch.setattr(filter_steps, "_MAX_STATES", 8)
    monkeypatch.setattr(filter_steps, "_MAX_STEPS", 2)
    small = _tracker_frames(monkeypatch, False, sensor)
    assert len(filter_steps._STATES) <= 8
    assert small == _tracker_frames(monkeypatch, True, sensor)


def _repeated_time_frames(monkeypatch, one_by_one: bool) -> list:
    """Frames of 10 vehicles in which each time comes twice (dt = 0: an update alone)."""
    import numpy as np

    from raqmdp.perception import SensorParams, Tracker, TrackerParams
    from raqmdp.perception import tracker as tracker_module
    from raqmdp.perception.sensor import Detection

    if one_by_one:
        monkeypatch.setattr(
            tracker_module,
            "step_many",
            lambda fs, dts, zs: [
                (_numpy_predict(f, dt), f.update(z)) for f, dt, z in zip(fs, dts, zs)
            ],
        )
    sensor = SensorParams(range_m=60.0, speed_bias_std_mps=2.5, speed_white_std_mps=0.3)
    rng = np.random.default_rng(11)
    tracker, frames = Tracker(sensor, TrackerParams()), []
    for k in range(40):
        t = round((k // 2) * 0.05, 2)
        dets = tuple(
            Detection(f"v{i}", t, 10.0 * i + 20.0 * t, 20.0 + rng.normal(), 4.5, -math.inf)
            for i in range(10 if k % 4 else 3)  # 3 filters (one by one) or 10 (stacked)
        )
        frames.append(tracker.update(t, dets))
    return frames


def test_a_repeated_frame_time_updates_without_a_predict(monkeypatch):
    """A frame at the time of the last (dt = 0) runs every filter's update without its
    predict, as SpeedFilter.predict and update one by one do."""
    fused = _repeated_time_frames(monkeypatch, False)
    assert fused == _repeated_time_frames(monkeypatch, True)
    assert fused[2] != fused[3]  # the second frame at a time still moved the estimates
