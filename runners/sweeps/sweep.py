"""Sweeps: run every episode of a grid (or a list of configs) into a resumable table.

`run_sweep(grid, out)` expands the grid, skips the episodes whose key is already in the
table, runs the others in isolated processes (locally or on a Dask cluster) and appends
each finished row at once. Killed at any point and started again with the same output,
it runs exactly the missing episodes. `main_sweep(args)` is the `raqmdp sweep` command.
"""

from __future__ import annotations

import argparse
import importlib.util
import logging
import os
import signal
import sys
import threading
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Sequence

from .episodes import sumo_output_dir
from .executors import DaskExecutor, ExecutorError, LocalExecutor
from .grid_file import (
    CONFIG_COLUMNS,
    DEFAULT_TIMEOUT_S,
    MAX_EPISODES,
    MAX_TIMEOUT_S,
    Grid,
    GridError,
    check_timeout,
    load_grid,
    validate_config,
)
from .inputs import InputError, OneLineParser, check_output_dir, number, values_joined
from .plan import Plan, as_simulated, identities_of, plan_of
from .progress import Progress
from .scenarios import identify
from .sumo_args import sumo_rejects
from .table import PROVENANCE_COLUMNS, EpisodeTable, TableError
from .worker import DEFAULT_MAX_EPISODES

log = logging.getLogger(__name__)

DEFAULT_EPISODE_FN = f"{__package__}.episodes:run_episode"  # runners or raqmdp.runners
# Which finished rows count as done: any row ("any"), or only rows written by this
# revision of the code and libraries ("revision": `runners.sweeps.table.REVISION_COLUMNS`).
RESUME_MODES = ("any", "revision")
POLL_S = 0.2  # how long the driver waits for results before checking for a stop [s]


@dataclass(frozen=True)
class SweepSummary:
    """total: episodes asked for; skipped: already in the table; ran: rows written by this
    run; failed: of those, rows whose status is not "ok"."""

    total: int
    skipped: int
    ran: int
    failed: int


class SweepInterrupted(Exception):
    """Ctrl-C or SIGTERM stopped the sweep; every finished row is in the table."""

    def __init__(self, summary: SweepSummary, signum: int, out_path: str):
        self.summary = summary
        self.signum = signum
        missing = summary.total - summary.skipped - summary.ran
        super().__init__(
            f"interrupted by {signal.Signals(signum).name}: {summary.ran} rows written to "
            f"{out_path}; the table is resumable: run the same command again to run the "
            f"{missing} missing episodes"
        )


def build_row(
    config: dict,
    key: str,
    record: dict,
    driver: dict[str, str],
    identity: tuple[str, str] | None = None,
) -> dict:
    """The table row of one episode: config columns, key, scenario folder and hash, status,
    error, the episode's own columns, then provenance (the row's own values win, else the
    driver's). A config field that was not given and not reported stays empty.

    status: "ok" for an episode that returned a row (a collision is `crashed` = true in a
    finished episode), else the executor's failure status ("killed", "timeout", "error").
    """
    row: dict[str, Any] = {c: config.get(c) for c in CONFIG_COLUMNS}
    row["episode_key"] = key
    row["scenario_dir"], row["scenario_hash"] = identity or ("", "")
    row["status"] = record["status"]
    row["error"] = record.get("error", "")
    episode = record.get("row") or {}
    for name, value in episode.items():
        if name in ("episode_key", "status", "scenario_dir", "scenario_hash"):
            continue
        if name in config and value is not None and value != config[name]:
            # (None: the field does not apply, e.g. alpha for a risk-neutral baseline)
            log.warning(
                "episode %s reports %s=%r but was asked for %r", key, name, value, config[name]
            )
        row[name] = value
    if record["status"] == "ok" and episode.get("status") == "crashed":
        row["crashed"] = True  # an episode function of the old contract
    for name in PROVENANCE_COLUMNS:
        if name in ("host", "started_at", "wall_s"):
            row[name] = record.get(name, "")
        elif row.get(name) in (None, ""):
            row[name] = driver.get(name, "")
    return row


def _check_episode_fn(episode_fn: str) -> None:
    module = episode_fn.partition(":")[0]
    if ":" not in episode_fn or not module:
        raise ValueError(f"episode function {episode_fn!r}: expected 'package.module:function'")
    try:
        found = importlib.util.find_spec(module) is not None
    except (ImportError, ValueError):
        found = False
    if not found:
        raise ValueError(f"episode function {episode_fn!r}: module {module!r} not found")


