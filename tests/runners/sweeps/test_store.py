"""The episode table under faults: foreign files, malformed lines, torn writes, deletion,
locks, full disks. Each test reproduces a defect of the first table (see docs/sweeps.md).
"""

import errno
import os
import subprocess
import sys
import time
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from repo_paths import REPO

from runners.cli import main  # noqa: E402
from runners.sweeps.sweep import main_sweep, run_configs  # noqa: E402
from runners.sweeps.table import EpisodeTable, TableError  # noqa: E402

FIX = "tests.sweep_fixtures:"


from tests.sweep_fixtures import read_rows  # noqa: E402


def configs(n, planner="idm"):
    return [{"scenario": "stationary-object", "planner": planner, "seed": s} for s in range(n)]


def grid(tmp_path, seeds=3, name="g.toml"):
    path = tmp_path / name
    path.write_text(f'scenario = "stationary-object"\nplanner = "idm"\nseeds = {seeds}\n')
    return path


def one_error_line(capsys):
    err = capsys.readouterr().err
    lines = [line for line in err.splitlines() if line.strip()]
    assert "Traceback" not in err and len(lines) == 1, err
    return lines[0]


# --- files that are not episode tables ------------------------------------------------

FOREIGN = b"name,score\nalice,10\nbob,20"


@pytest.mark.parametrize(
    "content",
    [FOREIGN, os.urandom(300), b"\xff\xfe\x00garbage\n", b"episode_key\n"],
    ids=["csv", "random", "binary", "bare-key"],
)
def test_a_foreign_file_is_refused_byte_identical_by_sweep(tmp_path, capsys, content):
    out = tmp_path / "my.csv"
    out.write_bytes(content)
    code = main_sweep(
        [
            str(grid(tmp_path)),
            "--out",
            str(out),
            "--episode-fn",
            FIX + "ok_episode",
            "--no-progress",
        ]
    )
    line = one_error_line(capsys)
    assert code == 2 and str(out) in line and "episode table" in line
    assert out.read_bytes() == content
    assert sorted(p.name for p in tmp_path.iterdir()) == ["g.toml", "my.csv"]


@pytest.mark.sumo
def test_a_foreign_file_is_refused_byte_identical_by_run(tmp_path, capsys):
    out = tmp_path / "my.csv"
    out.write_bytes(FOREIGN)
    code = main(["run", "stationary-object", "--planner", "idm", "--out", str(out)])
    line = one_error_line(capsys)
    assert code == 2 and str(out) in line and "not an episode table" in line
    assert out.read_bytes() == FOREIGN


def test_empty_and_missing_files_are_tables(tmp_path):
    empty = tmp_path / "empty.csv"
    empty.write_bytes(b"")
    for path in (empty, tmp_path / "new.csv"):
        summary = run_configs(
            configs(2), path, workers=1, episode_fn=FIX + "ok_episode", progress=False
        )
        assert summary.ran == 2 and len(read_rows(path)) == 2


# --- malformed and torn lines ---------------------------------------------------------


def test_a_stray_quote_in_the_middle_is_reported_and_nothing_changes(tmp_path):
    out = tmp_path / "t.csv"
    run_configs(configs(20), out, workers=1, episode_fn=FIX + "ok_episode", progress=False)
    lines = out.read_bytes().splitlines(keepends=True)
    lines[5] = lines[5].replace(b",ok,", b',"ok,', 1)
    out.write_bytes(b"".join(lines))
    before = out.read_bytes()
    with pytest.raises(TableError, match=r"t.csv: line 6 "):
        run_configs(configs(20), out, workers=1, episode_fn=FIX + "ok_episode", progress=False)
    assert out.read_bytes() == before


def test_a_torn_last_line_is_repaired_without_losing_a_complete_row(tmp_path):
    out = tmp_path / "t.csv"
    run_configs(configs(4), out, workers=1, episode_fn=FIX + "ok_episode", progress=False)
    data = out.read_bytes()
    # Only the final newline missing: the row is complete and is kept.
    out.write_bytes(data[:-1])
    with EpisodeTable.open(out) as table:
        assert len(table.keys) == 4
    assert out.read_bytes() == data
    # Half a row: removed, and the episode runs again; the other rows stay.
    last = data[: data.rstrip(b"\n").rfind(b"\n") + 1]
    out.write_bytes(data[: len(last) + 20])
    summary = run_configs(configs(4), out, workers=1, episode_fn=FIX + "ok_episode", progress=False)
    assert (summary.skipped, summary.ran) == (3, 1)
    rows = read_rows(out)
    assert len(rows) == 4 and len({r["episode_key"] for r in rows}) == 4


