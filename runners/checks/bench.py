"""`raqmdp bench`: decision timing of the RA-QMDP planner (a benchmark, not a test).

Times `decisions` decisions (after warm-up) of 20K queries at depth 15 for the Experiment 1
belief (2 samples: object at R with weight 0.1, road clear), the Experiment 2 belief
(3 sigma points of the merging vehicle's speed) and two lane beliefs (`lanes_belief`: 20
vehicles in 3 lanes, 7 actions; with a phantom in the EV's lane, 2 samples) and the dense
traffic of `following_belief` (11 vehicles, every lane as slow as the EV), on one thread;
the JIT compile time in a cold process (empty numba cache) and the load time with a warm
cache (both in fresh subprocesses); and how the time grows with queries, depth and the
number of vehicles. Two fixed reference loops, timed before and after the decisions, show
how fast the shared machine was meanwhile (`machine_reference`). One perception row: a
frame's line of sight (`line_of_sight_frame`: 30 vehicles, 20 occluder edges), target
0.2 ms. The step loop's overhead: short episodes (and dense-highway) in this process,
wall / search and where the rest goes (`step_loop.bench_report`; target 1.3).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
import time

import numba
import numpy as np

from raqmdp import Belief, EgoState, ObjectEstimate, PlannerConfig, RAQMDPPlanner
from raqmdp.actions import LANE_CHANGE_SEVEN, LANE_KEEP_FIVE, ActionSpace
from raqmdp.perception.occlusion import snapshot_sight, vehicle_outlines, visible_shares
from raqmdp.tree.road import Road
from raqmdp.world import IN_LANE, NEVER_IN_LANE, VehicleTruth, WorldSnapshot

from . import step_loop


def exp1_belief(range_m: float = 60.0, speed_mps: float = 20.0) -> Belief:
    ego = EgoState(100.0, speed_mps, 0.0)
    phantom = ObjectEstimate("phantom", 100.0 + range_m + 5.0, 0.0, 5.0, IN_LANE, 0.1)
    return Belief(ego, (phantom,))


def exp2_belief(sigma_mps: float = 2.0) -> Belief:
    ego = EgoState(192.0, 20.0, 0.0)
    mv = ObjectEstimate("merger", 195.0, 20.0, 5.0, lane_from_m=300.0)
    return Belief(ego, (mv,), np.diag([0.0, sigma_mps**2]))


def traffic_belief(n_vehicles: int) -> Belief:
    """The Experiment 2 belief plus n-1 more vehicles in and beside the EV's lane."""
    base = exp2_belief()
    others = [base.objects[0]]
    for i in range(1, n_vehicles):
        lane_from = IN_LANE if i % 2 else NEVER_IN_LANE
        others.append(ObjectEstimate(f"v{i}", 192.0 + 60.0 * i, 18.0 + (i % 3), 5.0, lane_from))
    cov = np.zeros((2 * n_vehicles, 2 * n_vehicles))
    cov[1, 1] = 4.0
    return Belief(base.ego, tuple(others), cov)


