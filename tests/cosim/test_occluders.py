"""Occluder polygons from a scenario's SUMO additional files (raqmdp.cosim.occluders)."""

from __future__ import annotations

import tomllib
from pathlib import Path

import numpy as np
import pytest
from repo_paths import REPO

from raqmdp.cosim.occluders import (
    is_occluder_type,
    read_occluders,
    scenario_additional_files,
    scenario_occluders,
    sumocfg_additional_files,
)
from raqmdp.cosim.scenario import ScenarioError

POLYS = """<additional>
    <poly id="wood" type="tree" color="green" fill="1" layer="1" shape="0,0 10,0 10,5 0,5"/>
    <poly id="barrier" type="wall" color="grey" shape="0,-2 50,-2 100,-4"/>
    <poly id="house" type="building.residential" fill="true" shape="20,20 30,20 30,30 20,20"/>
    <poly id="lawn" type="decoration" fill="1" shape="0,0 1,0 1,1"/>
    <poly id="untyped" shape="5,5 6,6"/>
</additional>
"""


def write(path: Path, text: str) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text)
    return path


def test_polys_of_occluder_types_become_segments(tmp_path):
    segments = read_occluders([write(tmp_path / "trees.add.xml", POLYS)])
    expected = [
        [0, 0, 10, 0],
        [10, 0, 10, 5],
        [10, 5, 0, 5],
        [0, 5, 0, 0],  # filled: closed
        [0, -2, 50, -2],
        [50, -2, 100, -4],  # unfilled: a polyline, not closed
        [20, 20, 30, 20],
        [30, 20, 30, 30],
        [30, 30, 20, 20],  # repeats its first point
    ]
    assert segments.dtype == np.float64 and segments.shape == (9, 4)
    np.testing.assert_array_equal(segments, expected)
    only_walls = read_occluders([tmp_path / "trees.add.xml"], types={"wall"})
    np.testing.assert_array_equal(only_walls, expected[4:6])


def test_occluder_types():
    assert is_occluder_type("tree") and is_occluder_type("embankment")
    assert is_occluder_type("building.yes") and is_occluder_type("wall.noise")
    assert not is_occluder_type("") and not is_occluder_type("treeline")
    assert not is_occluder_type("decoration.tree")


def test_the_files_of_a_scenario_folder(tmp_path):
    write(tmp_path / "listed.add.xml", POLYS)
    write(
        tmp_path / "sub" / "more.xml",
        '<additional><poly id="w" type="wall" shape="0,0 0,9"/></additional>',
    )
    write(
        tmp_path / "extra.add.xml",
        '<additional><poly id="e" type="embankment" shape="1,1 2,2"/></additional>',
    )
    write(
        tmp_path / "s.sumocfg",
        '<configuration><input><net-file value="n.net.xml"/>'
        '<additional-files value="listed.add.xml, sub/more.xml"/>'
        "</input></configuration>",
    )
    listed = sumocfg_additional_files(tmp_path / "s.sumocfg")
    assert listed == (
        (tmp_path / "listed.add.xml").resolve(),
        (tmp_path / "sub/more.xml").resolve(),
    )
    files = scenario_additional_files(tmp_path)
    assert files == listed + ((tmp_path / "extra.add.xml").resolve(),)  # listed one once
    segments = scenario_occluders(tmp_path)
    assert segments.shape == (11, 4)
    np.testing.assert_array_equal(segments[-2:], [[0, 0, 0, 9], [1, 1, 2, 2]])


def test_only_the_shipped_scenarios_with_line_of_sight_have_occluders():
    """Experiments 1-3's scenarios (no line of sight) have none, so their rows stay as
    they were; the hazard library's occluders are read only where the sensor uses them."""
    with_occluders = set()
    for folder in sorted((REPO / "sumo_scenarios").iterdir()):
        config = tomllib.loads((folder / "scenario.toml").read_text())
        if config.get("sensor", {}).get("line_of_sight", False):
            if scenario_occluders(folder).shape[0]:
                with_occluders.add(folder.name)
        else:
            assert scenario_occluders(folder).shape == (0, 4), folder.name
    assert {"highway-ramp-occluded", "hazard-curve", "hazard-merge-late"} <= with_occluders


@pytest.mark.parametrize(
    "shape, why",
    [
        ("0,0 10", "point '10'"),
        ("0,0 a,1", "must be numbers"),
        ("3,4", "1 point"),
        ("0,0 1,inf", "finite"),
        ("", "0 point"),
    ],
)
def test_a_malformed_shape_names_the_file_and_the_poly(tmp_path, shape, why):
    path = write(
        tmp_path / "bad.add.xml",
        f'<additional><poly id="w1" type="wall" shape="{shape}"/></additional>',
    )
    with pytest.raises(ScenarioError, match=why) as info:
        read_occluders([path])
    assert info.value.path == str(path) and info.value.field == "poly w1.shape"


def test_other_bad_input_is_a_scenario_error(tmp_path):
    with pytest.raises(ScenarioError, match="does not exist"):
        read_occluders([tmp_path / "missing.add.xml"])
    broken = write(tmp_path / "broken.add.xml", "<additional><poly id='x'></additional>")
    with pytest.raises(ScenarioError, match="malformed XML") as info:
        read_occluders([broken])
    assert info.value.field.startswith("line 1")
    geo = write(
        tmp_path / "geo.add.xml",
        '<additional><poly id="g" type="tree" geo="1" shape="8.1,50.2 8.2,50.3"/></additional>',
    )
    with pytest.raises(ScenarioError, match="lon/lat"):
        read_occluders([geo])
    no_shape = write(
        tmp_path / "noshape.add.xml", '<additional><poly id="n" type="tree"/></additional>'
    )
    with pytest.raises(ScenarioError, match="missing"):
        read_occluders([no_shape])
    # a poly that is not an occluder is not read, however bad its shape
    other = write(
        tmp_path / "other.add.xml",
        '<additional><poly id="d" type="decoration" shape="nonsense"/></additional>',
    )
    assert read_occluders([other]).shape == (0, 4)
