"""Bad input gets one line naming the file and field, exit status 2, and no traceback;
exact config columns; the scenario's content is its identity in the episode key."""

import csv
import shutil

import pytest
from repo_paths import REPO

from runners.cli import main  # noqa: E402
from runners.sweeps.episodes import build_config, row_from_result  # noqa: E402
from runners.sweeps.grid_file import GridError, episode_key, parse_grid  # noqa: E402
from runners.sweeps.scenarios import identify  # noqa: E402
from runners.sweeps.sweep import main_sweep, run_configs  # noqa: E402
from runners.sweeps.table import EpisodeTable  # noqa: E402

FIX = "tests.sweep_fixtures:"
LIBRARY = REPO / "sumo_scenarios"
ROUTES = "stationary-object.rou.xml"


def read_rows(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def one_line(capsys):
    err = capsys.readouterr().err
    lines = [line for line in err.splitlines() if line.strip()]
    assert "Traceback" not in err and len(lines) == 1, err
    return lines[0]


def copy_scenario(tmp_path, name="copy"):
    folder = tmp_path / name
    shutil.copytree(LIBRARY / "stationary-object", folder)
    return folder


# --- exact config columns -------------------------------------------------------------


def test_config_columns_keep_full_precision():
    from raqmdp.cosim.episode import EpisodeResult

    episode = build_config(
        {
            "scenario": "stationary-object",
            "planner": "ra-qmdp",
            "alpha": 1e-7,
            "epsilon": 0.1 + 0.2,
            "sensor_range_m": 60.0000001,
            "seed": 0,
        }
    )
    row = row_from_result(episode, EpisodeResult("ok", {"v_mean_mps": 1.23456789}))
    assert row["alpha"] == 1e-7 and row["epsilon"] == 0.1 + 0.2
    assert row["sensor_range_m"] == 60.0000001
    assert row["v_mean_mps"] == 1.234568  # metric columns stay rounded


def test_full_precision_survives_the_table(tmp_path):
    out = tmp_path / "t.csv"
    run_configs(
        [
            {
                "scenario": "stationary-object",
                "planner": "ra-qmdp",
                "alpha": 1e-7,
                "epsilon": 0.1 + 0.2,
                "seed": 0,
            }
        ],
        out,
        workers=1,
        episode_fn=FIX + "ok_episode",
        progress=False,
    )
    (row,) = read_rows(out)
    assert float(row["alpha"]) == 1e-7 and float(row["epsilon"]) == 0.1 + 0.2


# --- scenario identity ----------------------------------------------------------------


def test_four_spellings_of_one_folder_give_one_key(tmp_path, monkeypatch):
    folder = copy_scenario(tmp_path, "road")
    monkeypatch.chdir(tmp_path)
    spellings = ["road", str(folder), "road/", "./road"]
    ids = {identify(s) for s in spellings}
    assert len(ids) == 1 and next(iter(ids)).folder == str(folder)
    configs = [{"scenario": s, "planner": "idm", "seed": 0} for s in spellings]
    out = tmp_path / "t.csv"
    summary = run_configs(configs, out, workers=1, episode_fn=FIX + "ok_episode", progress=False)
    assert summary.total == 1 and summary.ran == 1
    (row,) = read_rows(out)
    assert row["scenario_dir"] == str(folder) and row["scenario_hash"] == ids.pop().hash


def test_an_edited_scenario_gets_a_new_key(tmp_path):
    folder = copy_scenario(tmp_path)
    before = identify(folder)
    routes = folder / ROUTES
    routes.write_text(routes.read_text().replace('period="8"', 'period="9"'))
    after = identify(folder)
    assert before.folder == after.folder and before.hash != after.hash
    config = {"scenario": str(folder), "planner": "idm", "seed": 0}
    assert episode_key(config, before.hash) != episode_key(config, after.hash)


@pytest.mark.parametrize("absolute", [False, True], ids=["relative", "absolute"])
def test_a_file_outside_the_scenario_folder_is_refused(tmp_path, monkeypatch, absolute):
    folder = copy_scenario(tmp_path, "inner")
    shutil.copy(folder / ROUTES, tmp_path / "x.rou.xml")
    outside = str(tmp_path / "x.rou.xml") if absolute else "../x.rou.xml"
    cfg = folder / "stationary-object.sumocfg"
    cfg.write_text(cfg.read_text().replace(f'value="{ROUTES}"', f'value="{outside}"'))
    with pytest.raises(
        ValueError,
        match=r"sumocfg: input.route-files: '.*x.rou.xml' is "
        r"outside the scenario folder",
    ):
        identify(folder)
    monkeypatch.setenv("RAQMDP_ALLOW_OUTSIDE_FILES", "1")
    assert identify(folder).hash


@pytest.mark.parametrize("name", ["a,b", "a&b", 'a"b'])
def test_folder_names_sumo_cannot_carry_are_refused(tmp_path, capsys, name):
    folder = copy_scenario(tmp_path, name)
    code = main(["run", str(folder), "--planner", "idm"])
    line = one_line(capsys)
    assert code == 2 and "folder name" in line and "rename" in line


def test_an_ego_departing_after_the_wait_is_refused(tmp_path, capsys):
    folder = copy_scenario(tmp_path)
    routes = folder / ROUTES
    text = routes.read_text()
    start = text.index('    <vehicle id="ego"')
    end = text.index("/>", start) + 3
    ego = text[start:end].replace('depart="0"', 'depart="25"')
    routes.write_text(text[:start] + text[end:].replace("</routes>", ego + "</routes>"))
    code = main(["run", str(folder), "--planner", "idm"])
    line = one_line(capsys)
    assert code == 2 and ROUTES in line and "'ego' depart" in line and "20 s" in line


# --- sizes and values -----------------------------------------------------------------


def test_a_huge_grid_is_refused_before_it_is_expanded():
    with pytest.raises(GridError, match="at most 1000000"):
        parse_grid({"scenario": "s", "planner": "idm", "seeds": 10**9}, "g.toml")
    with pytest.raises(GridError, match="1200000 episodes"):
        parse_grid(
            {"scenario": "s", "planner": ["idm", "ra-qmdp"], "seeds": list(range(600_000))},
            "g.toml",
        )


@pytest.mark.parametrize(
    "args, fragment",
    [
        (["--alpha", "1e308"], "--alpha"),
        (["--alpha", "inf"], "--alpha"),
    ],
)
def test_run_refuses_values_the_planner_cannot_take(tmp_path, capsys, args, fragment):
    code = main(["run", "stationary-object", "--planner", "ra-qmdp", *args])
    assert code == 2 and fragment in one_line(capsys)


def test_a_grid_alpha_beyond_the_bound_is_refused():
    with pytest.raises(GridError, match=r"'alpha'.*1e\+308; allowed: a number in \[0, 1e\+06\]$"):
        parse_grid({"scenario": "s", "planner": "ra-qmdp", "alpha": 1e308, "seeds": 1}, "g.toml")


def test_run_on_a_locked_table_exits_2_before_running(tmp_path, capsys):
    out = tmp_path / "t.csv"
    with EpisodeTable.open(out):
        code = main(["run", "stationary-object", "--planner", "idm", "--out", str(out)])
    assert code == 2 and "another" in one_line(capsys)
    assert out.read_bytes() == b""


def test_reproduce_into_a_file_exits_2(tmp_path, capsys):
    target = tmp_path / "results"
    target.write_text("x")
    assert main(["reproduce", "--out-dir", str(target)]) == 2
    assert "--out-dir" in one_line(capsys) and target.read_text() == "x"


def test_sweep_into_a_directory_exits_2(tmp_path, capsys):
    grid = tmp_path / "g.toml"
    grid.write_text('scenario = "stationary-object"\nplanner = "idm"\nseeds = 1\n')
    assert main_sweep([str(grid), "--out", str(tmp_path), "--no-progress"]) == 2
    assert "is a directory" in one_line(capsys)


@pytest.mark.sumo
def test_run_on_a_full_disk_exits_2_and_keeps_the_table(tmp_path, monkeypatch, capsys):
    import errno

    out = tmp_path / "t.csv"
    run_configs(
        [{"scenario": "stationary-object", "planner": "idm", "seed": 0}],
        out,
        workers=1,
        episode_fn=FIX + "ok_episode",
        progress=False,
    )
    before = out.read_bytes()

    def full(fd, data):
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr("runners.sweeps.table._os_write", full)
    code = main(["run", "stationary-object", "--planner", "idm", "--seed", "1", "--out", str(out)])
    assert code == 2 and "No space left" in one_line(capsys)
    assert out.read_bytes() == before
