"""The kernels a sweep's episodes load, compiled once in the driver before its workers start.

The tree's action count is a compile-time constant of the search kernel
(`raqmdp.tree.tree_arrays`), so each action space is a specialisation of its own, and
line of sight has kernels of its own (`raqmdp.perception.occlusion`). On a cold cache
each worker compiled every one of them itself when its first episode of that kind
started, both workers at once: `raqmdp reproduce --quick` from a fresh clone spent about
12 s of each worker's time on lane-keep-yield, lane-change and lane-change-yield (six
compilations of three specialisations), and those episodes' rows counted the compile in
their wall_s.

`warm_kernels(configs, workers)` runs the first two decisions of one episode per kind
the configs hold (`warm_key`: the action space and whether the sensor looks with line of
sight; RA-QMDP with 50 queries, no SUMO outputs), so that every kernel of that kind is
compiled into (or loaded from) the cache the workers then load, each kind once: in this
process when one kind is missing, else in up to `workers` processes at once, each its own
kinds (numba's cache keeps each specialisation in a file of its own). A stamp file per
kind in the kernel cache folder (`raqmdp.tree.jit.cache_dir`, named after the kernels'
sources) says it is there, so a warm cache costs a file test per kind. A kind whose
warm-up fails is left to the workers, as before (their own episodes report what is
wrong).
"""

from __future__ import annotations

import json
import logging
import os
import subprocess
import sys
from pathlib import Path
from typing import Sequence

log = logging.getLogger(__name__)

WARM_QUERIES = 50
WARM_DECISIONS = 2  # the first decision compiles the search, the frames the perception
NOT_FOR_WARMING = ("sumo_outputs", "sumo_output_dir", "sumo_args")  # no files from a warm-up


def warm_key(episode) -> str:
    """The kind of kernels an episode (`EpisodeConfig`) loads: its action space's name
    and `-sight` when its sensor looks with line of sight."""
    from raqmdp.actions import ACTION_SPACES
    from raqmdp.cosim.episode_config import episode_actions
    from raqmdp.perception.sensor_params import SensorParams

    actions = episode_actions(episode)
    name = next(n for n, space in ACTION_SPACES.items() if space == actions)
    sight = SensorParams(**episode.scenario.sensor).line_of_sight
    return name + ("-sight" if sight else "")


def stamp_path(key: str, folder: Path | None = None) -> Path:
    """The stamp that says kind `key` is compiled in the kernel cache `folder` (default:
    this revision's)."""
    if folder is None:
        from raqmdp.tree.jit import cache_dir

        folder = cache_dir()
    return folder / f"warmed-{key}"


def missing_kinds(configs: Sequence[dict], folder: Path | None = None) -> list[tuple[str, dict]]:
    """(kind, the warm-up config of its first episode) of each kind of `configs` not
    stamped in `folder` yet, in the configs' order. A config the episode builder refuses
    is skipped (the sweep's own check reports it)."""
    from .episodes import prepare_episode

    seen: set[str] = set()
    tried: set[tuple[str, str]] = set()
    out = []
    for config in configs:
        # the kind is the scenario's (its sensor, its default action space) and `actions`'
        pair = (str(config.get("scenario", "")), str(config.get("actions", "")))
        if pair in tried:
            continue
        tried.add(pair)
        warm = {k: v for k, v in config.items() if k not in NOT_FOR_WARMING}
        warm.update(planner="ra-qmdp", queries=WARM_QUERIES)
        try:
            key = warm_key(prepare_episode(warm)[1])
        except (ValueError, KeyError, TypeError, StopIteration) as exc:
            log.debug("no warm-up for %r: %s", config, exc)
            continue
        if key not in seen:
            seen.add(key)
            if not stamp_path(key, folder).exists():
                out.append((key, warm))
    return out


