"""Running a plan: the driver loop that submits the episodes, turns each result into a
table row (`build_row`) and appends it at once, and stops cleanly on Ctrl-C/SIGTERM
(`StopRequest`). `runners.sweeps.sweep.run_configs` calls `drive` once per sweep.
"""

from __future__ import annotations

import logging
import signal
import threading
from typing import Any

from .grid_file import CONFIG_COLUMNS
from .plan import Plan, as_simulated
from .progress import Progress
from .table import PROVENANCE_COLUMNS, EpisodeTable

log = logging.getLogger(__name__)

POLL_S = 0.2  # how long the driver waits for results before checking for a stop [s]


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


class StopRequest:
    """Turns SIGINT/SIGTERM into a flag the driver loop checks (main thread only)."""

    def __init__(self) -> None:
        self.signum = 0
        self._previous: dict[int, Any] = {}

    def __enter__(self) -> "StopRequest":
        if threading.current_thread() is threading.main_thread():
            for signum in (signal.SIGINT, signal.SIGTERM):
                self._previous[signum] = signal.signal(signum, self._handle)
        return self

    def _handle(self, signum: int, frame: Any) -> None:
        self.signum = signum

    def __exit__(self, *exc: object) -> None:
        for signum, handler in self._previous.items():
            signal.signal(signum, handler)


def drive(
    executor,
    table: EpisodeTable,
    plan: Plan,
    identities: dict[str, tuple[str, str] | None],
    stop: StopRequest,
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
