"""`raqmdp run` end to end on the real scenarios (each command in its own process)."""

from __future__ import annotations

import csv
import subprocess
import sys
from pathlib import Path

import pytest
from repo_paths import REPO

from runners.sweeps.episodes import COLUMNS, TIMING_COLUMNS

pytestmark = pytest.mark.sumo

DESIGN_COLUMNS = COLUMNS[: COLUMNS.index("sumo_version") + 1]
MERGE_COLUMNS = (
    "gap_at_merge_m",
    "headway_at_merge_s",
    "ev_speed_at_merge_mps",
    "mv_speed_at_merge_mps",
)
VOLATILE = set(TIMING_COLUMNS) | {
    "host",
    "started_at",
    "wall_s",
    "git_dirty",
    "git_sha",
    "row_crc32",
}


def raqmdp(*args, cwd=None):
    return subprocess.run(
        [sys.executable, "-m", "runners.cli", *args],
        capture_output=True,
        text=True,
        cwd=cwd,
        timeout=300,
    )


def rows(path: Path) -> list[dict]:
    with open(path, newline="") as handle:
        return list(csv.DictReader(handle))


@pytest.fixture(scope="module")
def idm_table(tmp_path_factory):
    out = tmp_path_factory.mktemp("cli") / "x.csv"
    for scenario in ("stationary-object", "highway-ramp"):
        done = raqmdp("run", scenario, "--planner", "idm", "--seed", "1", "--out", str(out))
        assert done.returncode == 0, done.stderr
        assert scenario in done.stdout and "status=ok" in done.stdout
    return out


def test_run_writes_one_row_each_with_design_columns(idm_table):
    table = rows(idm_table)
    assert [r["scenario"] for r in table] == ["stationary-object", "highway-ramp"]
    header = list(table[0])
    assert all(c in header for c in DESIGN_COLUMNS)
    assert header.count("scenario") == 1  # the header is written once
    for r in table:
        assert r["status"] == "ok" and r["crashed"] == "False"
        assert r["sumo_version"].startswith("SUMO 1.28")
    obstacle, ramp = table
    assert all(obstacle[c] == "" for c in MERGE_COLUMNS)
    assert all(ramp[c] != "" for c in MERGE_COLUMNS)
    assert obstacle["sensor_range_m"] == "60.0" and ramp["sensor_range_m"] == ""
    assert obstacle["alpha"] == "" and obstacle["queries"] == ""  # idm: not applicable


def test_same_command_twice_gives_same_row(tmp_path):
    out = tmp_path / "twice.csv"
    for _ in range(2):
        done = raqmdp(
            "run",
            "highway-ramp",
            "--planner",
            "ra-qmdp",
            "--seed",
            "3",
            "--queries",
            "2000",
            "--out",
            str(out),
        )
        assert done.returncode == 0, done.stderr
    a, b = rows(out)
    assert {k: v for k, v in a.items() if k not in VOLATILE} == {
        k: v for k, v in b.items() if k not in VOLATILE
    }


def test_trace_has_decisions(tmp_path):
    trace = tmp_path / "trace.csv"
    done = raqmdp(
        "run",
        "stationary-object",
        "--planner",
        "ra-qmdp",
        "--queries",
        "1000",
        "--sensor-range",
        "80",
        "--trace",
        str(trace),
    )
    assert done.returncode == 0, done.stderr
    steps = rows(trace)
    assert len(steps) > 100
    decided = [s for s in steps if s.get("decision_ms")]
    assert decided and decided[0]["samples"] == "2"
    decisions = rows(tmp_path / "trace.decisions.csv")  # long form: decision x action x sample
    first = [d for d in decisions if d["decision"] == "0"]
    assert len(first) == 5 * 2
    assert sorted({d["weight"] for d in first}) == ["0.1", "0.9"]
    for key in (
        "time_s",
        "ev_speed_mps",
        "ev_accel_mps2",
        "action",
        "true_gap_m",
        "known_gap_m",
        "known_headway_s",
    ):
        assert key in steps[0]


@pytest.mark.parametrize(
    "args, fragment",
    [
        (("no-such-scenario",), "no-such-scenario"),
        (("stationary-object", "--sensor-range", "-5"), "--sensor-range"),
        (("stationary-object", "--sensor-range", "nan"), "--sensor-range"),
        (("stationary-object", "--epsilon", "1.5"), "--epsilon"),
        (("stationary-object", "--alpha", "-0.1"), "--alpha"),
        (("stationary-object", "--queries", "0"), "--queries"),
        (("stationary-object", "--queries", "20000000"), "--queries"),
        (("stationary-object", "--planner", "nope"), "--planner"),
        (("stationary-object", "--out", "/no/such/dir/x.csv"), "--out"),
    ],
)
def test_bad_values_exit_2_with_message_and_keep_output(tmp_path, args, fragment):
    out = tmp_path / "keep.csv"
    out.write_text("scenario,planner\nprecious,row\n")
    extra = () if "--out" in args else ("--out", str(out))
    done = raqmdp("run", *args, *extra)
    assert done.returncode == 2
    assert fragment in done.stderr
    assert "Traceback" not in done.stderr
    assert out.read_text() == "scenario,planner\nprecious,row\n"


def test_malformed_scenario_xml_named(tmp_path):
    import shutil

    folder = tmp_path / "broken"
    shutil.copytree(REPO / "sumo_scenarios" / "highway-ramp", folder)
    route = folder / "highway-ramp.rou.xml"
    route.write_text(route.read_text().replace("</routes>", "<vehicle id='x'"))
    done = raqmdp("run", str(folder), "--planner", "idm")
    assert done.returncode == 2
    assert "highway-ramp.rou.xml" in done.stderr and "Traceback" not in done.stderr
