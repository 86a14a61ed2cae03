"""Sweeps: run every episode of a grid (or a list of configs) into a resumable table.

`run_sweep(grid, out)` expands the grid, skips the episodes whose key is already in the
table, runs the others in isolated processes (locally or on a Dask cluster) and appends
each finished row at once. Killed at any point and started again with the same output,
it runs exactly the missing episodes. `main_sweep(args)` is the `raqmdp sweep` command.
"""

from __future__ import annotations

import argparse
import logging
import os
import signal
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Sequence

from .drive import StopRequest, drive
from .executors import DaskExecutor, ExecutorError, LocalExecutor
from .grid_file import DEFAULT_TIMEOUT_S, MAX_TIMEOUT_S, Grid, GridError, check_timeout, load_grid
from .inputs import InputError, OneLineParser, number, values_joined
from .plan import checked_configs, identities_of, plan_of
from .scenarios import identify
from .table import EpisodeTable, TableError
from .warm import warm_kernels
from .worker import DEFAULT_MAX_EPISODES

log = logging.getLogger(__name__)

DEFAULT_EPISODE_FN = f"{__package__}.episodes:run_episode"  # runners or raqmdp.runners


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
    checked = checked_configs(
        configs, out_path, timeout_s, source, episode_fn, episodes_per_process, resume
    )
    identities = identities_of(checked, check_scenario, source)
    table = EpisodeTable.open(out_path)
    try:
        plan = plan_of(table, checked, identities, resume, out_path, source)
        if not plan.todo:
            return SweepSummary(plan.total, plan.skipped, 0, 0)
        # a user's episode function may not run the project's episodes: nothing to warm
        warm = plan.todo if episode_fn == DEFAULT_EPISODE_FN else []
        executor = _executor(scheduler, workers, len(plan.todo), warm, episodes_per_process)
        with StopRequest() as stop:
            label = progress and progress_label
            ran, failed = drive(
                executor, table, plan, identities, stop, episode_fn, timeout_s, label
            )
    finally:  # a sweep that wrote no row leaves no table or lock it created
        table.close(discard_if_new=True)
    summary = SweepSummary(plan.total, plan.skipped, ran, failed)
    if stop.signum:
        raise SweepInterrupted(summary, stop.signum, str(out_path))
    return summary


def _executor(
    scheduler: str | None,
    workers: int | None,
    todo: int,
    warm: list[tuple[str, dict]],
    episodes_per_process: int,
):
    """Where the episodes run: the Dask cluster at `scheduler`, else local processes (at
    most one per episode to run; with several, the kernels the `warm` episodes load
    compiled first, once: `runners.sweeps.warm`)."""
    if scheduler:
        return DaskExecutor(scheduler, episodes_per_process)
    n_workers = max(1, min(workers or os.cpu_count() or 1, todo))
    if n_workers > 1:
        warmed = warm_kernels([config for _, config in warm], n_workers)
        if warmed:
            log.info("compiled the kernels of %s before the workers start", ", ".join(warmed))
    return LocalExecutor(n_workers, episodes_per_process)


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


def main_sweep(args: argparse.Namespace | Sequence[str]) -> int:
    """`raqmdp sweep`: returns the exit status (0 done, 2 bad input, 128+signal if stopped).

    `args` is the parsed namespace of `add_sweep_arguments`, or the argument strings.
    Scenarios are checked with `runners.sweeps.scenarios.identify` before any episode runs.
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
            check_scenario=identify,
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