def warm_kernels(
    configs: Sequence[dict], workers: int = 1, folder: Path | None = None
) -> list[str]:
    """Warm up each kind of `configs` not stamped in `folder` yet (see the module), in up
    to `workers` processes at once; the kinds stamped now. Nothing when the cache folder
    cannot be written (numba then compiles in every process anyway)."""
    if not _writable(stamp_path("x", folder).parent):
        return []
    todo = missing_kinds(configs, folder)
    groups = process_groups(todo, workers)
    if len(groups) <= 1:
        warm_here(todo, folder)
    else:
        if logging.getLogger("raqmdp").isEnabledFor(logging.WARNING):
            print(
                f"raqmdp: compiling (or loading from the cache) the kernels of "
                f"{', '.join(k for k, _ in todo)} once, {len(groups)} at a time, before the "
                "workers start",
                file=sys.stderr,
                flush=True,
            )
        _in_processes(groups, folder)
    return [key for key, _ in todo if stamp_path(key, folder).exists()]


def _writable(folder: Path) -> bool:
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError:
        return False
    return os.access(folder, os.W_OK)


def process_groups(todo: list[tuple[str, dict]], workers: int) -> list[list[tuple[str, dict]]]:
    """`todo` split over at most `workers` processes: the line-of-sight kinds together
    (their occlusion kernels are one compilation), the others spread one by one over the
    processes after them; no empty group."""
    n = max(1, min(workers, len(todo)))
    groups: list[list[tuple[str, dict]]] = [[] for _ in range(n)]
    sight = [t for t in todo if t[0].endswith("-sight")]
    groups[0] = sight
    rest = [t for t in todo if not t[0].endswith("-sight")]
    others = groups[1:] if sight and n > 1 else groups
    for i, t in enumerate(rest):
        others[i % len(others)].append(t)
    return [g for g in groups if g]


def warm_here(todo: Sequence[tuple[str, dict]], folder: Path | None = None) -> None:
    """Warm up each (kind, config) of `todo` in this process and stamp it; a failure is
    logged and left unstamped."""
    from .episodes import prepare_episode

    for key, config in todo:
        try:
            first_decisions(prepare_episode(config)[1])
        except Exception as exc:  # noqa: BLE001 - a warm-up never stops a sweep
            log.debug("the warm-up of %s failed: %s", key, exc)
            continue
        try:
            stamp_path(key, folder).touch()
        except OSError as exc:  # the workers compile it, as before
            log.debug("no stamp for %s: %s", key, exc)


_CHILD = (
    "import json, sys; sys.path[:0] = json.loads(sys.argv[1]); "
    "from {package}.warm import warm_here; from pathlib import Path; "
    "warm_here(json.loads(sys.argv[2]), Path(sys.argv[3]) if sys.argv[3] else None)"
)
CHILD_TIMEOUT_S = 900.0


def _in_processes(groups: list[list[tuple[str, dict]]], folder: Path | None) -> None:
    """`warm_here` of each group in a process of its own, all at once; waits for them
    (a process past CHILD_TIMEOUT_S is killed: its kinds stay unstamped)."""
    code = _CHILD.format(package=__package__)
    path = json.dumps([p or os.getcwd() for p in sys.path])
    env = dict(os.environ)
    env.setdefault("OPENBLAS_NUM_THREADS", "1")  # n processes share n cores
    procs = [
        subprocess.Popen(
            [sys.executable, "-c", code, path, json.dumps(group), str(folder or "")],
            stdout=subprocess.DEVNULL,
            stderr=subprocess.PIPE,
            env=env,
        )
        for group in groups
    ]
    for proc in procs:
        try:
            _, err = proc.communicate(timeout=CHILD_TIMEOUT_S)
        except subprocess.TimeoutExpired:
            proc.kill()
            _, err = proc.communicate()
        if proc.returncode:
            log.debug("a warm-up process exited with %s: %s", proc.returncode, err[-500:])


def first_decisions(episode, decisions: int = WARM_DECISIONS) -> int:
    """Run `episode` (an `EpisodeConfig` with a tree planner) to its first `decisions`
    decisions in this process, then close it; the decisions made."""
    from raqmdp.cosim.episode import make_planner
    from raqmdp.cosim.stepping import Episode

    planner = make_planner(episode)
    assert planner is not None  # missing_kinds asks for RA-QMDP
    made = 0
    with Episode(episode) as run:
        point = run.start()
        while point is not None and made < decisions:
            assert point.belief is not None  # a tree planner's points carry one
            point = run.act(planner.decide(point.belief))
            made += 1
    return made
