"""Step-loop overhead: an episode's wall time against its search time, and where the rest goes.

    python -m runners.checks.step_loop [--rounds 2] [--compare /work/main] [--episodes N]

Runs a fixed set of episodes (EPISODES: dense-highway RA-QMDP and `sumo`, highway-ramp and
stationary-object RA-QMDP), each in a fresh process after one short unmeasured episode
(WARM: a sweep's worker runs up to 500 episodes, so imports, libsumo and the compiled
kernels load once; --cold measures a cold process), and prints per
episode the wall time, search_s = decisions x decision_ms_median / 1000 (the row's own
columns, as issue 22 measures it), their ratio and the step loop's phases
(EpisodeResult.phase_s: SUMO's start, simulation steps, snapshots, perception, belief
building, metrics, trace) with `other` = wall - search - phases (the config's checks, the
planner's warm-up, the decision calls beyond their median, Python's loop) and, of it,
`decide+` = the decide() calls' own total - search_s (what the median misses: planning
time the row's columns count as overhead), and `floor` = (decide() calls + SUMO's start
and steps) / search_s: the ratio if our own loop cost nothing. `--compare
TREE` runs the same episodes with another checkout's code (PYTHONPATH=TREE) interleaved
with this one, round by round (the machine is shared: only runs side by side compare);
a tree without phase_s shows wall and search only. Each tree first runs one unmeasured
episode (its numba cache is keyed by its sources). Medians over rounds. `--frames`
instead times, in this process, each frame by its index after a decision (the median
over the episodes, at least 3): the first frames after a search find the caches cold.
A benchmark, not a test.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
PHASES = ("start", "sumo_step", "snapshot", "perception", "belief", "metrics", "trace")
EPISODES = (  # (label, config): the grids' configs of experiments 1-3
    (
        "dense-highway ra-qmdp",
        dict(
            scenario="dense-highway",
            planner="ra-qmdp",
            actions="lane-change",
            traffic_density=20,
            seed=0,
            epsilon=1.0,
        ),
    ),
    (
        "dense-highway sumo",
        dict(
            scenario="dense-highway",
            planner="sumo",
            actions="lane-change",
            traffic_density=20,
            seed=0,
            epsilon=1.0,
        ),
    ),
    ("highway-ramp ra-qmdp", dict(scenario="highway-ramp", planner="ra-qmdp", seed=0)),
    (
        "stationary-object ra-qmdp",
        dict(
            scenario="stationary-object", planner="ra-qmdp", sensor_range_m=60, epsilon=1.0, seed=0
        ),
    ),
)

# Run in the child (any checkout's code: only APIs main has too), prints one JSON line.
_CHILD = r"""
import json, sys, time
config = json.loads(sys.argv[1])
from runners.sweeps.episodes import prepare_episode, row_of
from raqmdp.cosim.episode import run_episode
import raqmdp.planning.planner as planner_module
decide_s = [0.0]
original = planner_module.RAQMDPPlanner.decide
def timed(self, *a, **k):
    t = time.perf_counter()
    try:
        return original(self, *a, **k)
    finally:
        decide_s[0] += time.perf_counter() - t
planner_module.RAQMDPPlanner.decide = timed
warm = json.loads(sys.argv[2])
if warm:  # a sweep's worker is warm: imports, libsumo and the kernels loaded once
    g, e, p = prepare_episode(warm)
    run_episode(e)
decide_s[0] = 0.0
t0 = time.perf_counter()
given, episode, paths = prepare_episode(config)
result = run_episode(episode)
row = row_of(config, given, episode, result, paths, "")
wall = time.perf_counter() - t0
print(json.dumps({"wall_s": wall, "decisions": row.get("decisions"),
                  "decision_ms_median": row.get("decision_ms_median"),
                  "decide_s": decide_s[0],
                  "phase_s": getattr(result, "phase_s", {}) or {}}))
