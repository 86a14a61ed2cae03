"""Occluders from a scenario's SUMO XML: `<poly>` shapes that block the line of sight.

A scenario marks what hides by the poly's `type`: a poly is an occluder if its type is
one of OCCLUDER_TYPES or starts with one of them and a dot (`building.residential`,
`tree.row`). Other polys (decoration, areas drawn for the GUI) are ignored. The types:

| type | what it stands for |
|---|---|
| occluder | anything opaque, when no other word fits |
| tree | a tree row or a wood beside the road (the paper's ramp) |
| wall | a noise barrier, a retaining wall, a bridge pier |
| building | a building at a junction |
| embankment | an earth bank or a crest that hides what lies beyond it |

Geometry (raqmdp.perception.occlusion) is 2D: every occluder is taller than the sensor,
so a crest or an embankment is drawn as the line beyond which the road is hidden.
Each poly's `shape` ("x1,y1 x2,y2 ...", SUMO's world frame [m]) gives its edges between
consecutive points; a filled poly (`fill` 1 or true) is closed (the edge from the last
point back to the first is added unless the shape repeats its first point), an unfilled
one is a polyline, as SUMO draws them. Shapes in lon/lat (`geo`) are refused.

Pure xml.etree, no libsumo: which files are read is `scenario_additional_files` (the
`.sumocfg`'s additional-files and every `*.add.xml` of the scenario folder).
"""

from __future__ import annotations

from pathlib import Path
from typing import Iterable

import numpy as np

from .scenario_files import ScenarioError, parse_xml

OCCLUDER_TYPES = frozenset({"occluder", "tree", "wall", "building", "embankment"})
_TRUE = {"1", "true", "yes", "on", "x"}


def is_occluder_type(poly_type: str, types: Iterable[str] = OCCLUDER_TYPES) -> bool:
    """Whether a poly type marks an occluder: one of `types`, or one of them + '.' + more."""
    wanted = frozenset(types)
    return poly_type in wanted or poly_type.split(".", 1)[0] in wanted


def parse_shape(path: Path, field: str, shape: str) -> np.ndarray:
    """SUMO's "x1,y1 x2,y2 ..." as float64 [k, 2] (k >= 2); raises ScenarioError."""
    points = []
    for item in shape.split():
        parts = item.split(",")
        if len(parts) not in (2, 3):  # x,y or x,y,z (the height plays no role in 2D)
            raise ScenarioError(
                path,
                field,
                f'point {item!r} is not allowed: must be "x,y" (shape "x1,y1 x2,y2 ...")',
            )
        try:
            x, y = float(parts[0]), float(parts[1])
        except ValueError:
            raise ScenarioError(path, field, f"point {item!r}: x and y must be numbers") from None
        if not (np.isfinite(x) and np.isfinite(y)):
            raise ScenarioError(path, field, f"point {item!r}: x and y must be finite")
        points.append((x, y))
    if len(points) < 2:
        raise ScenarioError(
            path, field, f"{shape!r} has {len(points)} point(s): an occluder needs at least 2"
        )
    return np.array(points, dtype=np.float64)


def shape_segments(points: np.ndarray, closed: bool) -> np.ndarray:
    """Edges of a polyline [k, 2] as segments [e, 4] (x0, y0, x1, y1); closed adds the
    edge from the last point to the first unless they coincide. Zero-length edges
    (repeated points) are dropped."""
    ends = points[1:]
    starts = points[:-1]
    if closed and len(points) > 2 and not np.array_equal(points[0], points[-1]):
        starts = np.vstack([starts, points[-1:]])
        ends = np.vstack([ends, points[:1]])
    segments = np.hstack([starts, ends])
    keep = np.any(segments[:, :2] != segments[:, 2:], axis=1)
    return segments[keep]


def read_occluders(
    paths: Iterable[str | Path], types: Iterable[str] = OCCLUDER_TYPES
) -> np.ndarray:
    """Occluder segments float64 [m, 4] (x0, y0, x1, y1) of the `<poly>` elements of the
    given additional files whose type marks an occluder (`is_occluder_type`), in file
    order. Raises ScenarioError for a missing or malformed file or a bad shape."""
    wanted = frozenset(types)
    out = [np.empty((0, 4))]
    for raw in paths:
        path = Path(raw)
        for poly in parse_xml(path).iter("poly"):
            name = poly.get("id", "?")
            if not is_occluder_type(poly.get("type", ""), wanted):
                continue
            if poly.get("geo", "").strip().lower() in _TRUE:
                raise ScenarioError(
                    path,
                    f"poly {name}.geo",
                    "lon/lat shapes are not supported: give the shape in the network's x, y",
                )
            shape = poly.get("shape")
            if shape is None:
                raise ScenarioError(path, f"poly {name}.shape", 'missing: "x1,y1 x2,y2 ..."')
            points = parse_shape(path, f"poly {name}.shape", shape)
            closed = poly.get("fill", "0").strip().lower() in _TRUE
            out.append(shape_segments(points, closed))
    return np.vstack(out)


def sumocfg_additional_files(cfg_path: str | Path) -> tuple[Path, ...]:
    """The additional-files a .sumocfg lists (comma or space separated), resolved
    against its folder, in order."""
    cfg_path = Path(cfg_path)
    element = parse_xml(cfg_path).find(".//additional-files")
    value = "" if element is None else (element.get("value") or "")
    names = value.replace(",", " ").split()
    return tuple((cfg_path.parent / name).resolve() for name in names)


def scenario_additional_files(folder: str | Path) -> tuple[Path, ...]:
    """Additional files of a scenario folder: those of its .sumocfg files, then every
    `*.add.xml` in the folder, each once."""
    folder = Path(folder)
    found: list[Path] = []
    for cfg in sorted(folder.glob("*.sumocfg")):
        found.extend(sumocfg_additional_files(cfg))
    found.extend(p.resolve() for p in sorted(folder.glob("*.add.xml")))
    return tuple(dict.fromkeys(found))


def scenario_occluders(folder: str | Path, types: Iterable[str] = OCCLUDER_TYPES) -> np.ndarray:
    """Occluder segments [m, 4] of a scenario folder (`scenario_additional_files`)."""
    return read_occluders(scenario_additional_files(folder), types)
