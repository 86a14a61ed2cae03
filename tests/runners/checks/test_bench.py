"""`raqmdp bench --json`: the report's shape (its figures are measurements, not tested)."""

import json
import math
import subprocess
import sys


def test_bench_json_has_the_contract_keys():
    done = subprocess.run(
        [sys.executable, "-m", "runners.cli", "bench", "--json", "--quick", "--decisions", "2"],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert done.returncode == 0, done.stderr
    report = json.loads(done.stdout.strip().splitlines()[-1])
    assert report["queries"] == 20_000 and report["depth"] == 15
    for name, samples in (("exp1", 2), ("exp2", 3), ("lanes", 1), ("lanes_phantom", 2)):
        assert report[name]["samples"] == samples
        assert 0 < report[name]["p50_ms"] <= report[name]["max_ms"]
    assert (report["lanes"]["actions"], report["lanes"]["vehicles"]) == (7, 20)
    sight = report["line_of_sight"]
    assert (sight["vehicles"], sight["occluder_edges"]) == (30, 20) and sight["hidden"] > 0
    assert 0 < sight["frame_p50_ms"] <= sight["frame_max_ms"]
    for key in ("jit_compile_cold_s", "cache_load_warm_s"):
        assert math.isfinite(report[key]) and report[key] > 0
    for key in ("reference_before", "reference_after"):
        assert report[key]["chain_ms"] > 0 and report[key]["chase_ms"] > 0
    loop = report["step_loop"]
    assert set(loop) == {"highway-ramp ra-qmdp", "stationary-object ra-qmdp"}  # quick
    for r in loop.values():
        assert 0 < r["search_s"] < r["wall_s"] and r["ratio"] > 1
        parts = 1 + r["sumo_x_search"] + r["ours_x_search"] + r["rest_x_search"]
        assert abs(parts - r["ratio"]) < 0.01  # the shares add up to the ratio
        assert r["sumo_x_search"] > 0 and r["ours_x_search"] > 0
