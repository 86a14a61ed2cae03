"""Issue 21, item 6: a scenario edited while a sweep runs. The content hash and key of a
row describe what its episode simulated: an episode whose files changed while it ran
gets a failure row (run again on resume); one that started after the edit is keyed by
the new content."""

import shutil
import time

import pytest
from repo_paths import REPO

from raqmdp.cosim.file_stamps import SETTLE_S
from runners.cli import main  # noqa: E402
from runners.sweeps.grid_file import episode_key  # noqa: E402
from runners.sweeps.scenarios import identify  # noqa: E402
from runners.sweeps.sweep import run_configs  # noqa: E402
from tests.sweep_fixtures import read_rows  # noqa: E402

EDIT = "tests.sweep_fixtures:edit_scenario_episode"
SEEDS = 5


def scenario(tmp_path):
    folder = tmp_path / "road"
    shutil.copytree(REPO / "sumo_scenarios" / "stationary-object", folder)
    return folder


def configs(folder):
    return [{"scenario": str(folder), "planner": "idm", "seed": s} for s in range(SEEDS)]


@pytest.mark.parametrize("edit_at", range(SEEDS))
def test_rows_describe_the_scenario_their_episode_simulated(tmp_path, monkeypatch, edit_at):
    edited_during_sweep(scenario(tmp_path), tmp_path, monkeypatch, edit_at)


def test_a_settled_scenario_the_worker_has_cached_is_still_seen_edited(tmp_path, monkeypatch):
    """Files older than SETTLE_S are cached by stamp in the worker (load and hash,
    raqmdp.cosim.file_stamps): the edit during the third episode still tells."""
    folder = scenario(tmp_path)
    time.sleep(SETTLE_S + 0.2)
    edited_during_sweep(folder, tmp_path, monkeypatch, 2)


def edited_during_sweep(folder, tmp_path, monkeypatch, edit_at):
    old = identify(folder).hash
    monkeypatch.setenv("EDIT_AT_SEED", str(edit_at))
    out = tmp_path / "t.csv"
    summary = run_configs(configs(folder), out, workers=1, episode_fn=EDIT, progress=False)
    new = identify(folder).hash
    assert new != old and summary.ran == SEEDS and summary.failed == 1
    rows = {int(r["seed"]): r for r in read_rows(out)}
    for seed, config in enumerate(configs(folder)):
        row = rows[seed]
        if seed < edit_at:
            assert (row["status"], row["scenario_hash"]) == ("ok", old)
            assert row["episode_key"] == episode_key(config, old)
        elif seed == edit_at:
            assert row["status"] == "error" and "changed during the episode" in row["error"]
            assert row["episode_key"] == episode_key(config, old)
        else:
            assert (row["status"], row["scenario_hash"]) == ("ok", new)
            assert row["episode_key"] == episode_key(config, new)
    monkeypatch.setenv("EDIT_AT_SEED", "-1")
    again = run_configs(configs(folder), out, workers=1, episode_fn=EDIT, progress=False)
    assert (again.skipped, again.ran) == (SEEDS - 1 - edit_at, edit_at + 1)


def test_a_scenario_edited_before_its_episodes_start_keys_them_by_the_new_content(tmp_path):
    folder = scenario(tmp_path)
    routes = folder / "stationary-object.rou.xml"

    def identify_then_edit(name):
        found = identify(name)
        routes.write_text(routes.read_text() + "<!-- edited -->\n")
        return found

    out = tmp_path / "t.csv"
    run_configs(
        configs(folder),
        out,
        workers=1,
        episode_fn="tests.sweep_fixtures:ok_episode",
        progress=False,
        check_scenario=identify_then_edit,
    )
    new = identify(folder).hash
    assert {r["scenario_hash"] for r in read_rows(out)} == {new}
    assert (
        run_configs(
            configs(folder),
            out,
            workers=1,
            progress=False,
            episode_fn="tests.sweep_fixtures:ok_episode",
        ).skipped
        == SEEDS
    )


def test_run_writes_no_row_for_a_scenario_edited_during_its_episode(tmp_path, monkeypatch, capsys):
    folder = scenario(tmp_path)
    routes = folder / "stationary-object.rou.xml"
    out = tmp_path / "t.csv"
    run_configs(
        configs(folder)[:1],
        out,
        workers=1,
        progress=False,
        episode_fn="tests.sweep_fixtures:ok_episode",
    )
    before = out.read_bytes()

    def edit_while_running(config, **kwargs):
        routes.write_text(routes.read_text() + "<!-- edited -->\n")
        return {}, []

    monkeypatch.setattr("runners.sweeps.episodes.run_episode", edit_while_running)
    code = main(["run", str(folder), "--planner", "idm", "--seed", "3", "--out", str(out)])
    err = capsys.readouterr().err
    assert code == 2 and "changed during the episode" in err and len(err.splitlines()) == 1
    assert out.read_bytes() == before