def lanes_belief(n_vehicles: int = 20, n_lanes: int = 3, phantoms: bool = False) -> Belief:
    """A dense 3-lane highway: the EV at 25 m/s in the middle lane, n vehicles spread over
    the lanes from 100 m behind to 200 m ahead at 20-30 m/s (exactly known); phantoms:
    the EV's lane ahead cleared and a stationary object at R = 60 m in it with p = 0.1,
    as the belief of a lane without a tracked vehicle ahead."""
    ego = EgoState(1000.0, 25.0, 0.0, lane=1)
    rng = np.random.default_rng(12)
    objects = []
    for i in range(n_vehicles):
        lane = i % n_lanes
        x = (
            1000.0
            - 100.0
            + 300.0
            * (i // n_lanes + rng.uniform(0.1, 0.9))
            / ((n_vehicles + n_lanes - 1) // n_lanes)
        )
        if phantoms and lane == 1 and x > 1000.0:
            x = 1000.0 - 40.0 - 30.0 * (i // n_lanes)
        if abs(x - 1000.0) < 8.0 and lane == 1:
            x -= 15.0
        objects.append(ObjectEstimate(f"v{i}", x, float(rng.uniform(20.0, 30.0)), 5.0, lane=lane))
    if phantoms:
        objects.append(
            ObjectEstimate("phantom", 1000.0 + 65.0, 0.0, 5.0, existence_prob=0.1, lane=1)
        )
    return Belief(ego, tuple(objects), road=Road.straight(n_lanes))


def following_belief() -> Belief:
    """Dense traffic as the lane scenarios' belief holds it, copied from a decision of
    dense-highway at 20 vehicles/km/lane (seed 1, t = 60 s): the EV at 20.95 m/s in the
    middle of 3 lanes, every lane as slow as it (20.5-21.1 m/s), the two nearest vehicles
    ahead and behind per lane, 11 vehicles. With every speed this close, the rollouts
    never reach the exact steady state that ends them early (a lead 0.02 m/s slower, a
    follower 0.1 m/s faster), so every query runs its rollout to the horizon: the
    expensive case of dense traffic."""
    ego = EgoState(1263.24, 20.95, -0.10, lane=1)
    rows = (
        ("0.3", -44.1, 20.55, 0),
        ("0.4", -9.5, 20.83, 0),
        ("0.5", 44.7, 20.72, 0),
        ("1.1", -132.4, 20.84, 1),
        ("1.2", -78.7, 21.04, 1),
        ("1.5", 46.3, 20.93, 1),
        ("1.6", 80.0, 21.02, 0),
        ("2.2", -68.1, 21.07, 2),
        ("2.3", -33.2, 21.10, 2),
        ("2.4", 22.6, 20.97, 2),
        ("2.5", 56.8, 21.13, 2),
    )
    objects = tuple(
        ObjectEstimate(f"traffic.{name}", 1263.24 + dx, v, 5.0, lane=lane)
        for name, dx, v, lane in rows
    )
    return Belief(ego, objects, road=Road.straight(3))


def time_decisions(
    belief: Belief,
    config: PlannerConfig,
    n: int,
    warmup: int = 3,
    actions: ActionSpace = LANE_KEEP_FIVE,
) -> np.ndarray:
    planner = RAQMDPPlanner(config, actions)
    for _ in range(warmup):
        planner.decide(belief)
    out = np.empty(n)
    for i in range(n):
        start = time.perf_counter()
        planner.decide(belief)
        out[i] = (time.perf_counter() - start) * 1e3
    return out


def line_of_sight_frame(
    n_vehicles: int = 30, n_edges: int = 20
) -> tuple[WorldSnapshot, np.ndarray]:
    """A 3-lane highway frame in the world frame: the EV at the origin heading north in
    the middle lane (x = 0), n_vehicles - 1 others over the lanes x = -3.5, 0, 3.5 from
    100 m behind to 200 m ahead (a third of them trucks, headings within 3 degrees), and
    n_edges occluder edges: squares of trees and walls 8-20 m beside the road."""
    rng = np.random.default_rng(19)
    others = []
    for i in range(n_vehicles - 1):
        lane = i % 3
        truck = i % 3 == 1
        y = -100.0 + 300.0 * (i + rng.uniform(0.1, 0.9)) / (n_vehicles - 1)
        if lane == 1 and abs(y) < 15.0:
            y += 30.0
        length, width = (12.0, 2.5) if truck else (4.5, 1.8)
        others.append(
            VehicleTruth(
                f"v{i}",
                1000.0 + y,
                25.0,
                0.0,
                length,
                lane,
                "e",
                road_lane=lane,
                x_m=3.5 * (lane - 1) + rng.uniform(-0.3, 0.3),
                y_m=y,
                angle_deg=rng.uniform(-3.0, 3.0),
                width_m=width,
            )
        )
    ego = VehicleTruth(
        "ego",
        1000.0,
        25.0,
        0.0,
        5.0,
        1,
        "e",
        road_lane=1,
        x_m=0.0,
        y_m=0.0,
        angle_deg=0.0,
        width_m=1.8,
    )
    squares = []
    for k in range(n_edges // 4):
        side = -1.0 if k % 2 else 1.0
        x0, y0 = side * rng.uniform(8.0, 20.0), rng.uniform(-50.0, 200.0)
        size = rng.uniform(3.0, 12.0)
        corners = [(x0, y0), (x0 + side * size, y0), (x0 + side * size, y0 + size), (x0, y0 + size)]
        squares += [(*corners[j], *corners[(j + 1) % 4]) for j in range(4)]
    return WorldSnapshot(0.0, ego, tuple(others)), np.array(squares[:n_edges])


def time_line_of_sight(frames: int = 2000) -> dict:
    """Median and max ms of one frame's line of sight (snapshot -> outlines -> shares, as
    the sensor pays it) and of the kernel alone (visible_shares from outlines)."""
    world, occluders = line_of_sight_frame()
    vehicles = (world.ego,) + world.others
    outlines = vehicle_outlines(
        *(
            np.array([getattr(v, a) for v in vehicles])
            for a in ("x_m", "y_m", "angle_deg", "length_m", "width_m")
        )
    )
    report = {
        "vehicles": len(vehicles),
        "occluder_edges": len(occluders),
        "hidden": int(np.sum(snapshot_sight(world, occluders).shares < 0.4)),
    }
    for key, run in (
        ("frame", lambda: snapshot_sight(world, occluders)),
        ("kernel", lambda: visible_shares((0.0, 0.0), outlines, occluders, 0)),
    ):
        run()
        ms = np.empty(frames)
        for i in range(frames):
            start = time.perf_counter()
            run()
            ms[i] = (time.perf_counter() - start) * 1e3
        report[f"{key}_p50_ms"] = round(float(np.median(ms)), 4)
        report[f"{key}_max_ms"] = round(float(ms.max()), 4)
    return report


_FIRST_DECISION = (
    "import time; t = time.perf_counter(); "
    f"from {__package__}.bench import exp1_belief; from raqmdp import RAQMDPPlanner; "
    "RAQMDPPlanner().decide(exp1_belief()); print(time.perf_counter() - t)"
)


def _first_decision_s(cache_dir: str) -> float:
    env = dict(os.environ, NUMBA_CACHE_DIR=cache_dir, NUMBA_NUM_THREADS="1")
    done = subprocess.run(
        [sys.executable, "-c", _FIRST_DECISION], env=env, capture_output=True, text=True, check=True
    )
    return float(done.stdout.strip().splitlines()[-1])


def compile_and_load_s() -> tuple[float, float]:
    """(cold compile + first decision, warm-cache load + first decision) in new processes."""
    with tempfile.TemporaryDirectory(prefix="raqmdp-numba-") as cache:
        cold = _first_decision_s(cache)
        warm = _first_decision_s(cache)
    return cold, warm


# Not cached: this module is imported as runners.checks.bench from a checkout and as
# raqmdp.runners.checks.bench when installed, and numba's cache of one is unreadable by
# the other (it names the module); these two loops compile in well under a second.
@numba.njit(cache=False)
def _dependent_chain(n, a, b):
    x = 1.0
    for _ in range(n):
        x = x * a + b  # each step waits for the last: follows the core's clock
    return x


@numba.njit(cache=False)
def _pointer_chase(nxt, steps):
    i = 0
    for _ in range(steps):
        i = nxt[i]  # each load waits for the last: follows the cache's latency
    return i


def _chase_cycle(nbytes: int = 1_500_000) -> np.ndarray:
    """One random cycle through an int64 array of `nbytes` (inside a 2 MB L2 cache)."""
    order = np.random.default_rng(0).permutation(nbytes // 8)
    nxt = np.empty_like(order)
    nxt[order] = np.roll(order, -1)
    return nxt


def machine_reference(repeats: int = 5) -> dict:
    """Median times of two fixed loops [ms]: how fast this shared machine is right now.

    chain_ms: 10M dependent multiply-adds (the clock). chase_ms: 5M dependent loads over
    a random cycle of 1.5 MB, the size of a search tree (cache latency). The machine's
    speed changes over minutes; decision times track chase_ms most closely (measured:
    54-79 ms went with 3.7-6.3 ms per exp2 decision).
    """
    nxt = _chase_cycle()
    _dependent_chain(10, 0.999, 1e-3)
    _pointer_chase(nxt, 10)
    out = {}
    for key, run in (
        ("chain_ms", lambda: _dependent_chain(10_000_000, 0.999, 1e-3)),
        ("chase_ms", lambda: _pointer_chase(nxt, 5_000_000)),
    ):
        times = []
        for _ in range(repeats):
            start = time.perf_counter()
            run()
            times.append((time.perf_counter() - start) * 1e3)
        out[key] = round(float(np.median(times)), 2)
    return out


def run_bench(decisions: int = 30, quick: bool = False) -> dict:
    config = PlannerConfig(queries=20_000, depth=15, alpha=0.01, epsilon=1.0)
    report: dict = {"queries": config.queries, "depth": config.depth, "decisions": decisions}
    report["reference_before"] = machine_reference()
    for name, belief in (("exp1", exp1_belief()), ("exp2", exp2_belief())):
        ms = time_decisions(belief, config, decisions)
        report[name] = {
            "samples": len(RAQMDPPlanner(config).decide(belief).samples),
            "p50_ms": round(float(np.median(ms)), 3),
            "max_ms": round(float(ms.max()), 3),
            "mean_ms": round(float(ms.mean()), 3),
        }
    for name, belief in (
        ("lanes", lanes_belief(20, 3)),
        ("lanes_phantom", lanes_belief(20, 3, phantoms=True)),
        ("lanes_following", following_belief()),
    ):
        ms = time_decisions(belief, config, decisions, actions=LANE_CHANGE_SEVEN)
        report[name] = {
            "samples": len(RAQMDPPlanner(config, LANE_CHANGE_SEVEN).decide(belief).samples),
            "actions": len(LANE_CHANGE_SEVEN),
            "vehicles": len(belief.objects) - sum(o.existence_prob < 1.0 for o in belief.objects),
            "lanes": 3,
            "p50_ms": round(float(np.median(ms)), 3),
            "max_ms": round(float(ms.max()), 3),
            "mean_ms": round(float(ms.mean()), 3),
        }
    report["line_of_sight"] = time_line_of_sight()
    report["reference_after"] = machine_reference()
    cold, warm = compile_and_load_s()
    report["jit_compile_cold_s"] = round(cold, 3)
    report["cache_load_warm_s"] = round(warm, 3)
    report["step_loop"] = step_loop.bench_report(quick)
    if not quick:
        report["by_queries"] = []
        for q in (5_000, 10_000, 20_000, 40_000):
            ms = time_decisions(exp2_belief(), PlannerConfig(queries=q), max(5, decisions // 3))
            report["by_queries"].append({"queries": q, "p50_ms": round(float(np.median(ms)), 3)})
        report["by_depth"] = []
        for depth in (5, 10, 15, 20):
            ms = time_decisions(exp2_belief(), PlannerConfig(depth=depth), max(5, decisions // 3))
            report["by_depth"].append({"depth": depth, "p50_ms": round(float(np.median(ms)), 3)})
        report["by_vehicles"] = []
        for n in (1, 2, 4, 8, 16):
            ms = time_decisions(traffic_belief(n), config, max(5, decisions // 3))
            report["by_vehicles"].append({"vehicles": n, "p50_ms": round(float(np.median(ms)), 3)})
    return report


def main_bench(json_output: bool = False, decisions: int = 30, quick: bool = False) -> int:
    os.environ.setdefault("NUMBA_NUM_THREADS", "1")
    report = run_bench(decisions, quick)
    if json_output:
        print(json.dumps(report))
        return 0
    print(
        f"RA-QMDP decision timing: {report['queries']} queries, depth {report['depth']}, "
        f"{decisions} decisions after warm-up, one thread"
    )
    for name in ("exp1", "exp2"):
        r = report[name]
        print(
            f"  {name} belief ({r['samples']} samples): median {r['p50_ms']:.2f} ms, "
            f"max {r['max_ms']:.2f} ms"
        )
    for name in ("lanes", "lanes_phantom", "lanes_following"):
        r = report[name]
        print(
            f"  {name} belief ({r['vehicles']} vehicles in {r['lanes']} lanes, "
            f"{r['actions']} actions, {r['samples']} samples): median {r['p50_ms']:.2f} ms, "
            f"max {r['max_ms']:.2f} ms"
        )
    r = report["line_of_sight"]
    print(
        f"  line of sight, one frame ({r['vehicles']} vehicles, {r['occluder_edges']} "
        f"occluder edges, {r['hidden']} hidden): median {r['frame_p50_ms']:.3f} ms, max "
        f"{r['frame_max_ms']:.3f} ms (kernel alone: median {r['kernel_p50_ms']:.3f} ms)"
    )
    before, after = report["reference_before"], report["reference_after"]
    print(
        f"  machine reference, before / after the timed decisions: 10M dependent "
        f"multiply-adds {before['chain_ms']:.1f} / {after['chain_ms']:.1f} ms, 5M dependent "
        f"loads in 1.5 MB {before['chase_ms']:.1f} / {after['chase_ms']:.1f} ms"
    )
    print(f"  JIT compile + first decision, cold process: {report['jit_compile_cold_s']:.2f} s")
    print(f"  cache load + first decision, warm cache:    {report['cache_load_warm_s']:.2f} s")
    print("\n".join(step_loop.bench_lines(report["step_loop"])))
    if "by_queries" in report:
        print(
            "  queries -> median ms (exp2 belief): "
            + ", ".join(f"{r['queries']}: {r['p50_ms']:.2f}" for r in report["by_queries"])
        )
        print(
            "  depth -> median ms (exp2 belief, 20K queries): "
            + ", ".join(f"{r['depth']}: {r['p50_ms']:.2f}" for r in report["by_depth"])
        )
        print(
            "  vehicles -> median ms (20K queries): "
            + ", ".join(f"{r['vehicles']}: {r['p50_ms']:.2f}" for r in report["by_vehicles"])
        )
    return 0
