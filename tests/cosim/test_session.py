"""SumoSession on the real scenarios; each SUMO test runs in its own spawned process
(libsumo holds one simulation per process)."""

from __future__ import annotations

import multiprocessing
import shutil
import subprocess
import sys
from concurrent.futures import ProcessPoolExecutor

import pytest
from repo_paths import LIBRARY

from raqmdp.world import IN_LANE


def _in_own_process(function, *args):
    with ProcessPoolExecutor(1, mp_context=multiprocessing.get_context("spawn")) as pool:
        return pool.submit(function, *args).result(timeout=60)


def _started(name_or_path, seed=1):
    """A session with the ego inserted and taken over (call inside a worker)."""
    from raqmdp.cosim.scenario import load_scenario
    from raqmdp.cosim.session import SumoSession

    sim = SumoSession(load_scenario(name_or_path), seed=seed).start()
    while not sim.ego_present():
        sim.step()
    sim.take_control_of_ego()
    return sim


# ------------------------------------------------------------------ workers


def _takeover_worker(accels):
    sim = _started("stationary-object")
    try:
        expected = sim.snapshot().ego.speed_mps
        worst = 0.0
        for accel in accels:
            expected = max(0.0, expected + accel * 0.05)
            sim.apply_ego_acceleration(accel)
            sim.step()
            worst = max(worst, abs(sim.snapshot().ego.speed_mps - expected))
        return worst, expected
    finally:
        sim.close()


def _obstacle_worker():
    sim = _started("stationary-object")
    try:
        first = sim.snapshot()
        obstacle = first.other("obstacle")
        start_gap = obstacle.position_m - obstacle.length_m - first.ego.position_m
        collided, min_gap = [], float("inf")
        while sim.time_s < 30.0 and not collided:
            sim.apply_ego_acceleration(2.0)
            sim.step()
            world = sim.snapshot()
            obstacle = world.other("obstacle")
            min_gap = min(min_gap, obstacle.position_m - obstacle.length_m - world.ego.position_m)
            collided = sim.colliding_with_ego()
        lanes_of_others = {v.id: v.lane_index for v in world.others}
        return (start_gap, obstacle.lane_from_m, collided, min_gap, sim.time_s, lanes_of_others)
    finally:
        sim.close()


def _ramp_worker():
    sim = _started("highway-ramp")
    try:
        first = sim.snapshot()
        mv0 = first.other("merger")
        result = {
            "mv_ahead_m": mv0.position_m - first.ego.position_m,
            "mv_start_m": mv0.position_m,
            "lane_from_start": mv0.lane_from_m,
            "max_jump_m": 0.0,
        }
        previous = mv0
        while sim.time_s < 8.0:
            sim.apply_ego_acceleration(0.0)
            sim.step()
            world = sim.snapshot()
            mv = world.other("merger")
            result["max_jump_m"] = max(
                result["max_jump_m"], abs(mv.position_m - previous.position_m - mv.speed_mps * 0.05)
            )
            if previous.position_m < 300.0 <= mv.position_m:
                result["merge_speed_mps"] = mv.speed_mps
                result["ego_speed_at_merge_mps"] = world.ego.speed_mps
            previous = mv
        result["lane_from_end"] = previous.lane_from_m
        result["edge_end"] = previous.edge_id
        return result
    finally:
        sim.close()


def _second_session_worker():
    from raqmdp.cosim.scenario import load_scenario
    from raqmdp.cosim.session import SumoSession

    first = _started("stationary-object")
    try:
        try:
            SumoSession(load_scenario("highway-ramp"), seed=2).start()
            refused = None
        except RuntimeError as exc:
            refused = str(exc)
        first.step()  # the first simulation is untouched
        still_running = first.snapshot().ego.id == "ego"
        version = first.sumo_version()
    finally:
        first.close()
        first.close()  # twice is fine
    with SumoSession(load_scenario("highway-ramp"), seed=2) as again:  # after close: ok
        again.step()
        restarted = again.ego_present()
    return refused, still_running, version, restarted


