"""`raqmdp bench`: decision timing of the RA-QMDP planner (a benchmark, not a test).

Times `decisions` decisions (after warm-up) of 20K queries at depth 15 for the Experiment 1
belief (2 samples: object at R with weight 0.1, road clear) and the Experiment 2 belief
(3 sigma points of the merging vehicle's speed), on one thread; the JIT compile time in a
cold process (empty numba cache) and the load time with a warm cache (both in fresh
subprocesses); and how the time grows with queries and with the number of vehicles. A
fixed reference loop, timed before and after the decisions, shows how fast the shared
machine was meanwhile.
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
from raqmdp.world import IN_LANE, NEVER_IN_LANE


def exp1_belief(range_m: float = 60.0, speed_mps: float = 20.0) -> Belief:
    ego = EgoState(100.0, speed_mps, 0.0)
    phantom = ObjectEstimate("phantom", 100.0 + range_m + 5.0, 0.0, 5.0, IN_LANE, 0.1)
    return Belief(ego, (phantom,))


def exp2_belief(sigma_mps: float = 2.0) -> Belief:
    ego = EgoState(192.0, 20.0, 0.0)
    mv = ObjectEstimate("merger", 195.0, 20.0, 5.0, lane_from_m=300.0)
    return Belief(ego, (mv,), np.diag([0.0, sigma_mps ** 2]))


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


def time_decisions(belief: Belief, config: PlannerConfig, n: int, warmup: int = 3) -> np.ndarray:
    planner = RAQMDPPlanner(config)
    for _ in range(warmup):
        planner.decide(belief)
    out = np.empty(n)
    for i in range(n):
        start = time.perf_counter()
        planner.decide(belief)
        out[i] = (time.perf_counter() - start) * 1e3
    return out


_FIRST_DECISION = (
    "import time; t = time.perf_counter(); "
    "from runners.bench import exp1_belief; from raqmdp import RAQMDPPlanner; "
    "RAQMDPPlanner().decide(exp1_belief()); print(time.perf_counter() - t)"
)


def _first_decision_s(cache_dir: str) -> float:
    env = dict(os.environ, NUMBA_CACHE_DIR=cache_dir, NUMBA_NUM_THREADS="1")
    done = subprocess.run([sys.executable, "-c", _FIRST_DECISION], env=env,
                          capture_output=True, text=True, check=True)
    return float(done.stdout.strip().splitlines()[-1])


def compile_and_load_s() -> tuple[float, float]:
    """(cold compile + first decision, warm-cache load + first decision) in new processes."""
    with tempfile.TemporaryDirectory(prefix="raqmdp-numba-") as cache:
        cold = _first_decision_s(cache)
        warm = _first_decision_s(cache)
    return cold, warm


@numba.njit(cache=True)
def _dependent_chain(n, a, b):
    x = 1.0
    for _ in range(n):
        x = x * a + b  # each step waits for the last: a measure of the core's clock
    return x


def reference_ms(steps: int = 10_000_000, repeats: int = 5) -> float:
    """Median time of a fixed chain of dependent multiply-adds [ms].

    The machine is shared: its speed changes over minutes (by 2x here). Decision times
    divided by this figure compare across runs better than the times themselves.
    """
    _dependent_chain(10, 0.999, 1e-3)
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        _dependent_chain(steps, 0.999, 1e-3)
        times.append((time.perf_counter() - start) * 1e3)
    return float(np.median(times))


def run_bench(decisions: int = 30, quick: bool = False) -> dict:
    config = PlannerConfig(queries=20_000, depth=15, alpha=0.01, epsilon=1.0)
    report: dict = {"queries": config.queries, "depth": config.depth, "decisions": decisions}
    report["reference_ms"] = round(reference_ms(), 3)
    for name, belief in (("exp1", exp1_belief()), ("exp2", exp2_belief())):
        ms = time_decisions(belief, config, decisions)
        report[name] = {"samples": len(RAQMDPPlanner(config).decide(belief).samples),
                        "p50_ms": round(float(np.median(ms)), 3),
                        "max_ms": round(float(ms.max()), 3),
                        "mean_ms": round(float(ms.mean()), 3)}
    report["reference_ms_after"] = round(reference_ms(), 3)
    cold, warm = compile_and_load_s()
    report["jit_compile_cold_s"] = round(cold, 3)
    report["cache_load_warm_s"] = round(warm, 3)
    if not quick:
        report["by_queries"] = []
        for q in (5_000, 10_000, 20_000, 40_000):
            ms = time_decisions(exp2_belief(), PlannerConfig(queries=q), max(5, decisions // 3))
            report["by_queries"].append({"queries": q, "p50_ms": round(float(np.median(ms)), 3)})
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
    print(f"RA-QMDP decision timing: {report['queries']} queries, depth {report['depth']}, "
          f"{decisions} decisions after warm-up, one thread")
    for name in ("exp1", "exp2"):
        r = report[name]
        print(f"  {name} belief ({r['samples']} samples): median {r['p50_ms']:.2f} ms, "
              f"max {r['max_ms']:.2f} ms")
    print(f"  machine reference (10M dependent multiply-adds): {report['reference_ms']:.1f} ms "
          f"before, {report['reference_ms_after']:.1f} ms after the timed decisions")
    print(f"  JIT compile + first decision, cold process: {report['jit_compile_cold_s']:.2f} s")
    print(f"  cache load + first decision, warm cache:    {report['cache_load_warm_s']:.2f} s")
    if "by_queries" in report:
        print("  queries -> median ms (exp2 belief): " + ", ".join(
            f"{r['queries']}: {r['p50_ms']:.2f}" for r in report["by_queries"]))
        print("  vehicles -> median ms (20K queries): " + ", ".join(
            f"{r['vehicles']}: {r['p50_ms']:.2f}" for r in report["by_vehicles"]))
    return 0