def test_a_complete_line_with_the_wrong_field_count_is_reported(tmp_path):
    out = tmp_path / "t.csv"
    run_configs(configs(3), out, workers=1, episode_fn=FIX + "ok_episode", progress=False)
    out.write_bytes(out.read_bytes() + b"a,b,c\n")
    before = out.read_bytes()
    with pytest.raises(TableError, match=r"line 5"):
        EpisodeTable.open(out)
    assert out.read_bytes() == before


# --- same file, locks, deletion -------------------------------------------------------


@pytest.mark.sumo
def test_trace_and_out_naming_one_file_is_refused(tmp_path, capsys):
    out = tmp_path / "t.csv"
    run_configs(configs(30), out, workers=1, episode_fn=FIX + "ok_episode", progress=False)
    before = out.read_bytes()
    link = tmp_path / "link.csv"
    link.symlink_to(out)
    for trace in (out, link):
        code = main(
            [
                "run",
                "stationary-object",
                "--planner",
                "idm",
                "--out",
                str(out),
                "--trace",
                str(trace),
            ]
        )
        line = one_error_line(capsys)
        assert code == 2 and "same file" in line
    assert out.read_bytes() == before


def test_a_symlink_to_a_locked_table_is_locked(tmp_path):
    out = tmp_path / "t.csv"
    link = tmp_path / "link.csv"
    link.symlink_to(out)
    with EpisodeTable.open(out):
        with pytest.raises(TableError, match="another"):
            EpisodeTable.open(link)


def test_a_deleted_table_stays_locked_and_is_recreated_with_the_sweeps_rows(tmp_path):
    out = tmp_path / "t.csv"
    with EpisodeTable.open(out) as table:
        table.append({"episode_key": "a", "status": "ok", "scenario": "s"})
        out.unlink()
        with pytest.raises(TableError, match="another"):
            EpisodeTable.open(out)
        table.append({"episode_key": "b", "status": "ok", "scenario": "s"})
    assert [r["episode_key"] for r in read_rows(out)] == ["a", "b"]


DRIVER = """
import sys
from runners.sweeps.sweep import main_sweep
sys.exit(main_sweep([{grid!r}, "--out", {out!r}, "--workers", "1", "--no-progress",
                     "--episode-fn", "tests.sweep_fixtures:slow_episode"]))
"""


def test_deleting_the_table_mid_sweep_loses_no_row_and_keeps_the_lock(tmp_path):
    g = tmp_path / "g.toml"
    g.write_text('scenario = "stationary-object"\nplanner = "idm"\nseeds = 8\n')
    out = tmp_path / "t.csv"
    env = {**os.environ, "PYTHONPATH": str(REPO)}
    proc = subprocess.Popen(
        [sys.executable, "-c", DRIVER.format(grid=str(g), out=str(out))],
        cwd=REPO,
        env=env,
        stderr=subprocess.PIPE,
        text=True,
    )
    deadline = time.monotonic() + 30
    while not (out.exists() and len(out.read_bytes().splitlines()) >= 3):
        assert time.monotonic() < deadline and proc.poll() is None
        time.sleep(0.05)
    out.unlink()
    second = main_sweep(
        [str(g), "--out", str(out), "--no-progress", "--episode-fn", FIX + "ok_episode"]
    )
    assert second == 2
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 0 and "deleted" in err
    rows = read_rows(out)
    assert sorted(int(r["seed"]) for r in rows) == list(range(8))


# --- bad outputs ----------------------------------------------------------------------


