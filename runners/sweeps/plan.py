"""Which episodes of a sweep run, and under which key.

`checked_configs` checks every config (and the sweep's options) before anything runs;
`identities_of` identifies each distinct scenario once, before anything runs; `plan_of`
keys the configs (by scenario content where the table does) and leaves out the keys the
table has finished; `as_simulated` re-keys a result by the scenario content its episode
actually ran (the worker hashes the scenario when the episode starts and ends).
"""

from __future__ import annotations

import importlib.util
import logging
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Sequence

from .episodes import sumo_output_dir
from .grid_file import MAX_EPISODES, GridError, check_timeout, episode_key, validate_config
from .inputs import InputError, check_output_dir
from .scenarios import ScenarioIdentity
from .sumo_args import sumo_rejects
from .table import EpisodeTable, provenance, revision_of

log = logging.getLogger(__name__)

# Which finished rows count as done: any row ("any"), or only rows written by this
# revision of the code and libraries ("revision": `runners.sweeps.table.REVISION_COLUMNS`).
RESUME_MODES = ("any", "revision")


def checked_configs(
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


def identities_of(
    checked: Sequence[dict], check_scenario: Callable[[str], Any] | None, source: str
) -> dict[str, tuple[str, str] | None]:
    """scenario -> (folder, content hash), or None where the check gives no identity."""
    identities: dict[str, tuple[str, str] | None] = {}
    if check_scenario is None:
        return identities
    for scenario in dict.fromkeys(c["scenario"] for c in checked):
        try:
            found = check_scenario(scenario)
        except ValueError as exc:
            raise GridError(f"{source}: key 'scenario': {exc}") from None
        identities[scenario] = (
            (found.folder, found.hash) if isinstance(found, ScenarioIdentity) else None
        )
    return identities


@dataclass
class Plan:
    """unique: key -> config; todo: the (key, config) pairs to run; driver: provenance."""

    unique: dict[str, dict]
    todo: list[tuple[str, dict]]
    total: int
    skipped: int
    driver: dict[str, str]


def plan_of(
    table: EpisodeTable,
    checked: Sequence[dict],
    identities: dict[str, tuple[str, str] | None],
    resume: str,
    out_path: str | Path,
    source: str,
) -> Plan:
    """Which episodes run: the distinct keys not yet done in the table."""
    if not table.content_keys:
        log.warning(
            "%s: written by an older version (no scenario_hash column): its "
            "episodes stay keyed by scenario name; start a new table to key "
            "them by scenario content",
            out_path,
        )
    unique: dict[str, dict] = {}
    for config in checked:
        identity = identities.get(config["scenario"])
        content = identity[1] if identity and table.content_keys else None
        unique.setdefault(episode_key(config, content), config)
    if len(unique) < len(checked):
        log.warning("%s: %d duplicate configs run once", source, len(checked) - len(unique))
    driver = provenance()
    done = table.keys
    if resume == "revision":
        here = revision_of(driver)
        done = {k for k in table.keys if table.revision.get(k) == here}
        older = len(set(unique) & (table.keys - done))
        if older:
            log.info("%s: %d finished episodes of another revision run again", out_path, older)
    todo = [(k, c) for k, c in unique.items() if k not in done]
    rerun = sum(1 for k, _ in todo if k in table.last and k not in table.keys)
    if rerun:
        log.warning("%s: %d episodes whose last row is a failure run again", out_path, rerun)
    return Plan(unique, todo, len(unique), len(unique) - len(todo), driver)


def as_simulated(
    key: str, config: dict, identity: tuple[str, str] | None, record: dict, content_keys: bool
) -> tuple[str, tuple[str, str] | None, dict]:
    """(key, identity, record) of what the episode simulated: the worker hashed the
    scenario when the episode started and when it ended. Files that changed while it
    ran make it a failure (run again on resume); files edited before it started key
    its row by the content it ran."""
    hashes = record.get("scenario_hashes")
    if identity is None or record["status"] != "ok" or not hashes:
        return key, identity, record
    before, after = hashes
    if before is None or before != after:
        error = (
            f"scenario {config['scenario']} changed during the episode (scenario_hash "
            f"{before} when it started, {after} when it ended): its row would describe "
            "neither; a resume runs it again"
        )
        return key, identity, {**record, "status": "error", "row": None, "error": error}
    if before == identity[1]:
        return key, identity, record
    log.warning(
        "scenario %s: episode %s ran content %s, not the %s the sweep identified "
        "(edited since, or another copy on host %s); its row is keyed by what it "
        "ran",
        config["scenario"],
        key,
        before,
        identity[1],
        record.get("host", ""),
    )
    new_key = episode_key(config, before) if content_keys else key
    return new_key, (identity[0], before), record
