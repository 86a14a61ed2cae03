"""Which SUMO options `--sumo-args` (the `sumo_args` field) may carry, and SUMO's own check.

The testbed drives SUMO itself: it loads the scenario's files, sets the step, the seed,
the collision handling and the teleport policy, talks to SUMO in-process (libsumo) or
over its own TraCI port (--gui), and writes SUMO's outputs through `sumo_outputs` under
names of its own. An option that changes any of this is refused before SUMO starts, by
the option group SUMO files it under (`sumo --save-template`, SUMO 1.28):

- configuration, input, time, random number, TraCI server, GUI only, SSM device: all;
- output: all (a file option would be written by every episode of a sweep to one path,
  and could name the episode table; use `sumo_outputs` and `sumo_output_dir`);
- report: --help, --version, --print-options (SUMO exits) and the log files;
- processing: --threads, --collision.*, --intermodal-collision.*, --time-to-teleport*,
  --ignore-accidents, --lanechange.duration (the testbed's lane-change setting);
- mesoscopic: --mesosim (another traffic model under the ego);
- any other option that names a file (its name ends in file or files, or holds output).

An output or file option whose file name holds `{episode}` is the exception: the episode
replaces it by `<sumo_output_dir>/<episode_key>` (`runners.sweeps.sumo_outputs`), so each
episode writes its own file beside its named outputs (`--queue-output {episode}.queue.xml`).

What is left tunes SUMO's models (`--default.speeddev 0`, `--lateral-resolution 0.8`)
and is then checked by SUMO itself (`sumo ... --save-configuration`, no simulation), so
that an unknown option or a bad value is refused in one line of ours, before the episode.
"""

from __future__ import annotations

import os
import shlex
import subprocess
import tempfile
from functools import lru_cache
from pathlib import Path

ALLOWED = (
    "SUMO options that tune its models, e.g. '--default.speeddev 0' (not those "
    "that drive SUMO or place files: docs/sweeps.md)"
)
SHORT = {
    "c": "configuration-file",
    "C": "save-configuration",
    "n": "net-file",
    "r": "route-files",
    "a": "additional-files",
    "w": "weight-files",
    "x": "weight-attribute",
    "H": "human-readable-time",
    "b": "begin",
    "e": "end",
    "s": "route-steps",
    "v": "verbose",
    "?": "help",
    "V": "version",
    "X": "xml-validation",
    "W": "no-warnings",
    "l": "log",
    "t": "duration-log.statistics",
    "g": "gui-settings-file",
    "Q": "quit-on-end",
    "G": "game",
    "S": "start",
    "d": "delay",
    "B": "breakpoints",
    "m": "edgedata-files",
    "N": "alternative-net-file",
    "D": "demo",
    "T": "disable-textures",
}
GROUPS = {  # SUMO's option groups refused whole (names as in `sumo --save-template`)
    "configuration": (
        "configuration-file",
        "save-configuration",
        "save-configuration.relative",
        "save-template",
        "save-schema",
        "save-commented",
    ),
    "input": (
        "net-file",
        "route-files",
        "additional-files",
        "weight-files",
        "weight-attribute",
        "load-state",
        "load-state.offset",
        "load-state.remove-vehicles",
        "junction-taz",
    ),
    "time": ("begin", "end", "step-length"),
    "random number": ("random", "seed", "thread-rngs"),
    "TraCI server": ("remote-port", "num-clients"),
    "GUI only": (
        "gui-settings-file",
        "quit-on-end",
        "game",
        "game.mode",
        "start",
        "delay",
        "breakpoints",
        "edgedata-files",
        "alternative-net-file",
        "selection-file",
        "demo",
        "disable-textures",
        "registry-viewport",
        "window-size",
        "window-pos",
        "tracker-interval",
        "gui-testing",
        "gui-testing-debug",
        "gui-testing.setting-output",
    ),
    "report": (
        "help",
        "version",
        "print-options",
        "log",
        "message-log",
        "error-log",
        "log.timestamps",
        "log.processid",
    ),
    "processing": ("threads", "ignore-accidents", "lanechange.duration"),
    "mesoscopic": ("mesosim",),
}
PREFIXES = {
    "collision.": "processing",
    "intermodal-collision.": "processing",
    "time-to-teleport": "processing",
    "device.ssm.": "SSM device",
    "save-state.": "output",
    "netstate-dump": "output",
    "output": "output",
    "precision": "output",
    "pedestrian.jupedsim.wkt": "output",
}
OUTPUT_NAMES = (
    "write-license",
    "write-metadata",
    "human-readable-time",
    "pedestrian.jupedsim.py",
    "output-prefix",
    "output-suffix",
)
BY_NAME = {name: group for group, names in GROUPS.items() for name in names}


