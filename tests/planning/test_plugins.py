"""Planners of one's own: `--planner package.module:Name` beside the built-in ones."""

import os
import subprocess
import sys

import pytest
from repo_paths import TESTS

from raqmdp.planning.registry import BUILT_IN, REGISTRY, PlannerSpec, planner_spec, register
from runners.sweeps.episodes import build_config, run_episode
from runners.sweeps.grid_file import GridError, validate_config


def test_built_in_planners_are_registered_specs():
    assert BUILT_IN == ("ra-qmdp", "mcts-p0", "mcts-p1", "mcts-genie", "mcts-noisy", "idm", "sumo")
    assert [n for n in BUILT_IN if REGISTRY[n].make is None] == ["idm", "sumo"]
    assert [n for n in BUILT_IN if REGISTRY[n].sumo_drives] == ["sumo"]
    assert [n for n in BUILT_IN if REGISTRY[n].risk_averse] == ["ra-qmdp"]
    with pytest.raises(ValueError, match="registered already"):
        register(PlannerSpec("idm", "ra-qmdp", None))


def test_user_planner_is_resolved_and_bad_names_are_refused():
    spec = planner_spec("plugin_planner:HeadwayKeeper")
    assert spec.belief == "mcts-noisy" and not spec.risk_averse and spec.make is not None
    for bad in (
        "nope",
        "plugin_planner:Missing",
        "no_such_module:X",
        "plugin_planner:not_a_planner",
    ):
        with pytest.raises(ValueError, match="planner"):
            planner_spec(bad)
    with pytest.raises(GridError, match="unknown planner"):
        validate_config({"scenario": "stationary-object", "planner": "nope", "seed": 0})


@pytest.mark.sumo
def test_user_planner_runs_a_sumo_episode():
    config = {"scenario": "stationary-object", "planner": "plugin_planner:HeadwayKeeper", "seed": 0}
    episode = build_config(config)
    row, trace = run_episode(config, keep_trace=True)
    assert row["planner"] == "plugin_planner:HeadwayKeeper" and row["status"] == "ok"
    assert row["decisions"] > 10 and not row["crashed"]
    actions = {r["action"] for r in trace}
    assert actions <= {"LaneKeep[0,1]", "LaneKeep[-2,-1]"} and len(actions) == 2
    assert row["alpha"] is None  # risk-neutral by its own declaration
    assert episode.planner == "plugin_planner:HeadwayKeeper"


@pytest.mark.sumo
def test_cli_runs_a_user_planner(tmp_path):
    tests = TESTS
    env = {**os.environ, "PYTHONPATH": str(tests)}
    done = subprocess.run(
        [
            sys.executable,
            "-m",
            "runners.cli",
            "run",
            "stationary-object",
            "--planner",
            "plugin_planner:HeadwayKeeper",
            "--out",
            str(tmp_path / "x.csv"),
        ],
        capture_output=True,
        text=True,
        cwd=tests.parent,
        env=env,
        timeout=300,
    )
    assert done.returncode == 0, done.stderr
    assert "plugin_planner:HeadwayKeeper" in done.stdout
    bad = subprocess.run(
        [
            sys.executable,
            "-m",
            "runners.cli",
            "run",
            "stationary-object",
            "--planner",
            "plugin_planner:Missing",
        ],
        capture_output=True,
        text=True,
        cwd=tests.parent,
        env=env,
        timeout=300,
    )
    assert bad.returncode == 2 and "cannot import" in bad.stderr and "Traceback" not in bad.stderr
