"""A scenario's identity for the episode table: its resolved folder and a hash of its files.

`identify(name_or_path)` loads and validates the scenario (`load_scenario`), refuses what
the episode loop cannot run, and hashes the content of every file SUMO reads (the
.sumocfg, net, route and additional files, or the plain sources netconvert builds the net
from) and the scenario.toml. Four spellings of one folder (relative, absolute, trailing
slash, ./x) give one identity; an edited file gives a new one, so its episodes run again.

Refused, with a `ScenarioError` naming the file and the field:
- a file referenced from outside the scenario folder (`../../etc/x.rou.xml`, an absolute
  path), unless the environment variable RAQMDP_ALLOW_OUTSIDE_FILES=1 allows it;
- a folder path holding a character that SUMO's file lists and XML cannot carry;
- an ego that departs later than the episode loop waits for it.
"""

from __future__ import annotations

import hashlib
import math
import os
import tomllib
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

from raqmdp.cosim.file_stamps import StampedCache, stamps
from raqmdp.cosim.scenario import SCENARIO_FILE, Scenario, ScenarioError, load_scenario

ALLOW_OUTSIDE_ENV = "RAQMDP_ALLOW_OUTSIDE_FILES"
EGO_WAIT_S = 400 * 0.05  # the episode loop steps at most 400 times of 0.05 s for the ego [s]
UNSAFE_CHARACTERS = ",&\"<>';"  # file-list separators and XML markup
PLAIN_SOURCES = (".nod.xml", ".edg.xml", ".con.xml", ".rou.xml", ".add.xml")  # .add.xml: occluders


@dataclass(frozen=True)
class ScenarioIdentity:
    """folder: the resolved scenario folder; hash: 16 hex digits of sha256 over its files."""

    folder: str
    hash: str


def _listed(cfg: Path, option: str) -> list[tuple[str, Path]]:
    """(value as written, resolved path) of each file in a .sumocfg file-list option."""
    try:
        root = ET.parse(cfg).getroot()
    except ET.ParseError:
        return []  # load_scenario has already refused a malformed .sumocfg
    element = root.find(f".//{option}")
    raw = "" if element is None else element.get("value") or ""
    return [
        (item.strip(), (cfg.parent / item.strip()).resolve())
        for item in raw.split(",")
        if item.strip()
    ]


def scenario_files(scenario: Scenario) -> list[Path]:
    """Every file the episode reads for `scenario`, scenario.toml first; `ScenarioError`
    for a file outside the folder (unless RAQMDP_ALLOW_OUTSIDE_FILES=1)."""
    folder = scenario.folder
    files = [folder / SCENARIO_FILE]
    outside_ok = os.environ.get(ALLOW_OUTSIDE_ENV) == "1"
    cfg = scenario.sumocfg.resolve()
    with open(folder / SCENARIO_FILE, "rb") as handle:
        named = "sumocfg" in tomllib.load(handle).get("scenario", {})
    if not named:  # the net is built from plain sources; the .sumocfg is the testbed's
        for suffix in PLAIN_SOURCES:
            files += sorted(folder.glob(f"*{suffix}"))
        return files
    referenced = [("scenario.sumocfg", cfg.name, cfg, folder / SCENARIO_FILE)]
    for option in ("net-file", "route-files", "additional-files"):
        referenced += [(f"input.{option}", raw, path, cfg) for raw, path in _listed(cfg, option)]
    for field, raw, path, where in referenced:
        if not path.is_relative_to(folder) and not outside_ok:
            raise ScenarioError(
                where,
                field,
                f"{raw!r} is outside the scenario folder {folder}: keep the "
                f"scenario's files in its folder (or set "
                f"{ALLOW_OUTSIDE_ENV}=1)",
            )
        files.append(path)
    return files


def _check_folder_name(folder: Path) -> None:
    bad = sorted({c for c in str(folder) if c in UNSAFE_CHARACTERS})
    if bad:
        raise ScenarioError(
            folder,
            "folder name",
            f"the path holds {' '.join(repr(c) for c in bad)}, which SUMO's "
            "file lists and configuration XML cannot carry: rename the "
            "folder (letters, digits, '-', '_', '.', spaces)",
        )


def _check_ego_depart(scenario: Scenario) -> None:
    for path in scenario.routes:
        try:
            root = ET.parse(path).getroot()
        except ET.ParseError:
            continue
        for element in root:
            if element.tag in ("vehicle", "trip") and element.get("id") == scenario.ego_id:
                raw = element.get("depart", "0")
                try:
                    depart = float(raw)
                except ValueError:
                    raise ScenarioError(
                        path,
                        f"vehicle {scenario.ego_id!r} depart",
                        f"{raw!r}: the ego needs a depart time in seconds in [0, {EGO_WAIT_S:g}]",
                    ) from None
                if not math.isfinite(depart) or depart > EGO_WAIT_S:
                    raise ScenarioError(
                        path,
                        f"vehicle {scenario.ego_id!r} depart",
                        f"{raw} s is later than the {EGO_WAIT_S:g} s an "
                        f"episode waits for the ego: depart in "
                        f"[0, {EGO_WAIT_S:g}]",
                    )
                return


# (folder, outside files allowed) -> identity, while the hashed files and the folder keep
# their stamps (raqmdp.cosim.file_stamps): a sweep's worker asks twice an episode
_IDENTITIES = StampedCache()


def identify(name_or_path: str | Path) -> ScenarioIdentity:
    """Validate the scenario and return its identity; `ScenarioError` (a ValueError)
    naming the file and field if it cannot run."""
    scenario = load_scenario(name_or_path)
    key = (scenario.folder, os.environ.get(ALLOW_OUTSIDE_ENV))
    cached = _IDENTITIES.get(key)
    if cached is not None:
        return cached
    _check_folder_name(scenario.folder)
    _check_ego_depart(scenario)
    files = scenario_files(scenario)
    before = stamps([scenario.folder, *files])
    digest = hashlib.sha256()
    for path in files:
        name = os.path.relpath(path, scenario.folder)
        try:
            data = path.read_bytes()
        except OSError as exc:
            raise ScenarioError(path, "file", f"cannot read: {exc.strerror or exc}") from None
        digest.update(f"{name}\0{len(data)}\0".encode() + data)
    identity = ScenarioIdentity(str(scenario.folder), digest.hexdigest()[:16])
    _IDENTITIES.put(key, [scenario.folder, *files], before, identity)
    return identity