def _check_files_and_options(checked: Sequence[dict], source: str) -> None:
    """Each distinct sumo_output_dir must be a folder that can be made, and each distinct
    sumo_args must be taken by SUMO (checked without simulating); `GridError` if not."""
    for folder in dict.fromkeys(c["sumo_output_dir"] for c in checked if "sumo_output_dir" in c):
        try:
            check_output_dir(folder, "sumo_output_dir")
        except InputError as exc:
            raise GridError(f"{source}: key {exc}") from None
    for text in dict.fromkeys(c["sumo_args"] for c in checked if "sumo_args" in c):
        why = sumo_rejects(text)
        if why:
            raise GridError(f"{source}: key 'sumo_args': {text!r}: {why}")


class _StopRequest:
    """Turns SIGINT/SIGTERM into a flag the driver loop checks (main thread only)."""

    def __init__(self) -> None:
        self.signum = 0
        self._previous: dict[int, Any] = {}

    def __enter__(self) -> "_StopRequest":
        if threading.current_thread() is threading.main_thread():
            for signum in (signal.SIGINT, signal.SIGTERM):
                self._previous[signum] = signal.signal(signum, self._handle)
        return self

    def _handle(self, signum: int, frame: Any) -> None:
        self.signum = signum

    def __exit__(self, *exc: object) -> None:
        for signum, handler in self._previous.items():
            signal.signal(signum, handler)


def run_configs(
    configs: Sequence[dict],
    out_path: str | Path,
    *,
    workers: int | None = None,
    scheduler: str | None = None,
    episode_fn: str = DEFAULT_EPISODE_FN,
    progress: bool = True,
    timeout_s: float = DEFAULT_TIMEOUT_S,
    source: str = "<configs>",
    check_scenario: Callable[[str], Any] | None = identify,
    episodes_per_process: int = DEFAULT_MAX_EPISODES,
    resume: str = "any",
    progress_label: str = "sweep",
) -> SweepSummary:
    """Run each config not yet finished in the table at `out_path`, one row each.

    configs: episode config dicts (keys of `runners.sweeps.grid_file.FIELDS`); checked before
        anything runs (`GridError`, naming `source`). Duplicates (same key) run once.
    workers: concurrent episode processes on this machine (default os.cpu_count()).
    scheduler: address of a Dask scheduler; if given, episodes run on that cluster.
    episode_fn: "module:function" taking a config dict and returning a row dict.
    timeout_s: per-episode wall-clock limit; past it the episode's row says "timeout".
    episodes_per_process: episodes a warm worker process runs before it is replaced
        (1: a fresh process per episode); a failed episode always replaces its worker.
    check_scenario: called once per distinct scenario before anything runs; a ValueError
        from it becomes a `GridError`. The default, `runners.sweeps.scenarios.identify`, also
        returns the scenario's content identity, which then stands for the scenario in
        the episode key; None: no check, the key uses the scenario string as given.
    resume: "any": a finished row of any revision counts as done (a sweep resumed after a
        kill); "revision": only a finished row whose git_sha, git_dirty and library
        versions equal this driver's, so a table from another revision is run again
        (its rows stay; the new last row of a key wins).
    progress: show episodes done / total, rate and ETA on stderr (redrawn on a terminal,
        a plain line every 30 s and every tenth otherwise), each line starting with
        `progress_label`.
    Raises `SweepInterrupted` on Ctrl-C/SIGTERM after writing every finished row.
    """
    checked = _checked_configs(
        configs, out_path, timeout_s, source, episode_fn, episodes_per_process, resume
    )
    identities = identities_of(checked, check_scenario, source)
    table = EpisodeTable.open(out_path)
    try:
        plan = plan_of(table, checked, identities, resume, out_path, source)
        if not plan.todo:
            return SweepSummary(plan.total, plan.skipped, 0, 0)
        if scheduler:
            executor = DaskExecutor(scheduler, episodes_per_process)
        else:
            n_workers = max(1, min(workers or os.cpu_count() or 1, len(plan.todo)))
            if n_workers > 1:
                warm_kernels()
            executor = LocalExecutor(n_workers, episodes_per_process)
        with _StopRequest() as stop:
            ran, failed = _drive(
                executor,
                table,
                plan,
                identities,
                stop,
                episode_fn,
                timeout_s,
                progress and progress_label,
            )
    finally:  # a sweep that wrote no row leaves no table or lock it created
        table.close(discard_if_new=True)
    summary = SweepSummary(plan.total, plan.skipped, ran, failed)
    if stop.signum:
        raise SweepInterrupted(summary, stop.signum, str(out_path))
    return summary


