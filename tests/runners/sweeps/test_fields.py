"""Every episode field is declared once and has a flag, help and a column; --from/--key."""

import csv
import subprocess
import sys

import pytest

from runners.cli import build_parser
from runners.sweeps.episodes import COLUMNS
from runners.sweeps.fields import BY_NAME, DECLARATIONS, FIELDS
from runners.sweeps.grid_file import CONFIG_COLUMNS, normalize_value
from runners.sweeps.table import BASE_COLUMNS


def test_every_field_has_one_declaration_a_flag_help_and_a_column():
    names = [f.name for f in DECLARATIONS]
    assert len(names) == len(set(names)) and list(FIELDS) == names == list(CONFIG_COLUMNS)
    run = next(
        a for a in build_parser()._subparsers._group_actions[0].choices.items() if a[0] == "run"
    )[1]
    flags = {o: a for a in run._actions for o in a.option_strings}
    for f in DECLARATIONS:
        assert f.help and f.allowed and f.target
        if f.name != "scenario":
            assert f.flag in flags and flags[f.flag].dest == f.name  # named like the column
            assert all(flags[alias].dest == f.name for alias in f.aliases)
        assert f.name in BASE_COLUMNS  # every table has the column
        assert f.name in COLUMNS  # and episodes fill it


@pytest.mark.parametrize("name", [f.name for f in DECLARATIONS])
def test_each_field_refuses_a_value_of_the_wrong_type(name):
    with pytest.raises(ValueError, match=f"key '{name}': wrong type") as refused:
        normalize_value(name, {"not": "a value"})
    assert BY_NAME[name].allowed in str(refused.value)  # and says what is allowed


def test_intention_prior_refuses_the_bounds_its_model_refuses():
    from raqmdp.cosim.merger_intention import IntentionConfig

    for value in (0.0, 1.0):
        with pytest.raises(ValueError, match="out-of-range"):
            normalize_value("intention_prior", value)
        with pytest.raises(ValueError):
            IntentionConfig(prior=value)
    assert normalize_value("intention_prior", 0.3) == 0.3


def _rows(path):
    with open(path, newline="") as handle:
        return list(csv.DictReader(handle))


@pytest.mark.sumo
def test_run_from_a_table_row_reruns_it_exactly(tmp_path):
    a, b = tmp_path / "a.csv", tmp_path / "b.csv"
    cli = [sys.executable, "-m", "runners.cli", "run"]
    done = subprocess.run(
        cli
        + [
            "stationary-object",
            "--planner",
            "ra-qmdp",
            "--queries",
            "800",
            "--sensor-range-m",
            "70",
            "--seed",
            "3",
            "--out",
            str(a),
        ],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert done.returncode == 0, done.stderr
    key = _rows(a)[0]["episode_key"]
    done = subprocess.run(
        cli + ["--from", str(a), "--key", key, "--out", str(b)],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert done.returncode == 0, done.stderr
    first, again = _rows(a)[0], _rows(b)[0]
    skip = {
        "episode_key",
        "decision_ms_median",
        "decision_ms_max",
        "started_at",
        "wall_s",
        "host",
        "row_crc32",
    }  # the CRC covers the timing columns
    assert {k: v for k, v in first.items() if k not in skip} == {
        k: v for k, v in again.items() if k not in skip
    }
    missing = subprocess.run(
        cli + ["--from", str(a), "--key", "nope"], capture_output=True, text=True, timeout=300
    )
    assert missing.returncode == 2 and "no such episode" in missing.stderr


def test_from_reads_an_empty_sensor_range_back_as_unlimited(tmp_path):
    """Rows hold finite numbers: an unlimited range is an empty cell, and --from reruns
    it with inf (not the scenario's range)."""
    import math

    from runners.run_command import _table_config

    table = tmp_path / "t.csv"
    table.write_text(
        "scenario,planner,seed,sensor_range_m,alpha,status,episode_key\n"
        "stationary-object,ra-qmdp,3,,0.01,ok,k1\n"
        "stationary-object,ra-qmdp,3,70.0,,ok,k2\n"
    )
    assert _table_config(str(table), "k1")["sensor_range_m"] == math.inf
    config = _table_config(str(table), "k2")
    assert config["sensor_range_m"] == 70.0 and "alpha" not in config  # empty: not given
    assert normalize_value("sensor_range_m", math.inf) == math.inf