def test_directory_and_read_only_outputs_exit_2(tmp_path, capsys):
    g = grid(tmp_path)
    args = ["--episode-fn", FIX + "ok_episode", "--no-progress"]
    assert main_sweep([str(g), "--out", str(tmp_path), *args]) == 2
    assert "directory" in one_error_line(capsys)
    ro = tmp_path / "ro.csv"
    run_configs(configs(1), ro, workers=1, episode_fn=FIX + "ok_episode", progress=False)
    ro.chmod(0o444)
    try:
        if os.access(ro, os.W_OK):
            pytest.skip("running as root: a read-only file is writable")
        assert main_sweep([str(g), "--out", str(ro), *args]) == 2
        assert str(ro) in one_error_line(capsys)
    finally:
        ro.chmod(0o644)


def test_disk_full_stops_cleanly_and_keeps_the_complete_rows(tmp_path, monkeypatch, capsys):
    out = tmp_path / "t.csv"
    run_configs(configs(2), out, workers=1, episode_fn=FIX + "ok_episode", progress=False)
    before = out.read_bytes()
    real_write = os.write

    def full(fd, data):
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr("runners.sweeps.table._os_write", full)
    with pytest.raises(TableError, match=r"t.csv: cannot write: No space left"):
        run_configs(configs(4), out, workers=1, episode_fn=FIX + "ok_episode", progress=False)
    assert out.read_bytes() == before
    fresh = tmp_path / "fresh.csv"
    code = main_sweep(
        [
            str(grid(tmp_path)),
            "--out",
            str(fresh),
            "--workers",
            "1",
            "--no-progress",
            "--episode-fn",
            FIX + "ok_episode",
        ]
    )
    line = one_error_line(capsys)
    assert code == 2 and "No space left" in line and str(fresh) in line
    assert not fresh.exists() and not Path(f"{fresh}.lock").exists()  # nothing left behind
    monkeypatch.setattr("runners.sweeps.table._os_write", real_write)
    assert (
        run_configs(configs(4), out, workers=1, episode_fn=FIX + "ok_episode", progress=False).ran
        == 2
    )


def test_an_immutable_table_exits_2_untouched(tmp_path, monkeypatch, capsys):
    out = tmp_path / "t.csv"
    run_configs(configs(1), out, workers=1, episode_fn=FIX + "ok_episode", progress=False)
    before = out.read_bytes()
    real_open = os.open

    def immutable(path, flags, *args):
        if str(path) == str(out) and flags & (os.O_RDWR | os.O_WRONLY):
            raise PermissionError(errno.EPERM, "Operation not permitted")
        return real_open(path, flags, *args)

    monkeypatch.setattr(os, "open", immutable)
    code = main_sweep(
        [
            str(grid(tmp_path)),
            "--out",
            str(out),
            "--no-progress",
            "--episode-fn",
            FIX + "ok_episode",
        ]
    )
    assert code == 2 and "Operation not permitted" in one_error_line(capsys)
    assert out.read_bytes() == before


def test_a_line_that_is_not_utf8_in_the_middle_is_reported(tmp_path):
    out = tmp_path / "t.csv"
    run_configs(configs(3), out, workers=1, episode_fn=FIX + "ok_episode", progress=False)
    lines = out.read_bytes().splitlines(keepends=True)
    lines[2] = lines[2].replace(b",ok,", b",\xff\xfe,", 1)
    out.write_bytes(b"".join(lines))
    before = out.read_bytes()
    with pytest.raises(TableError, match="line 3 is malformed"):
        EpisodeTable.open(out)
    assert out.read_bytes() == before


@settings(max_examples=60, deadline=None)
@given(position=st.floats(0, 1), byte=st.sampled_from(b'",\n\r\x00\xff a"'))
def test_damage_before_the_last_line_never_changes_the_file(tmp_path_factory, position, byte):
    """Whatever one byte of a complete table becomes, opening it either refuses (exit 2)
    or reads it, and never deletes or rewrites a byte of it."""
    out = tmp_path_factory.mktemp("damage") / "t.csv"
    with EpisodeTable.open(out) as table:
        for i in range(5):
            table.append(
                {
                    "episode_key": f"k{i}",
                    "status": "ok",
                    "scenario": "s",
                    "planner": "idm",
                    "seed": i,
                }
            )
    data = bytearray(out.read_bytes())
    at = int(position * (len(data) - 2))  # never the final newline
    data[at] = byte
    out.write_bytes(bytes(data))
    try:
        EpisodeTable.open(out).close()
    except TableError:
        pass
    assert out.read_bytes() == bytes(data)
