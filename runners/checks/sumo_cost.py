"""What SUMO's own step costs in an episode, and why: SUMO alone, with the episode's command.

    python -m runners.checks.sumo_cost [--scenario NAME] [--steps 2800] [--rounds 3]
        [--set actions=lane-change --set traffic_density=20 ...]

Builds the episode of the config (`prepare_episode`: its generated traffic, its seeds) and
runs its SUMO session (raqmdp.cosim.session, the episode's command line) for --steps
steps, nothing else in the loop: no snapshot, no ego command (SUMO drives the ego), then
the same with variants of the command. Prints the median ms per step of each (fresh processes,
alternated round by round; the machine is shared) and its ratio to the episode's command:

- `episode`: the command an episode starts SUMO with;
- `no continuous lane change`: without `--lanechange.duration` (the lane-change action
  spaces run SUMO with it, so that the ego and the traffic move over in the action's
  3 s): lane changes are instant, the dynamics differ (a cost comparison only);
- `no collision check`: with `--ignore-accidents`: SUMO detects no collision, which the
  episode needs (it ends on the ego's first one): a cost comparison only.

`--snapshot` times instead the episode's command with a snapshot after every step, read
each way the session can (SNAPSHOTS): `none` (SUMO alone), `subscriptions` (what an
episode reads: the ego's context subscription when the scenario's tracking range is
finite, else every vehicle subscribed), `all subscribed` (every vehicle subscribed, the
path of an unlimited range) and `getters` (the per-vehicle getters, the reference
`snapshot(getters=True)`); ms per step of the step and of the read apart.

With --lanechange.duration SUMO's collision check pairs every vehicle of a lane with
every other on it (MSLane::detectCollisions, "check each in myVehicles against all
others"), at four stages of every step; without it, each vehicle with its leader only.
On dense-highway's ~270 vehicles (~90 a lane) that is most of SUMO's step: the numbers
are in docs/design_notes.md. A benchmark, not a test.
"""

from __future__ import annotations

import argparse
import json
import math
import statistics
import subprocess
import sys
import time

VARIANTS = {
    "episode": (),
    "no continuous lane change": ("drop", "--lanechange.duration"),
    "no collision check": ("add", "--ignore-accidents", "true"),
}
SNAPSHOTS = ("none", "subscriptions", "all subscribed", "getters")  # --snapshot's reads
BASE_CONFIG = {"planner": "sumo", "seed": 0}
DEFAULT_CONFIG = {  # without --scenario: experiment 3's dense highway
    "scenario": "dense-highway",
    "actions": "lane-change",
    "traffic_density": 20,
}


def episode_session(config: dict, change: tuple = ()):
    """The SUMO session the config's episode starts (its traffic generated, its seed),
    its extra options changed by a VARIANTS change, not started; its truth_range_m is
    the episode's (Episode.start's rule)."""
    from raqmdp.cosim.session import SumoSession
    from raqmdp.cosim.stepping import TRUTH_RANGE_FACTOR, Episode

    from ..sweeps.episodes import prepare_episode

    _, episode_config, _ = prepare_episode(config)
    episode = Episode(episode_config)
    extra = variant(list(episode.sumo_args()), change)
    session = SumoSession(episode.scenario, seed=episode.sumo_seed, extra_args=tuple(extra))
    if math.isfinite(episode.sensor.tracking_range_m):
        session.truth_range_m = TRUTH_RANGE_FACTOR * episode.sensor.tracking_range_m
    return session


def variant(args: list[str], change: tuple) -> list[str]:
    """SUMO options with a VARIANTS change: ("drop", option) removes the option and its
    value, ("add", option, value) appends them."""
    if not change:
        return list(args)
    if change[0] == "drop":
        out, skip = [], False
        for arg in args:
            if skip:
                skip = False
            elif arg == change[1]:
                skip = True
            else:
                out.append(arg)
        return out
    return list(args) + list(change[1:])


def time_steps(config: dict, change: tuple, steps: int) -> dict:
    """SUMO alone (SumoSession.step, nothing else) for `steps` steps in this process:
    ms per step and the most vehicles at once."""
    with episode_session(config, change) as session:
        most = 0
        t0 = time.perf_counter()
        for _ in range(steps):
            session.step()
            most = max(most, session.vehicle_count())
        elapsed = time.perf_counter() - t0
    return {"ms_per_step": 1e3 * elapsed / steps, "max_vehicles": most}


