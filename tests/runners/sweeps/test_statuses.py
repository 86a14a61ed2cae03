"""Statuses that cannot be confused, history in the table, and reruns of failures."""

import csv

import pytest

from runners.paper import exp1  # noqa: E402
from runners.sweeps.episodes import COLUMNS  # noqa: E402
from runners.sweeps.statuses import finished, normalized  # noqa: E402
from runners.sweeps.sweep import main_sweep, run_configs  # noqa: E402
from runners.sweeps.table import EpisodeTable  # noqa: E402

FIX = "tests.sweep_fixtures:"


from tests.sweep_fixtures import read_rows  # noqa: E402


def configs(n):
    return [{"scenario": "stationary-object", "planner": "ra-qmdp", "seed": s} for s in range(n)]


def test_old_crashed_rows_read_as_collision_or_failure():
    assert normalized("crashed", "True") == "ok" and finished(
        {"status": "crashed", "crashed": "True"}
    )
    assert normalized("crashed", "") == "killed" and not finished(
        {"status": "crashed", "crashed": ""}
    )
    assert not finished({"status": "timeout"}) and finished({"status": "ok"})


def test_resume_reruns_failed_rows_and_the_last_row_wins(tmp_path):
    out = tmp_path / "t.csv"
    first = run_configs(
        configs(3), out, workers=1, episode_fn=FIX + "raise_on_seed_1", progress=False
    )
    assert (first.ran, first.failed) == (3, 1)
    again = run_configs(configs(3), out, workers=1, episode_fn=FIX + "ok_episode", progress=False)
    assert (again.skipped, again.ran, again.failed) == (2, 1, 0)
    rows = read_rows(out)
    assert len(rows) == 4  # history kept: the error row and the rerun
    assert rows[-1]["seed"] == "1" and rows[-1]["status"] == "ok"
    with EpisodeTable.open(out) as table:
        assert len(table.keys) == 3 and set(table.last.values()) == {"ok"}
    assert (
        run_configs(configs(3), out, workers=1, episode_fn=FIX + "ok_episode", progress=False).ran
        == 0
    )


def test_a_mistyped_episode_function_heals_on_rerun(tmp_path, capsys):
    grid = tmp_path / "g.toml"
    grid.write_text('scenario = "stationary-object"\nplanner = "idm"\nseeds = 2\n')
    out = tmp_path / "t.csv"
    args = [str(grid), "--out", str(out), "--no-progress", "--workers", "1"]
    assert main_sweep(args + ["--episode-fn", FIX + "ok_episodes"]) == 0
    assert {r["status"] for r in read_rows(out)} == {"error"}
    assert main_sweep(args + ["--episode-fn", FIX + "ok_episode"]) == 0
    assert "2 ran, 0 failed" in capsys.readouterr().err
    rows = read_rows(out)
    assert [r["status"] for r in rows] == ["error", "error", "ok", "ok"]


@pytest.mark.parametrize("value", ["1e308", "inf", "nan", "0", "-3"])
def test_a_bad_timeout_is_refused_with_one_line(tmp_path, capsys, value):
    grid = tmp_path / "g.toml"
    grid.write_text('scenario = "stationary-object"\nplanner = "idm"\nseeds = 2\n')
    out = tmp_path / "t.csv"
    code = main_sweep(
        [
            str(grid),
            "--out",
            str(out),
            "--timeout",
            value,
            "--no-progress",
            "--episode-fn",
            FIX + "ok_episode",
        ]
    )
    err = capsys.readouterr().err
    assert code == 2 and "--timeout" in err and "Traceback" not in err
    assert len(err.strip().splitlines()) == 1 and not out.exists()


def test_reports_count_failures_apart_and_read_history(tmp_path):
    path = tmp_path / "e.csv"
    base = {
        **dict.fromkeys(COLUMNS, ""),
        "scenario": "stationary-object",
        "planner": "ra-qmdp",
        "alpha": 0.01,
        "epsilon": 1.0,
        "sensor_range_m": 60.0,
        "min_gap_m": 5.0,
        "error": "",
    }
    rows = [
        {
            **base,
            "episode_key": "a",
            "seed": 0,
            "status": "crashed",
            "crashed": "True",
            "v_mean_mps": 20.0,
        },  # old collision
        {
            **base,
            "episode_key": "b",
            "seed": 1,
            "status": "crashed",
            "crashed": "",
            "v_mean_mps": "",
        },  # old dead process
        {
            **base,
            "episode_key": "c",
            "seed": 2,
            "status": "timeout",
            "crashed": "",
            "v_mean_mps": "",
        },  # failed, then
        {
            **base,
            "episode_key": "c",
            "seed": 2,
            "status": "ok",
            "crashed": "False",
            "v_mean_mps": 10.0,
        },  # rerun: last wins
    ]
    with open(path, "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)
    df = exp1._load(path)
    assert len(df) == 3
    summary = exp1._summarise(df)
    assert (summary["episodes"], summary["failed"], summary["crashes"]) == (3, 1, 1)
    assert summary["v_mean_mps"] == pytest.approx(15.0)


def test_a_table_of_the_previous_version_resumes_without_rerunning(tmp_path):
    """Its keys were made from the scenario name: they stay so, nothing runs twice."""
    from runners.sweeps.grid_file import episode_key
    from runners.sweeps.table import BASE_COLUMNS

    out = tmp_path / "old.csv"
    columns = [c for c in BASE_COLUMNS if c not in ("scenario_dir", "scenario_hash")]
    with open(out, "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=columns, extrasaction="ignore")
        writer.writeheader()
        for config, status, crashed in (
            (configs(3)[0], "ok", "False"),
            (configs(3)[1], "crashed", "True"),
            (configs(3)[2], "crashed", ""),
        ):
            writer.writerow(
                {**config, "episode_key": episode_key(config), "status": status, "crashed": crashed}
            )
    summary = run_configs(configs(3), out, workers=1, episode_fn=FIX + "ok_episode", progress=False)
    assert (summary.skipped, summary.ran) == (2, 1)  # the old dead process runs again
    rows = read_rows(out)
    assert len(rows) == 4 and rows[-1]["episode_key"] == rows[2]["episode_key"]
