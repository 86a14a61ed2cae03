"""Which episodes of a sweep run, and under which key.

`identities_of` identifies each distinct scenario once, before anything runs; `plan_of`
keys the configs (by scenario content where the table does) and leaves out the keys the
table has finished; `as_simulated` re-keys a result by the scenario content its episode
actually ran (the worker hashes the scenario when the episode starts and ends).
"""

from __future__ import annotations

import logging
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Sequence

from .grid_file import GridError, episode_key
from .scenarios import ScenarioIdentity
from .table import EpisodeTable, provenance, revision_of

log = logging.getLogger(__name__)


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
