"""Sweeps: grid parsing, the resumable table, isolation of bad episodes, executors.

Episodes are fakes from tests/sweep_fixtures.py, each run in its own process as a real
episode would be.
"""

import csv
import io
import os
import signal
import subprocess
import sys
import textwrap
import time

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from repo_paths import REPO

from runners.sweeps.grid_file import GridError, episode_key, load_grid, parse_grid  # noqa: E402
from runners.sweeps.progress import Progress  # noqa: E402
from runners.sweeps.scenarios import identify  # noqa: E402
from runners.sweeps.sweep import main_sweep, run_configs, run_sweep  # noqa: E402
from runners.sweeps.table import PROVENANCE_COLUMNS, EpisodeTable, TableError, provenance  # noqa: E402

FIX = "tests.sweep_fixtures:"
GRIDS = REPO / "runners" / "grids"
VOLATILE = set(PROVENANCE_COLUMNS) | {"row_crc32"}  # git_dirty may change while the suite runs


def key_of(config):
    """The episode key a sweep gives `config`: its scenario's content stands for its name."""
    return episode_key(config, identify(config["scenario"]).hash)


def read_rows(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def by_key(rows):
    return {r["episode_key"]: {k: v for k, v in r.items() if k not in VOLATILE} for r in rows}


def write_grid(tmp_path, text, name="grid.toml"):
    path = tmp_path / name
    path.write_text(textwrap.dedent(text))
    return path


SMALL = """
    scenario = "stationary-object"
    planner = ["ra-qmdp", "mcts-p1"]
    sensor_range_m = [55, 75]
    seeds = 3
"""


# --- grids -----------------------------------------------------------------------------


def test_example_grids_load():
    sizes = {p.name: len(load_grid(p)) for p in GRIDS.glob("*.toml")}
    assert sizes == {
        "example.toml": 12,
        "exp1_range.toml": 300,
        "exp1_alpha.toml": 20,
        "exp1_epsilon.toml": 30,
        "exp1_width.toml": 60,
        "exp2_mc.toml": 150,
        "exp2_offset.toml": 180,
        "exp3_object.toml": 240,
        "exp3_highway.toml": 80,
        "exp3_ramp.toml": 40,
        "exp2_intention.toml": 900,
        "exp3_ramp_yield.toml": 150,
        "exp2_curved_ramp.toml": 150,
        "exp4_cut_out.toml": 500,
        "exp4_cut_out_near.toml": 500,
        "exp4_curve.toml": 500,
        "exp4_merge_late.toml": 400,
        "exp4_dense_trucks.toml": 500,
        # issue 20 (docs/results_notes.md)
        "issue20_exp2.toml": 900,
        "issue20_exp2_terminal.toml": 450,
        "issue20_exp2_dominated.toml": 300,
        "issue20_exp2_geometry.toml": 180,
        "issue20_exp2_geometry_dominated.toml": 90,
        "issue20_exp1_terminal.toml": 300,
        "issue20_table1_terminal.toml": 240,
        "issue20_table1_dominated.toml": 30,
        "issue20_table1_mean.toml": 120,
        "issue20_epsilon.toml": 60,
        "issue20_dense_terminal.toml": 10,
        "issue20_exp2_geometry_risk.toml": 180,
    }


def test_the_experiments_come_from_the_grid_files():
    # One source: raqmdp reproduce's experiment episodes are the grid files' (seeds and
    # --quick lists replaced), so a grid file swept by hand gives the same episode keys.
    from runners.paper import exp1, exp2
    from runners.sweeps.grid_file import episode_key

    by_hand = {episode_key(c) for name in exp1.GRIDS for c in load_grid(GRIDS / name).configs()}
    assert {episode_key(c) for c in exp1.configs(10, quick=False)} == by_hand
    mc = {
        episode_key(c)
        for name in ("exp2_mc.toml", "exp2_offset.toml")
        for c in load_grid(GRIDS / name).configs()
    }
    assert {episode_key(c) for c in exp2.configs(list(range(50)), 10, quick=False)} == mc


def test_grid_expansion_is_a_deterministic_cross_product(tmp_path):
    grid = load_grid(write_grid(tmp_path, SMALL))
    configs = grid.configs()
    assert len(configs) == len(grid) == 12
    assert configs[0] == {
        "scenario": "stationary-object",
        "planner": "ra-qmdp",
        "sensor_range_m": 55.0,
        "seed": 0,
    }
    assert [c["seed"] for c in configs[:4]] == [0, 1, 2, 0]  # seed innermost
    assert configs == load_grid(write_grid(tmp_path, SMALL, "again.toml")).configs()
    assert len({episode_key(c) for c in configs}) == 12
    assert grid.timeout_s == 600.0


def test_explicit_seed_list_and_timeout(tmp_path):
    grid = load_grid(
        write_grid(
            tmp_path,
            """
        scenario = "s"
        planner = "idm"
        seeds = [4, 9]
        timeout_s = 5
    """,
        )
    )
    assert [c["seed"] for c in grid.configs()] == [4, 9]
    assert grid.timeout_s == 5.0


def test_episode_key_is_canonical():
    base = {"scenario": "s", "planner": "ra-qmdp", "seed": 1, "alpha": 0, "queries": 20000.0}
    same = {"queries": 20000, "alpha": 0.0, "seed": 1, "planner": "ra-qmdp", "scenario": "s"}
    assert episode_key(base) == episode_key(same)
    assert len(episode_key(base)) == 16
    assert episode_key(base) != episode_key({**base, "seed": 2})


@pytest.mark.parametrize(
    "line, key, allowed",
    [
        ("alpah = 0.1", "alpah", "sensor_range_m"),
        ('alpha = "high"', "alpha", "a number in [0, 1e+06]"),
        ("epsilon = [0.5, 1.5]", "epsilon", "[0, 1]"),
        ("sensor_range_m = []", "sensor_range_m", "a number in (0, 10000]"),
        ("sensor_range_m = [0]", "sensor_range_m", "a number in (0, 10000]"),
        ("queries = 2.5", "queries", "an integer in [1, 10000000]"),
        ("queries = 20000000", "queries", "an integer in [1, 10000000]"),
        ("depth = true", "depth", "an integer in [1, 64]"),
        ("depth = 65", "depth", "an integer in [1, 64]"),
        ("alpha = [0.01, 0.010]", "alpha", "distinct"),
        ("timeout_s = -1", "timeout_s", "> 0"),
        ("[fixed]\nalpha = 1", "fixed", "allowed keys"),
    ],
)
def test_invalid_grid_is_refused_naming_file_key_and_allowed(tmp_path, line, key, allowed):
    path = write_grid(tmp_path, 'scenario = "s"\nplanner = "ra-qmdp"\nseeds = 2\n' + line)
    with pytest.raises(GridError) as info:
        load_grid(path)
    message = str(info.value)
    assert str(path) in message and f"'{key}'" in message and allowed in message


def test_unknown_planner_and_bad_seeds_are_refused(tmp_path):
    with pytest.raises(GridError, match=r"'planner'.*unknown planner.*mcts-genie"):
        parse_grid({"scenario": "s", "planner": ["ra-qmdp", "mcts-p2"], "seeds": 1}, "g.toml")
    with pytest.raises(GridError, match=r"g.toml: key 'seeds'.*count"):
        parse_grid({"scenario": "s", "planner": "idm", "seeds": 0}, "g.toml")
    with pytest.raises(GridError, match=r"key 'seeds'.*integer in \[0, "):
        parse_grid({"scenario": "s", "planner": "idm", "seeds": [-1]}, "g.toml")
    with pytest.raises(GridError, match=r"key 'scenario' is required"):
        parse_grid({"planner": "idm", "seeds": 1}, "g.toml")


def test_bad_grid_file_exits_2_without_traceback(tmp_path, capsys):
    path = write_grid(tmp_path, 'scenario = "s"\nplanner = "ra-qmdp"\nseeds = 2\nepsilon = 2\n')
    code = main_sweep(
        [str(path), "--out", str(tmp_path / "t.csv"), "--episode-fn", FIX + "ok_episode"]
    )
    err = capsys.readouterr().err
    assert code == 2 and "'epsilon'" in err and str(path) in err and "Traceback" not in err
    assert not (tmp_path / "t.csv").exists()
    assert main_sweep([str(tmp_path / "missing.toml"), "--out", "x.csv"]) == 2
    assert "cannot read grid file" in capsys.readouterr().err


def test_unknown_scenario_is_refused_before_running(tmp_path, capsys):
    pytest.importorskip("raqmdp.cosim.scenario")
    path = write_grid(
        tmp_path, 'scenario = ["stationary-object", "no-such-road"]\nplanner = "idm"\nseeds = 1\n'
    )
    code = main_sweep(
        [str(path), "--out", str(tmp_path / "t.csv"), "--episode-fn", FIX + "ok_episode"]
    )
    err = capsys.readouterr().err
    assert code == 2 and "'scenario'" in err and "no-such-road" in err
    assert not (tmp_path / "t.csv").exists()


def test_unknown_episode_module_is_refused_before_running(tmp_path):
    with pytest.raises(ValueError, match="not found"):
        run_sweep(write_grid(tmp_path, SMALL), tmp_path / "t.csv", episode_fn="nope.mod:run")


# --- table -----------------------------------------------------------------------------


def test_torn_last_line_is_repaired_on_resume(tmp_path):
    grid = write_grid(tmp_path, SMALL)
    out = tmp_path / "t.csv"
    run_sweep(grid, out, workers=2, episode_fn=FIX + "ok_episode", progress=False)
    full = read_rows(out)
    lines = out.read_bytes().splitlines(keepends=True)
    # Keep 7 rows, a half-written 8th line (no newline) after them.
    out.write_bytes(b"".join(lines[:8]) + lines[8][: len(lines[8]) // 2])
    summary = run_sweep(grid, out, workers=2, episode_fn=FIX + "ok_episode", progress=False)
    assert (summary.skipped, summary.ran) == (7, 5)
    assert by_key(read_rows(out)) == by_key(full)
    # A complete line with the wrong field count is not torn: refused, nothing changes.
    lines = out.read_bytes().splitlines(keepends=True)
    out.write_bytes(b"".join(lines[:-1]) + b"a,b,c\n")
    before = out.read_bytes()
    with pytest.raises(TableError, match="line 13 is malformed"):
        EpisodeTable.open(out)
    assert out.read_bytes() == before


@settings(max_examples=60, deadline=None)
@given(texts=st.lists(st.text(max_size=12), min_size=1, max_size=6), cut=st.floats(0, 1))
def test_any_cut_of_the_table_keeps_exactly_the_complete_rows(tmp_path_factory, texts, cut):
    out = tmp_path_factory.mktemp("cut") / "t.csv"
    with EpisodeTable.open(out) as table:
        for i, text in enumerate(texts):
            table.append({"episode_key": f"k{i}", "status": "ok", "error": text})
    data = out.read_bytes()
    ends = [i + 1 for i, byte in enumerate(data) if byte == ord("\n")]
    assert len(ends) == len(texts) + 1  # one physical line per row, whatever the text
    size = max(int(cut * len(data)), ends[0])  # the header goes out with the first row
    out.write_bytes(data[:size])
    with EpisodeTable.open(out) as table:
        # A row is complete once all its bytes are there, even without its newline.
        complete = sum(1 for end in ends[1:] if end - 1 <= size)
        assert table.keys == {f"k{i}" for i in range(complete)}
    kept = max(e for e in ends if e - 1 <= size)
    assert out.read_bytes() == data[:kept]


def test_table_header_is_fixed_by_the_first_row(tmp_path, caplog):
    out = tmp_path / "t.csv"
    with EpisodeTable.open(out) as table:
        table.append({"episode_key": "a", "status": "ok", "extra1": 1, "error": "x\ny"})
        table.append({"episode_key": "b", "status": "ok", "extra2": 2})
    rows = read_rows(out)
    assert "extra1" in rows[0] and "extra2" not in rows[0]
    assert rows[0]["error"] == "x y" and rows[1]["extra1"] == ""
    assert "extra2" in caplog.text
    with pytest.raises(Exception, match="another sweep"):
        with EpisodeTable.open(out), EpisodeTable.open(out):
            pass


def test_provenance_never_fails():
    info = provenance()
    assert info["raqmdp_version"] and set(info) >= {"git_sha", "git_dirty", "numpy_version"}


def test_progress_plain_lines_and_tty_redraw():
    clock = iter(range(1000)).__next__
    plain = io.StringIO()
    bar = Progress(4, skipped=1, stream=plain, line_every_s=2, clock=clock)
    for status in ("ok", "error", "ok", "ok"):
        bar.update(status)
    bar.close()
    lines = plain.getvalue().splitlines()
    assert lines[-1].startswith("sweep: 4/4 episodes (1 already in table), 1 failed")
    assert 1 <= len(lines) <= 4 and "\r" not in plain.getvalue()

    class Tty(io.StringIO):
        def isatty(self):
            return True

    tty = Tty()
    bar = Progress(2, stream=tty, redraw_s=0, clock=iter(range(1000)).__next__)
    bar.update("ok")
    bar.close()
    assert tty.getvalue().startswith("\r") and tty.getvalue().endswith("\n")
    assert "ETA" in tty.getvalue()


# --- isolation -------------------------------------------------------------------------


def one_planner(tmp_path, extra=""):
    return write_grid(
        tmp_path, 'scenario = "stationary-object"\nplanner = "ra-qmdp"\nseeds = 3\n' + extra
    )


def statuses(path):
    return {int(r["seed"]): r for r in read_rows(path)}


def test_segfault_yields_a_killed_row_and_the_others_complete(tmp_path):
    out = tmp_path / "t.csv"
    summary = run_sweep(
        one_planner(tmp_path), out, workers=2, episode_fn=FIX + "segfault_on_seed_1", progress=False
    )
    rows = statuses(out)
    assert (summary.ran, summary.failed) == (3, 1)
    assert rows[1]["status"] == "killed" and "SIGSEGV" in rows[1]["error"]
    assert rows[1]["episode_key"] and rows[1]["planner"] == "ra-qmdp"
    assert rows[1]["queries"] == ""  # not given and not reported
    assert rows[0]["status"] == rows[2]["status"] == "ok"
    assert rows[0]["queries"] == "20000"  # reported by the episode


def test_crash_after_non_utf8_output_is_still_a_killed_row(tmp_path):
    out = tmp_path / "t.csv"
    run_configs(
        [{"scenario": "stationary-object", "planner": "idm", "seed": 0}],
        out,
        workers=1,
        episode_fn=FIX + "bad_bytes_then_segfault",
        progress=False,
    )
    assert read_rows(out)[0]["status"] == "killed"


def test_hung_episode_yields_a_timeout_row(tmp_path):
    out = tmp_path / "t.csv"
    start = time.monotonic()
    run_sweep(
        one_planner(tmp_path, "timeout_s = 1.5"),
        out,
        workers=2,
        episode_fn=FIX + "hang_on_seed_1",
        progress=False,
    )
    rows = statuses(out)
    assert time.monotonic() - start < 10
    assert rows[1]["status"] == "timeout" and "timeout_s=1.5" in rows[1]["error"]
    assert rows[0]["status"] == rows[2]["status"] == "ok"


def test_exception_yields_an_error_row_with_the_message(tmp_path):
    out = tmp_path / "t.csv"
    run_sweep(
        one_planner(tmp_path), out, workers=2, episode_fn=FIX + "raise_on_seed_1", progress=False
    )
    rows = statuses(out)
    assert rows[1]["status"] == "error"
    assert rows[1]["error"] == "RuntimeError: planner produced NaN second line"
    assert rows[0]["status"] == "ok"
    assert rows[0]["fake_extra_column"] == "x"  # an ok row fixed the header


def test_failures_first_do_not_cripple_the_header(tmp_path):
    out = tmp_path / "t.csv"
    configs = [{"scenario": "stationary-object", "planner": "idm", "seed": s} for s in range(2)]
    summary = run_configs(configs, out, workers=1, episode_fn=FIX + "raise_always", progress=False)
    assert (summary.ran, summary.failed) == (2, 2)
    assert {r["status"] for r in read_rows(out)} == {"error"}
    out2 = tmp_path / "t2.csv"
    run_configs(configs, out2, workers=1, episode_fn=FIX + "not_a_dict", progress=False)
    assert "not a dict" in read_rows(out2)[0]["error"]


def test_episode_stdout_chatter_does_not_spoil_the_result(tmp_path):
    out = tmp_path / "t.csv"
    run_configs(
        [{"scenario": "stationary-object", "planner": "idm", "seed": 0}],
        out,
        workers=1,
        episode_fn=FIX + "noisy_ok_episode",
        progress=False,
    )
    assert read_rows(out)[0]["status"] == "ok"


def test_one_and_two_workers_give_identical_rows(tmp_path):
    grid = write_grid(tmp_path, SMALL)
    run_sweep(grid, tmp_path / "one.csv", workers=1, episode_fn=FIX + "ok_episode", progress=False)
    run_sweep(grid, tmp_path / "two.csv", workers=2, episode_fn=FIX + "ok_episode", progress=False)
    one, two = read_rows(tmp_path / "one.csv"), read_rows(tmp_path / "two.csv")
    assert len(one) == 12 and by_key(one) == by_key(two)
    assert set(by_key(one)) == {key_of(c) for c in load_grid(grid).configs()}


# --- interrupts ------------------------------------------------------------------------

DRIVER = """
import sys
from runners.sweeps.sweep import main_sweep
sys.exit(main_sweep([{grid!r}, "--out", {out!r}, "--workers", "2",
                     "--episode-fn", "tests.sweep_fixtures:{episode}"]))
"""


def start_driver(grid, out, pid_dir, episode="slow_episode"):
    code = DRIVER.format(grid=str(grid), out=str(out), episode=episode)
    env = {**os.environ, "PYTHONPATH": str(REPO), "SWEEP_PID_DIR": str(pid_dir)}
    return subprocess.Popen(
        [sys.executable, "-c", code], cwd=REPO, env=env, stderr=subprocess.PIPE, text=True
    )


def wait_for_rows(out, n, proc, limit_s=30):
    deadline = time.monotonic() + limit_s
    while time.monotonic() < deadline:
        if out.exists() and len(out.read_bytes().splitlines()) > n:
            return
        assert proc.poll() is None, "driver ended before it was stopped"
        time.sleep(0.05)
    raise AssertionError("no rows appeared")


@pytest.mark.slow
@pytest.mark.parametrize(
    "signum", [signal.SIGKILL, signal.SIGTERM, signal.SIGINT], ids=["SIGKILL", "SIGTERM", "SIGINT"]
)
def test_killed_sweep_resumes_with_exactly_one_row_per_point(tmp_path, signum):
    grid = write_grid(tmp_path, SMALL)
    out = tmp_path / "t.csv"
    pid_dir = tmp_path / "pids"
    pid_dir.mkdir()
    proc = start_driver(grid, out, pid_dir)
    wait_for_rows(out, 3, proc)
    proc.send_signal(signum)
    _, err = proc.communicate(timeout=30)
    if signum == signal.SIGKILL:
        assert proc.returncode == -signal.SIGKILL
    else:
        assert proc.returncode == 128 + signum
        assert "resumable" in err and "Traceback" not in err
    partial = len(read_rows(out))
    assert 3 <= partial < 12
    summary = run_sweep(grid, out, workers=2, episode_fn=FIX + "slow_episode", progress=False)
    rows = read_rows(out)
    keys = [r["episode_key"] for r in rows]
    assert len(keys) == len(set(keys)) == 12
    assert set(keys) == {key_of(c) for c in load_grid(grid).configs()}
    assert summary.skipped == partial and summary.ran == 12 - partial
    assert {r["status"] for r in rows} == {"ok"}


def test_interrupt_kills_running_episodes_and_writes_no_row_for_them(tmp_path):
    grid = write_grid(tmp_path, SMALL)
    out = tmp_path / "t.csv"
    pid_dir = tmp_path / "pids"
    pid_dir.mkdir()
    proc = start_driver(grid, out, pid_dir, episode="hang_leaving_pid")
    deadline = time.monotonic() + 20
    while len(list(pid_dir.iterdir())) < 2 and time.monotonic() < deadline:
        time.sleep(0.05)
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=10)
    assert proc.returncode == 128 + signal.SIGTERM and "resumable" in err
    pids = [int(p.name) for p in pid_dir.iterdir()]
    assert len(pids) == 2
    for pid in pids:
        with pytest.raises(ProcessLookupError):
            os.kill(pid, 0)
    assert not out.exists() or read_rows(out) == []


# --- Dask ------------------------------------------------------------------------------


@pytest.mark.slow
def test_dask_cluster_gives_the_same_rows(tmp_path):
    distributed = pytest.importorskip("distributed")
    grid = write_grid(tmp_path, SMALL)
    run_sweep(
        grid,
        tmp_path / "local.csv",
        workers=2,
        episode_fn=FIX + "segfault_on_seed_1",
        progress=False,
    )
    with distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1", dashboard_address=None
    ) as cluster:
        summary = run_sweep(
            grid,
            tmp_path / "dask.csv",
            scheduler=cluster.scheduler_address,
            episode_fn=FIX + "segfault_on_seed_1",
            progress=False,
        )
    assert (summary.ran, summary.failed) == (12, 4)
    assert by_key(read_rows(tmp_path / "dask.csv")) == by_key(read_rows(tmp_path / "local.csv"))


def test_missing_scheduler_is_reported(tmp_path, capsys):
    dask = pytest.importorskip("dask")
    pytest.importorskip("distributed")
    with dask.config.set({"distributed.comm.timeouts.connect": "1s"}):
        code = main_sweep(
            [
                str(write_grid(tmp_path, SMALL)),
                "--out",
                str(tmp_path / "t.csv"),
                "--scheduler",
                "tcp://127.0.0.1:1",
                "--episode-fn",
                FIX + "ok_episode",
                "--no-progress",
            ]
        )
    assert code == 2 and "cannot reach Dask scheduler" in capsys.readouterr().err


def test_progress_in_a_log_writes_a_line_per_tenth_with_its_label():
    plain = io.StringIO()
    bar = Progress(
        20, stream=plain, line_every_s=1e9, clock=iter(range(1000)).__next__, label="exp1"
    )
    for _ in range(20):
        bar.update("ok")
    bar.close()
    lines = plain.getvalue().splitlines()
    assert len(lines) == 10  # 2/20, 4/20, ... 18/20, and the final 20/20
    assert lines[0].startswith("exp1: 2/20 episodes, 0 failed") and "/min, ETA" in lines[0]
    assert lines[-1].startswith("exp1: 20/20 episodes")
    quiet = io.StringIO()
    bar = Progress(5, stream=quiet, enabled=False, line_every_s=0)
    bar.update("ok")
    bar.close()
    assert quiet.getvalue() == ""