"""


WARM = {"scenario": "highway-ramp", "planner": "ra-qmdp", "seed": 1}  # the warm-up episode
TREE_WARM_UP = (
    dict(EPISODES[-1][1], seed=1),  # compiles the kernels a fresh tree lacks
    {
        "scenario": "stationary-object-lanes",
        "planner": "ra-qmdp",
        "actions": "lane-change",
        "seed": 1,
    },
)


def run_one(tree: Path, config: dict, warm: dict | None = WARM) -> dict:
    """One episode in a fresh process with `tree`'s code, after a short unmeasured
    episode in the same process (warm=None: a cold process); the measurement."""
    env = {**os.environ, "PYTHONPATH": str(tree), "PYTHONDONTWRITEBYTECODE": "1"}
    out = subprocess.run(
        [sys.executable, "-c", _CHILD, json.dumps(config), json.dumps(warm or {})],
        env=env,
        cwd=tree,
        capture_output=True,
        text=True,
        check=True,
    )
    m = json.loads(out.stdout.strip().splitlines()[-1])
    decisions = float(m["decisions"] or 0)
    median_ms = float(m["decision_ms_median"] or 0.0)
    m["search_s"] = decisions * median_ms / 1000.0
    return m


def _median(rows: list[dict], key: str) -> float:
    return statistics.median(r[key] for r in rows)


def summary(rows: list[dict]) -> dict:
    """Medians over rounds: wall, search, ratio, decide, every phase and `other`."""
    out = {k: _median(rows, k) for k in ("wall_s", "search_s", "decide_s")}
    out["ratio"] = statistics.median(
        r["wall_s"] / r["search_s"] if r["search_s"] else float("inf") for r in rows
    )
    if all(r["phase_s"] for r in rows):
        for p in PHASES:
            out[p] = statistics.median(r["phase_s"].get(p, 0.0) for r in rows)
        out["other"] = statistics.median(
            r["wall_s"] - r["search_s"] - sum(r["phase_s"].values()) for r in rows
        )
        out["decide+"] = statistics.median(r["decide_s"] - r["search_s"] for r in rows)
        out["floor"] = statistics.median(floor(r) for r in rows)
    return out


def floor(run: dict) -> float:
    """The ratio if the project's own step loop cost nothing: (the decide() calls' total
    + SUMO's start and steps) / search_s. What stays of the ratio whatever our snapshot,
    perception, metrics and loop cost (decisions beyond their median, SUMO)."""
    if not run["search_s"]:
        return float("inf")
    phases = run["phase_s"]
    sumo = phases.get("start", 0.0) + phases.get("sumo_step", 0.0)
    return (run["decide_s"] + sumo) / run["search_s"]


def _line(label: str, tree: str, s: dict) -> str:
    head = (
        f"{label:27s} {tree:8s} wall {s['wall_s']:7.2f} s  search {s['search_s']:7.2f} s"
        f"  ratio {s['ratio']:6.2f}"
    )
    if "other" not in s:
        return head
    return (
        head
        + f"  floor {s['floor']:5.2f}  | "
        + " ".join(f"{p} {s[p]:.3f}" for p in PHASES + ("other", "decide+"))
    )


# `raqmdp bench`'s step-loop rows: in the bench's own (warm) process, one episode each
BENCH_LABELS = ("highway-ramp ra-qmdp", "stationary-object ra-qmdp")
BENCH_FULL_LABELS = BENCH_LABELS + ("dense-highway ra-qmdp",)
OURS = ("snapshot", "perception", "belief", "metrics", "trace")  # the project's own phases


def in_process(config: dict) -> dict:
    """One episode in this process: wall, search (the row's own columns) and phases."""
    from raqmdp.cosim.episode import run_episode

    from ..sweeps.episodes import prepare_episode, row_of

    t0 = time.perf_counter()
    given, episode, paths = prepare_episode(config)
    result = run_episode(episode)
    row = row_of(config, given, episode, result, paths, "")
    wall = time.perf_counter() - t0
    search = float(row.get("decisions") or 0) * float(row.get("decision_ms_median") or 0) / 1e3
    return {"wall_s": wall, "search_s": search, "phase_s": dict(result.phase_s)}


def frame_times(config: dict, episodes: int = 3) -> dict[str, list[float]]:
    """Median times [us] by a frame's index after a decision (0: the frame that executes
    the decision, ..., DECISION_EVERY - 1), over `episodes` runs of `config` in this (warm)
    process: "frame", from one snapshot to the next (the step, the snapshot, perception
    and the rest of the frame's work; the decisions left out), and "snapshot", the
    snapshot's own call."""
    import raqmdp.cosim.session as session
    import raqmdp.planning.planner as planner
    from raqmdp.cosim.stepping import DECISION_EVERY

    mark: dict = {"since": 0, "at": None}
    times: dict[str, list[tuple[int, float]]] = {"frame": [], "snapshot": []}
    decide, snapshot = planner.RAQMDPPlanner.decide, session.SumoSession.snapshot

    def timed_decide(self, *args, **kwargs):
        out = decide(self, *args, **kwargs)
        mark.update(since=0, at=time.perf_counter())
        return out

    def timed_snapshot(self, *args, **kwargs):
        start = time.perf_counter()
        out = snapshot(self, *args, **kwargs)
        now = time.perf_counter()
        if mark["at"] is not None and mark["since"] < DECISION_EVERY:
            times["frame"].append((mark["since"], now - mark["at"]))
            times["snapshot"].append((mark["since"], now - start))
        mark.update(since=mark["since"] + 1, at=now)
        return out

    planner.RAQMDPPlanner.decide = timed_decide  # type: ignore[method-assign]
    session.SumoSession.snapshot = timed_snapshot  # type: ignore[method-assign]
    try:
        for _ in range(episodes):
            mark.update(since=0, at=None)
            in_process(config)
    finally:
        planner.RAQMDPPlanner.decide = decide  # type: ignore[method-assign]
        session.SumoSession.snapshot = snapshot  # type: ignore[method-assign]
    return {
        name: [
            1e6 * statistics.median([t for k, t in pairs if k == i] or [math.nan])
            for i in range(DECISION_EVERY)
        ]
        for name, pairs in times.items()
    }


def frames_lines(label: str, times: dict[str, list[float]]) -> list[str]:
    """A line per series of `frame_times`: each index's median, and the first half's
    excess over the steady frames (the second half's median): what the caches cost a
    decision."""
    lines = []
    for name, us in times.items():
        steady = statistics.median(us[len(us) // 2 :])
        excess = sum(max(t - steady, 0.0) for t in us[: len(us) // 2])
        lines.append(
            f"{label}: {name} by index after a decision [us] "
            + " ".join(f"{i}:{t:.0f}" for i, t in enumerate(us))
            + f"  | steady {steady:.0f} us, the first ones' excess {excess:.0f} us a decision"
        )
    return lines


def bench_report(quick: bool) -> dict:
    """Per episode of BENCH_LABELS (and dense-highway unless quick), after one warm-up
    episode: wall / search and, as shares of the search, SUMO (start and steps), the
    project's own phases (OURS) and the rest (the loop, setup, decisions beyond the median)."""
    in_process(WARM)
    report = {}
    for label, config in EPISODES:
        if label not in (BENCH_LABELS if quick else BENCH_FULL_LABELS):
            continue
        m = in_process(config)
        search, phases = m["search_s"] or float("nan"), m["phase_s"]
        sumo = phases.get("start", 0.0) + phases.get("sumo_step", 0.0)
        ours = sum(phases.get(p, 0.0) for p in OURS)
        report[label] = {
            "wall_s": round(m["wall_s"], 4),
            "search_s": round(m["search_s"], 4),
            "ratio": round(m["wall_s"] / search, 3),
            "sumo_x_search": round(sumo / search, 3),
            "ours_x_search": round(ours / search, 3),
            "rest_x_search": round((m["wall_s"] - m["search_s"] - sumo - ours) / search, 3),
        }
    return report


def bench_lines(report: dict) -> list[str]:
    """The bench's printed step-loop lines (target: ratio <= 1.3, issue 22)."""
    lines = ["  step loop, warm process, one episode each (wall / search, target 1.3; the rest"]
    lines.append("  as shares of the search: SUMO, our phases, the loop and setup):")
    for label, r in report.items():
        lines.append(
            f"    {label}: wall {r['wall_s']:.2f} s, search {r['search_s']:.2f} s, "
            f"ratio {r['ratio']:.2f} = 1 + SUMO {r['sumo_x_search']:.2f} + ours "
            f"{r['ours_x_search']:.2f} + rest {r['rest_x_search']:.2f}"
        )
    return lines


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=1)
    parser.add_argument("--compare", default="", help="another checkout, run interleaved")
    parser.add_argument(
        "--episodes", type=int, default=len(EPISODES), help="the first N of the fixed set"
    )
    parser.add_argument("--json", action="store_true", help="the medians as JSON")
    parser.add_argument("--this", default=str(REPO), help="the checkout measured as 'this'")
    parser.add_argument(
        "--cold", action="store_true", help="measure in a cold process (no warm-up episode before)"
    )
    parser.add_argument(
        "--frames",
        action="store_true",
        help="in this process: each frame's time by its index after a decision (caches)",
    )
    args = parser.parse_args(argv)
    if args.frames:
        in_process(WARM)
        for label, config in EPISODES[: args.episodes]:
            if config["planner"] == "ra-qmdp":
                print("\n".join(frames_lines(label, frame_times(config, max(args.rounds, 3)))))
        return 0
    trees = [("this", Path(args.this).resolve())] + (
        [("compare", Path(args.compare).resolve())] if args.compare else []
    )
    for _, tree in trees:  # each tree's numba cache (in the tree) warmed first, for both
        for config in TREE_WARM_UP:  # action spaces (lane-keep, lane-change)
            run_one(tree, config, None)
    runs: dict = {(label, name): [] for label, _ in EPISODES[: args.episodes] for name, _ in trees}
    for _ in range(args.rounds):
        for label, config in EPISODES[: args.episodes]:
            for name, tree in trees:
                runs[label, name].append(run_one(tree, config, None if args.cold else WARM))
                print(
                    _line(label, name, summary(runs[label, name][-1:])), file=sys.stderr, flush=True
                )  # each run as it ends (the medians follow on stdout)
    medians = {f"{label} | {name}": summary(rows) for (label, name), rows in runs.items()}
    if args.json:
        print(json.dumps(medians, indent=1))
        return 0
    print(f"medians of {args.rounds} round(s); [s]; ratio = wall / search")
    for (label, name), rows in runs.items():
        print(_line(label, name, summary(rows)))
    for name, _ in trees:
        wall = sum(_median(r, "wall_s") for (_, n), r in runs.items() if n == name)
        search = sum(_median(r, "search_s") for (_, n), r in runs.items() if n == name)
        print(
            f"total {name:8s} wall {wall:.2f} s  search {search:.2f} s  ratio "
            f"{wall / search if search else float('inf'):.2f}"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