def warm_kernels() -> bool:
    """On a cold kernel cache, compile the planner's kernels once in this process before
    the workers start (each worker would otherwise compile them itself, all at once);
    whether it compiled."""
    from raqmdp.tree import jit

    if not jit.is_cold():
        return False
    from raqmdp import Belief, EgoState, PlannerConfig, RAQMDPPlanner

    RAQMDPPlanner(PlannerConfig(queries=50)).decide(Belief(EgoState(0.0, 20.0, 0.0), ()))
    return True


def _checked_configs(
    configs: Sequence[dict],
    out_path: str | Path,
    timeout_s: float,
    source: str,
    episode_fn: str,
    episodes_per_process: int,
    resume: str,
) -> list[dict]:
    """The configs checked and canonical (`GridError` for anything that cannot run)."""
    if resume not in RESUME_MODES:
        raise GridError(f"resume {resume!r}: allowed: {', '.join(RESUME_MODES)}")
    check_timeout(timeout_s, f"{source}: timeout_s")
    if (
        isinstance(episodes_per_process, bool)
        or not isinstance(episodes_per_process, int)
        or episodes_per_process < 1
    ):
        raise GridError(
            f"episodes per process: bad value {episodes_per_process!r}; allowed: an integer >= 1"
        )
    if len(configs) > MAX_EPISODES:
        raise GridError(f"{source}: {len(configs)} episodes; allowed: at most {MAX_EPISODES}")
    checked = [validate_config(c, f"{source}[{i}]") for i, c in enumerate(configs)]
    beside = str(sumo_output_dir(out_path))  # SUMO outputs go beside the table by default
    checked = [
        {**c, "sumo_output_dir": beside}
        if c.get("sumo_outputs") and "sumo_output_dir" not in c
        else c
        for c in checked
    ]
    _check_episode_fn(episode_fn)
    _check_files_and_options(checked, source)
    return checked


def _drive(
    executor,
    table: EpisodeTable,
    plan: Plan,
    identities: dict[str, tuple[str, str] | None],
    stop: "_StopRequest",
    episode_fn: str,
    timeout_s: float,
    progress: str | bool,
) -> tuple[int, int]:
    """Run the plan's episodes and append each row as it comes; (ran, failed).
    progress: the progress line's label, or False for none."""
    ran = failed = 0
    bar = Progress(
        len(plan.todo),
        plan.skipped,
        enabled=bool(progress),
        label=progress if isinstance(progress, str) else "sweep",
    )
    held: list[dict] = []  # failure rows waiting for an "ok" row to fix the header

    def write(row: dict) -> None:
        if table.columns is None and row["status"] != "ok":
            held.append(row)
            return
        table.append(row)
        while held:
            table.append(held.pop(0))

    finished = False
    try:
        for key, config in plan.todo:
            executor.submit(key, config, episode_fn, timeout_s)
        while len(executor) and not stop.signum:
            for key, record in executor.poll(POLL_S):
                if record["status"] == "stopped":
                    continue
                config = plan.unique[key]
                key, identity, record = as_simulated(
                    key, config, identities.get(config["scenario"]), record, table.content_keys
                )
                row = build_row(config, key, record, plan.driver, identity)
                write(row)
                ran += 1
                # A vehicle collision is a finished episode (status "ok", crashed=True);
                # a failure is an episode that did not return.
                if record["status"] != "ok":
                    failed += 1
                    log.warning("episode %s %s: %s", key, row["status"], row["error"])
                    if record.get("stderr_tail"):
                        log.debug("episode %s stderr:\n%s", key, record["stderr_tail"])
                bar.update("ok" if record["status"] == "ok" else row["status"])
            bar.tick()
        finished = not stop.signum
    except KeyboardInterrupt:
        stop.signum = signal.SIGINT
    finally:
        if finished:
            executor.close()
        else:  # interrupted, or the driver failed: kill what still runs
            executor.stop()
        bar.close()
        for row in held:
            table.append(row)
    return ran, failed


