"""Compare whole episodes' wall time with another git revision, on this machine, now; and
time the road frame's lookups (issue 18: the frame's cost per step).

    python -m runners.checks.episode_compare REV [--rounds 3]
    python -m runners.checks.episode_compare --frame   # the road frame alone

Episodes: per scenario of EPISODES (RA-QMDP, seed 1), a fresh process per side, round and
scenario that runs the episode once untimed (kernels compiled or loaded, the net read) and
then 5 times timed (dense-highway once), alternating REV (a temporary worktree, its own
numba cache) and the working tree; printed per scenario: the median over rounds of each
side's median and the ratio. The frame: `RouteFrame.position_m` and `road_lane` for every lane of a
net, the median microseconds per vehicle, and per step for a snapshot of 30 vehicles.
A benchmark, not a test.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from .bench_compare import REPO, CompareError, _git

EPISODES = ("stationary-object", "highway-ramp", "stationary-object-lanes", "dense-highway")
_RUN = """
import json, statistics, sys, time
from ..sweeps.episodes import run_episode
repeats = int(sys.argv[1])
for name in sys.argv[2:]:  # compile and load every kernel and net first
    run_episode({"scenario": name, "planner": "ra-qmdp", "seed": 1})
out = {}
for name in sys.argv[2:]:
    walls = []
    for _ in range(repeats):
        start = time.perf_counter()
        row = run_episode({"scenario": name, "planner": "ra-qmdp", "seed": 1})
        walls.append(time.perf_counter() - start)
    out[name] = {"wall_s": statistics.median(walls), "status": row["status"],
                 "search_s": row["decisions"] * row["decision_ms_median"] / 1000.0}
print(json.dumps(out))
"""
REPEATS = {"dense-highway": 1}  # episodes per round in one process (median); others 5


def episodes_once(tree: Path, cache: Path) -> dict:
    env = dict(os.environ, NUMBA_CACHE_DIR=str(cache), NUMBA_NUM_THREADS="1", PYTHONPATH=str(tree))
    out = {}
    for name in EPISODES:
        done = subprocess.run(
            [sys.executable, "-c", _RUN, str(REPEATS.get(name, 5)), name],
            cwd=tree,
            env=env,
            capture_output=True,
            text=True,
        )
        if done.returncode != 0:
            raise CompareError(f"episodes in {tree} failed: {done.stderr.strip()[-400:]}")
        out.update(json.loads(done.stdout.strip().splitlines()[-1]))
    return out


def compare(rev: str, rounds: int) -> dict:
    sha = _git("rev-parse", "--verify", f"{rev}^{{commit}}")
    walls = {"old": {e: [] for e in EPISODES}, "new": {e: [] for e in EPISODES}}
    with tempfile.TemporaryDirectory(prefix="raqmdp-episodes-") as tmp:
        old_tree = Path(tmp) / "old"
        _git("worktree", "add", "--detach", str(old_tree), sha)
        try:
            sides = {
                "old": (old_tree, Path(tmp) / "cache-old"),
                "new": (REPO, Path(tmp) / "cache-new"),
            }
            for _ in range(rounds):
                for side, (tree, cache) in sides.items():
                    for name, r in episodes_once(tree, cache).items():
                        walls[side][name].append(r["wall_s"])
        finally:
            _git("worktree", "remove", "--force", str(old_tree))
    out = {"rev": rev, "sha": sha, "rounds": rounds}
    for name in EPISODES:
        old, new = statistics.median(walls["old"][name]), statistics.median(walls["new"][name])
        out[name] = {"old_wall_s": old, "new_wall_s": new, "ratio": new / old}
    return out


def frame_cost(scenario: str = "curved-ramp", repeats: int = 20) -> dict:
    """Median cost of the road frame's lookups over every lane of the scenario's net."""
    from raqmdp.cosim.scenario import load_scenario

    frame = load_scenario(scenario).frame()
    probes = []
    for lane_id, lane in frame.net.lanes.items():
        for k in range(5):
            pos = lane.length_m * (k + 0.5) / 5
            probes.append((lane_id, pos, *lane.point_at(pos)))
    for lane_id, pos, x, y in probes:  # off-route lanes' frames are built once, lazily
        frame.position_m(lane_id, pos, x, y)
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        for lane_id, pos, x, y in probes:
            frame.position_m(lane_id, pos, x, y)
            frame.road_lane(lane_id)
            frame.join_s_m(lane_id)
        times.append((time.perf_counter() - start) / len(probes))
    per_vehicle_us = statistics.median(times) * 1e6
    return {
        "scenario": scenario,
        "lanes": len(frame.net.lanes),
        "lookups": len(probes),
        "per_vehicle_us": round(per_vehicle_us, 2),
        "per_step_30_vehicles_ms": round(30 * per_vehicle_us / 1000.0, 4),
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m runners.checks.episode_compare", description=__doc__.split("\n\n")[0]
    )
    parser.add_argument("rev", nargs="?", help="git revision to compare the working tree with")
    parser.add_argument("--rounds", type=int, default=3, help="runs per side (3)")
    parser.add_argument("--frame", action="store_true", help="time the road frame only")
    args = parser.parse_args(argv)
    if args.frame:
        for scenario in ("highway-ramp", "curved-ramp", "dense-highway"):
            print(json.dumps(frame_cost(scenario)))
        return 0
    if not args.rev or args.rounds < 1:
        print("episode_compare: give REV (and --rounds >= 1), or --frame", file=sys.stderr)
        return 2
    try:
        result = compare(args.rev, args.rounds)
    except CompareError as exc:
        print(f"episode_compare: {exc}", file=sys.stderr)
        return 2
    print(
        f"episode wall time, working tree vs {args.rev} ({result['sha'][:10]}), "
        f"{args.rounds} alternating runs per side, medians:"
    )
    for name in EPISODES:
        r = result[name]
        print(f"  {name}: {r['old_wall_s']:.2f} s -> {r['new_wall_s']:.2f} s (x{r['ratio']:.3f})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