def _bad_start_worker(folder):
    from raqmdp.cosim.scenario import ScenarioError, load_scenario
    from raqmdp.cosim.session import SumoSession

    scenario = load_scenario(folder)  # valid XML, so validation passes
    try:
        with SumoSession(scenario, seed=1):
            return None
    except ScenarioError as exc:
        return str(exc), SumoSession._active is None


# ------------------------------------------------------------------ tests


@pytest.mark.sumo
def test_ego_speed_follows_integrated_command():
    accels = [2.0] * 20 + [-8.0] * 10 + [0.5, -1.5, 1.0, -3.0] * 10 + [-8.0] * 120
    worst, final = _in_own_process(_takeover_worker, accels)
    assert worst <= 1e-6
    assert final == 0.0  # clipped at standstill, never reversing


@pytest.mark.sumo
def test_obstacle_400m_ahead_and_crash_is_reported():
    start_gap, lane_from, collided, min_gap, t, lanes = _in_own_process(_obstacle_worker)
    assert start_gap == pytest.approx(400.0, abs=1.0)
    assert lane_from == IN_LANE
    assert collided == ["obstacle"] or min_gap <= 0.0
    assert t < 20.0
    assert all(lane == 1 for vid, lane in lanes.items() if vid != "obstacle")


@pytest.mark.sumo
def test_ramp_merger_ahead_and_free_idm_to_merge_point():
    result = _in_own_process(_ramp_worker)
    assert result["mv_ahead_m"] == pytest.approx(3.0, abs=0.05)
    assert result["mv_start_m"] == pytest.approx(195.0, abs=0.05)
    assert result["lane_from_start"] == 300.0
    assert result["merge_speed_mps"] == pytest.approx(25.46, abs=0.5)
    assert result["ego_speed_at_merge_mps"] == pytest.approx(20.0, abs=1e-6)
    assert result["max_jump_m"] < 0.5  # road coordinate continuous through the junction
    assert result["lane_from_end"] == IN_LANE and result["edge_end"] == "main_out"


@pytest.mark.sumo
def test_second_concurrent_session_refused():
    refused, still_running, version, restarted = _in_own_process(_second_session_worker)
    assert refused is not None and "already running" in refused
    assert still_running and version.startswith("SUMO 1.28")
    assert restarted


@pytest.mark.sumo
def test_sumo_load_failure_names_the_config(tmp_path):
    folder = tmp_path / "highway-ramp"
    shutil.copytree(LIBRARY / "highway-ramp", folder)
    routes = folder / "highway-ramp.rou.xml"
    # the merger's route has an edge the net lacks: the loader only reads the ego's and
    # the merger's route up to where they join, so SUMO is the one that refuses it
    routes.write_text(
        routes.read_text().replace('edges="ramp main_out"', 'edges="ramp main_out no_such_edge"')
    )
    message, released = _in_own_process(_bad_start_worker, str(folder))
    assert "highway-ramp.sumocfg" in message and "no_such_edge" in message
    assert released


def test_an_ego_route_the_net_lacks_is_refused_before_sumo(tmp_path):
    folder = tmp_path / "highway-ramp"
    shutil.copytree(LIBRARY / "highway-ramp", folder)
    routes = folder / "highway-ramp.rou.xml"
    routes.write_text(
        routes.read_text().replace('edges="main_in main_out"', 'edges="main_in no_such_edge"')
    )
    from raqmdp.cosim.scenario import ScenarioError, load_scenario

    with pytest.raises(ScenarioError, match="ego.route.*no_such_edge"):
        load_scenario(folder)


def test_session_module_does_not_import_libsumo():
    code = (
        "import sys, raqmdp.cosim.session, raqmdp.cosim.scenario; "
        "sys.exit('libsumo' in sys.modules)"
    )
    assert subprocess.run([sys.executable, "-c", code], timeout=60).returncode == 0
