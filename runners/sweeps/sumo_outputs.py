"""SUMO's own outputs of an episode (FCD, SSM, tripinfo, emission, lane changes), any
other SUMO output through a file name pattern, and the SSM's minimum TTC.

Files are named by the episode key, `<dir>/<episode_key>.<output>.xml`, so an episode can
be replayed or inspected with SUMO's own tools (e.g. the FCD with the row's sumo_seed).
Tripinfo includes the vehicles still driving when the episode ends (SUMO's
`--tripinfo-output.write-unfinished`: an episode ends before most vehicles arrive).
Any other output option goes in `sumo_args` with `{episode}` in its file name, which
becomes `<dir>/<episode_key>` (e.g. `--queue-output {episode}.queue.xml`); such files are
listed in the row's sumo_output_files like the named outputs (docs/sweeps.md).
The SSM device is put on the ego only and measures TTC; `min_ttc_s` is the smallest
`minTTC` value over the ego's conflicts (empty when SUMO logged none: the device only
logs conflicts below its TTC threshold, 3 s by default).
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from pathlib import Path

from .sumo_args import PER_EPISODE

EPISODE_FIELD = PER_EPISODE  # in a sumo_args word: <dir>/<episode_key>
OPTIONS = {
    "fcd": ["--fcd-output"],
    "tripinfo": ["--tripinfo-output.write-unfinished", "true", "--tripinfo-output"],
    "emission": ["--emission-output"],
    "lanechange": ["--lanechange-output"],
}


def expand_pattern(words: list[str], base: Path) -> tuple[list[str], dict[str, Path]]:
    """sumo_args words with EPISODE_FIELD replaced by `base`, and the files they name
    (keyed by the option before them, e.g. "queue-output")."""
    out, named = [], {}
    for i, word in enumerate(words):
        if EPISODE_FIELD in word:
            word = word.replace(EPISODE_FIELD, str(base))
            option = words[i - 1].lstrip("-") if i > 0 else f"arg{i}"
            named[option] = Path(word)
        out.append(word)
    return out, named


def output_paths(directory: str | Path, key: str, outputs: str) -> dict[str, Path]:
    d = Path(directory)
    return {name: d / f"{key}.{name}.xml" for name in outputs.split(",") if name}


def sumo_options(paths: dict[str, Path], ego_id: str) -> list[str]:
    args: list[str] = []
    for name, options in OPTIONS.items():
        if name in paths:
            args += options + [str(paths[name])]
    if "ssm" in paths:
        args += [
            "--device.ssm.explicit",
            ego_id,
            "--device.ssm.measures",
            "TTC",
            "--device.ssm.file",
            str(paths["ssm"]),
        ]
    return args


def min_ttc_s(ssm_path: str | Path, ego_id: str) -> float | None:
    """The smallest minTTC of the ego's conflicts in an SSM file, None if it has none."""
    best = math.inf
    for conflict in ET.parse(ssm_path).getroot().iter("conflict"):
        if conflict.get("ego") != ego_id:
            continue
        for m in conflict.iter("minTTC"):
            try:
                value = float(m.get("value", "nan"))
            except ValueError:
                continue
            if math.isfinite(value):
                best = min(best, value)
    return best if math.isfinite(best) else None
