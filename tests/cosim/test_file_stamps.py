"""The process caches of scenarios and their hashes (raqmdp.cosim.file_stamps): a value
comes back only while every file it was read from keeps its stamp, and files that changed
in the last SETTLE_S are never cached."""

from __future__ import annotations

import os
import shutil
import time
from pathlib import Path

import pytest
from repo_paths import LIBRARY

from raqmdp.cosim import file_stamps
from raqmdp.cosim.file_stamps import SETTLE_S, StampedCache, settled, stamps
from raqmdp.cosim.net import net_of
from raqmdp.cosim.scenario import load_scenario
from runners.sweeps.scenarios import identify

TICK_S = 0.05  # longer than the kernel's coarse file-time tick


@pytest.fixture
def settle_now(monkeypatch):
    """Files count as settled at once (the tests' files are all just written)."""
    monkeypatch.setattr(file_stamps, "SETTLE_S", 0.0)


def _copy(tmp_path: Path, name: str = "stationary-object") -> Path:
    folder = tmp_path / name
    shutil.copytree(LIBRARY / name, folder)
    return folder


def _append(path: Path, text: str) -> None:
    time.sleep(TICK_S)  # a change in a later tick: a real edit
    with path.open("a") as handle:
        handle.write(text)


def test_any_write_changes_the_stamp_even_keeping_size_and_modification_time(tmp_path):
    path = tmp_path / "f.xml"
    path.write_text("<a/>")
    first = stamps([path])
    st = path.stat()
    time.sleep(TICK_S)
    path.write_text("<b/>")  # same size
    os.utime(path, ns=(st.st_atime_ns, st.st_mtime_ns))  # modification time set back
    again = stamps([path])
    assert again != first and again[0][3] == first[0][3]  # the change time tells
    assert stamps([tmp_path / "missing"]) == ((str(tmp_path / "missing"), None),)


def test_recent_or_missing_files_are_not_settled(tmp_path):
    path = tmp_path / "f.xml"
    path.write_text("<a/>")
    stamp = stamps([path])
    assert not settled(stamp)
    assert settled(stamp, now_ns=time.time_ns() + int((SETTLE_S + 1) * 1e9))
    assert not settled(stamps([tmp_path / "missing"]), now_ns=time.time_ns() + 10**12)


def test_a_cache_keeps_a_value_only_while_its_files_are_unchanged(tmp_path, settle_now):
    path = tmp_path / "f.xml"
    path.write_text("<a/>")
    cache = StampedCache()
    before = stamps([path])
    cache.put("k", [path], before, "value")
    assert cache.get("k") == "value"
    _append(path, "\n")
    assert cache.get("k") is None and cache.get("k") is None
    changed_during_read = stamps([path])
    _append(path, "\n")
    cache.put("k", [path], changed_during_read, "stale")
    assert cache.get("k") is None


def test_unsettled_scenarios_are_read_every_time(tmp_path):
    folder = _copy(tmp_path)
    assert load_scenario(folder) is not load_scenario(folder)


def test_a_settled_scenario_is_loaded_once_until_a_file_changes(tmp_path, settle_now):
    folder = _copy(tmp_path)
    first = load_scenario(folder)
    assert load_scenario(folder) is first and load_scenario(str(folder) + "/") is first
    toml = folder / "scenario.toml"
    time.sleep(TICK_S)
    toml.write_text(toml.read_text().replace("max_time_s = 60.0", "max_time_s = 33.0", 1))
    edited = load_scenario(folder)
    assert edited is not first and edited.episode.max_time_s == 33.0
    assert load_scenario(folder) is edited
    _append(folder / "notes.txt", "a new file in the folder\n")
    assert load_scenario(folder) is not edited


def test_a_settled_scenario_hash_follows_every_edit(tmp_path, settle_now):
    folder = _copy(tmp_path)
    first = identify(folder)
    assert identify(folder) is first
    _append(folder / "stationary-object.rou.xml", "<!-- edited -->\n")
    edited = identify(folder)
    assert edited.hash != first.hash and identify(folder) is edited
    (folder / "stationary-object.rou.xml").unlink()
    with pytest.raises(ValueError):
        identify(folder)


def test_a_settled_plain_source_scenario_is_rebuilt_when_a_source_changes(
    tmp_path, settle_now, monkeypatch
):
    monkeypatch.setenv("RAQMDP_CACHE_DIR", str(tmp_path / "cache"))  # its own builds
    folder = _copy(tmp_path, "hazard-curve")
    first = load_scenario(folder)
    assert load_scenario(folder) is first
    edges = next(folder.glob("*.edg.xml"))
    time.sleep(TICK_S)
    edges.write_text(edges.read_text() + "<!-- edited -->\n")
    rebuilt = load_scenario(folder)
    assert rebuilt is not first and rebuilt.net != first.net  # netconvert ran on the new source
    assert load_scenario(folder) is rebuilt
    rebuilt.net.unlink()  # a file the scenario names (in the cache) is gone: built again
    again = load_scenario(folder)
    assert again is not rebuilt and again.net.is_file()


def test_net_of_reads_an_edited_net_again_even_with_its_size_and_modification_time(
    tmp_path, settle_now
):
    """net_of keeps a net while its file keeps its whole stamp: a same-size rewrite with
    the modification time set back (what a cache keyed on size and mtime missed) is read
    again."""
    (path,) = _copy(tmp_path).glob("*.net.xml")
    first = net_of(path)
    assert net_of(path) is first  # settled, unchanged: the cached net
    st = path.stat()
    time.sleep(TICK_S)
    text = path.read_text()
    path.write_text(text.replace('shape="0.00,-4.80 ', 'shape="0.00,-5.80 ', 1))  # same size
    os.utime(path, ns=(st.st_atime_ns, st.st_mtime_ns))
    assert path.stat().st_size == st.st_size
    again = net_of(path)
    assert again is not first
    assert first.lanes["main_0"].shape[0][1] == -4.8
    assert again.lanes["main_0"].shape[0][1] == -5.8


def test_net_of_does_not_keep_a_net_that_has_not_settled(tmp_path):
    (path,) = _copy(tmp_path).glob("*.net.xml")
    assert net_of(path) is not net_of(path)  # just copied: read each time