def time_snapshots(config: dict, read: str, steps: int) -> dict:
    """The episode's command for `steps` steps with a snapshot read after each (`read`
    of SNAPSHOTS): ms per step of SUMO's step and of the read, the snapshots' largest size."""
    with episode_session(config) as session:
        if read == "all subscribed":
            session.truth_range_m = math.inf
        step_s = read_s = 0.0
        most = 0
        for _ in range(steps):
            t0 = time.perf_counter()
            session.step()
            t1 = time.perf_counter()
            if read != "none" and session.ego_present():
                world = session.snapshot(getters=read == "getters")
                most = max(most, 1 + len(world.others))
            read_s += time.perf_counter() - t1
            step_s += t1 - t0
    return {
        "ms_per_step": 1e3 * step_s / steps,
        "read_ms": 1e3 * read_s / steps,
        "max_vehicles": most,
    }


MODULE = __spec__.name if __spec__ is not None else __name__  # run with -m: not __main__


def _child(config: dict, name: str, steps: int, snapshot: bool = False) -> dict:
    job = json.dumps({"config": config, "variant": name, "snapshot": snapshot})
    out = subprocess.run(
        [sys.executable, "-m", MODULE, "--child", job, "--steps", str(steps)],
        capture_output=True,
        text=True,
        check=True,
    )
    return json.loads(out.stdout.strip().splitlines()[-1])


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m runners.checks.sumo_cost")
    parser.add_argument("--scenario", help="default: dense-highway as experiment 3 runs it")
    parser.add_argument("--steps", type=int, default=2800)
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument(
        "--set", action="append", default=[], metavar="KEY=VALUE", help="a config field"
    )
    parser.add_argument(
        "--snapshot", action="store_true", help="time the snapshot's reads (SNAPSHOTS) instead"
    )
    parser.add_argument("--child", help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.child:
        job = json.loads(args.child)
        if job.get("snapshot"):
            print(json.dumps(time_snapshots(job["config"], job["variant"], args.steps)))
        else:
            print(json.dumps(time_steps(job["config"], VARIANTS[job["variant"]], args.steps)))
        return 0
    config = dict(BASE_CONFIG, **(DEFAULT_CONFIG if args.scenario is None else {}))
    if args.scenario is not None:
        config["scenario"] = args.scenario
    for item in args.set:
        key, _, value = item.partition("=")
        config[key] = json.loads(value) if value[:1].isdigit() or value[:1] == "-" else value
    print("episode command:", " ".join(episode_session(config).command()[1:]))
    if args.snapshot:
        return _print_snapshots(config, args.steps, args.rounds)
    runs: dict[str, list[dict]] = {name: [] for name in VARIANTS}
    for _ in range(args.rounds):
        for name in VARIANTS:
            runs[name].append(_child(config, name, args.steps))
    base = statistics.median(r["ms_per_step"] for r in runs["episode"])
    for name, rows in runs.items():
        ms = statistics.median(r["ms_per_step"] for r in rows)
        print(
            f"  {name:28s} {ms:7.3f} ms a step  x{ms / base:5.2f}"
            f"  (up to {rows[0]['max_vehicles']} vehicles, {args.steps} steps,"
            f" median of {args.rounds})"
        )
    return 0


def _print_snapshots(config: dict, steps: int, rounds: int) -> int:
    runs: dict[str, list[dict]] = {name: [] for name in SNAPSHOTS}
    for _ in range(rounds):
        for name in SNAPSHOTS:
            runs[name].append(_child(config, name, steps, snapshot=True))
    for name, rows in runs.items():
        step = statistics.median(r["ms_per_step"] for r in rows)
        read = statistics.median(r["read_ms"] for r in rows)
        print(
            f"  {name:16s} step {step:7.4f} ms  read {read:7.4f} ms  (snapshots of up to "
            f"{rows[0]['max_vehicles']} vehicles, {steps} steps, median of {rounds})"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
