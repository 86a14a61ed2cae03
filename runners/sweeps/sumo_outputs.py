"""SUMO's own outputs of an episode (FCD, SSM, tripinfo), and the SSM's minimum TTC.

Files are named by the episode key, `<dir>/<episode_key>.<output>.xml`, so an episode can
be replayed or inspected with SUMO's own tools (e.g. the FCD with the row's sumo_seed).
The SSM device is put on the ego only and measures TTC; `min_ttc_s` is the smallest
`minTTC` value over the ego's conflicts (empty when SUMO logged none: the device only
logs conflicts below its TTC threshold, 3 s by default).
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from pathlib import Path


def output_paths(directory: str | Path, key: str, outputs: str) -> dict[str, Path]:
    d = Path(directory)
    return {name: d / f"{key}.{name}.xml" for name in outputs.split(",") if name}


def sumo_options(paths: dict[str, Path], ego_id: str) -> list[str]:
    args: list[str] = []
    if "fcd" in paths:
        args += ["--fcd-output", str(paths["fcd"])]
    if "tripinfo" in paths:
        args += ["--tripinfo-output", str(paths["tripinfo"])]
    if "ssm" in paths:
        args += ["--device.ssm.explicit", ego_id, "--device.ssm.measures", "TTC",
                 "--device.ssm.file", str(paths["ssm"])]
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