def option_name(word: str) -> str | None:
    """The long name of an option word (`--seed=3` -> seed, `-c` -> configuration-file),
    None for a value (`12`, `-1`, `-inf`, `none`)."""
    if not word.startswith("-") or word in ("-", "--"):
        return None
    try:
        float(word)
        return None  # a negative number is a value
    except ValueError:
        pass
    name = word.lstrip("-").split("=", 1)[0]
    if not word.startswith("--") and len(name) == 1:
        return SHORT.get(name, name)
    return name


def refused_group(name: str) -> str | None:
    """The SUMO option group that makes option `name` the testbed's own, else None."""
    if name in BY_NAME:
        return BY_NAME[name]
    for prefix, group in PREFIXES.items():
        if name.startswith(prefix):
            return group
    if name in OUTPUT_NAMES or "output" in name:
        return "output"
    if name.endswith(("file", "files", "prefix")):
        return "file-naming"
    return None


PER_EPISODE = "{episode}"  # in an output's file name: <sumo_output_dir>/<episode_key>
PER_EPISODE_GROUPS = ("output", "file-naming")  # the groups a per-episode name makes safe


def refusal(text: str) -> str | None:
    """Why the SUMO options `text` are refused (one clause), or None if they may run."""
    words = shlex.split(text)
    for i, word in enumerate(words):
        name = option_name(word)
        group = refused_group(name) if name else None
        value = (
            word.split("=", 1)[1] if "=" in word else (words[i + 1] if i + 1 < len(words) else "")
        )
        if group in PER_EPISODE_GROUPS and PER_EPISODE in value:
            continue
        if group:
            return (
                f"{word.split('=', 1)[0]} is one of SUMO's {group} options, which the "
                "testbed sets itself"
            )
    return None


def _sumo_binary() -> str | None:
    """The eclipse-sumo wheel's `sumo` program (the co-simulation layer finds it)."""
    try:
        from raqmdp.cosim.sumo_command import SumoBackend

        path = Path(SumoBackend("traci").binary())
    except (ImportError, AttributeError, TypeError, ValueError):
        return None
    return str(path) if path.is_file() else None


@lru_cache(maxsize=64)
def sumo_rejects(text: str) -> str | None:
    """SUMO's own complaint about options `text` as one line, or None if it takes them.

    Runs `sumo <options> --save-configuration <tmp>`: SUMO parses and checks every option
    and value, writes the configuration and exits without simulating (about 0.1 s).
    """
    binary = _sumo_binary()
    if binary is None:  # no SUMO binary: the episode's SUMO checks them
        return None
    with tempfile.TemporaryDirectory() as tmp:
        try:
            done = subprocess.run(
                [
                    binary,
                    *shlex.split(text),
                    "--save-configuration",
                    os.path.join(tmp, "check.sumocfg"),
                ],
                cwd=tmp,
                capture_output=True,
                text=True,
                timeout=60,
            )
        except (OSError, subprocess.SubprocessError) as exc:
            return f"SUMO could not check them ({exc})"
    if done.returncode == 0:
        return None
    said = " ".join(
        line.strip()
        for line in (done.stderr or done.stdout).splitlines()
        if line.strip() and "Quitting" not in line and "Could not parse commandline" not in line
    )
    return f"SUMO refuses them: {said[:300] or f'exit status {done.returncode}'}"