def run_sweep(
    grid: Grid | str | Path,
    out_path: str | Path,
    workers: int | None = None,
    scheduler: str | None = None,
    episode_fn: str = DEFAULT_EPISODE_FN,
    progress: bool = True,
    timeout_s: float | None = None,
    check_scenario: Callable[[str], Any] | None = identify,
    episodes_per_process: int = DEFAULT_MAX_EPISODES,
) -> SweepSummary:
    """Run every episode of `grid` (a `Grid` or a grid file) not yet finished in `out_path`.

    timeout_s overrides the grid's `timeout_s`. See `run_configs` for the rest.
    """
    if not isinstance(grid, Grid):
        grid = load_grid(grid)
    return run_configs(
        grid.configs(),
        out_path,
        workers=workers,
        scheduler=scheduler,
        episode_fn=episode_fn,
        progress=progress,
        timeout_s=grid.timeout_s if timeout_s is None else timeout_s,
        source=grid.path,
        check_scenario=check_scenario,
        episodes_per_process=episodes_per_process,
    )


def add_sweep_arguments(parser: argparse.ArgumentParser) -> argparse.ArgumentParser:
    """The `raqmdp sweep` options, for the CLI's subparser."""
    parser.add_argument("grid", help="grid file (TOML), e.g. runners/grids/example.toml")
    parser.add_argument("--out", required=True, help="episode table (CSV); resumed if it exists")
    parser.add_argument(
        "--workers",
        type=number("int", "an integer >= 1"),
        default=None,
        help="concurrent episode processes (default: number of CPUs)",
    )
    parser.add_argument(
        "--scheduler",
        default=None,
        metavar="ADDRESS",
        help="Dask scheduler address, e.g. tcp://10.0.0.1:8786",
    )
    parser.add_argument(
        "--timeout",
        type=number("float", f"a number of seconds > 0 and <= {MAX_TIMEOUT_S:g}"),
        default=None,
        metavar="S",
        help="per-episode timeout in seconds (default: the grid's timeout_s, else 600)",
    )
    parser.add_argument(
        "--episode-fn",
        default=DEFAULT_EPISODE_FN,
        metavar="MODULE:FUNC",
        help=f"episode function (default {DEFAULT_EPISODE_FN})",
    )
    parser.add_argument(
        "--episodes-per-process",
        type=number("int", "an integer >= 1"),
        default=DEFAULT_MAX_EPISODES,
        metavar="N",
        help="episodes a warm worker process runs before it is "
        f"replaced (default {DEFAULT_MAX_EPISODES}; 1: a fresh process each)",
    )
    parser.add_argument("--no-progress", action="store_true", help="no progress display")
    return parser


def scenario_checker() -> Callable[[str], Any]:
    """The scenario check of the command line: validation and content identity."""
    from .scenarios import identify

    return identify


def main_sweep(args: argparse.Namespace | Sequence[str]) -> int:
    """`raqmdp sweep`: returns the exit status (0 done, 2 bad input, 128+signal if stopped).

    `args` is the parsed namespace of `add_sweep_arguments`, or the argument strings.
    Scenarios are checked with `scenario_checker()` before any episode runs.
    """
    if not isinstance(args, argparse.Namespace):
        parser = add_sweep_arguments(OneLineParser(prog="raqmdp sweep"))
        try:
            args = parser.parse_args(
                values_joined(list(args), {"--timeout", "--workers", "--episodes-per-process"})
            )
        except InputError as exc:
            print(f"raqmdp sweep: {exc}", file=sys.stderr)
            return 2
    workers = getattr(args, "workers", None)
    if workers is not None and workers < 1:
        print(f"raqmdp sweep: --workers must be >= 1, got {workers}", file=sys.stderr)
        return 2
    try:
        if getattr(args, "timeout", None) is not None:
            check_timeout(args.timeout, "--timeout")
        summary = run_sweep(
            args.grid,
            args.out,
            workers=workers,
            scheduler=getattr(args, "scheduler", None),
            episode_fn=getattr(args, "episode_fn", DEFAULT_EPISODE_FN),
            progress=not getattr(args, "no_progress", False),
            timeout_s=getattr(args, "timeout", None),
            check_scenario=scenario_checker(),
            episodes_per_process=getattr(args, "episodes_per_process", DEFAULT_MAX_EPISODES),
        )
    except (GridError, TableError, ExecutorError, ValueError) as exc:
        print(f"raqmdp sweep: {exc}", file=sys.stderr)
        return 2
    except SweepInterrupted as exc:
        print(f"raqmdp sweep: {exc}", file=sys.stderr)
        return 128 + exc.signum
    except KeyboardInterrupt:  # before the episodes started: nothing was written
        print("raqmdp sweep: interrupted; the table is resumable", file=sys.stderr)
        return 128 + signal.SIGINT
    print(
        f"raqmdp sweep: {summary.total} episodes, {summary.skipped} already in "
        f"{args.out}, {summary.ran} ran, {summary.failed} failed",
        file=sys.stderr,
    )
    return 0
