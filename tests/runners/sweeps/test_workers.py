"""Warm worker processes: many episodes per process, the same rows as fresh processes,
and a dead or hung worker replaced by a fresh one."""

import csv

import pytest

from runners.sweeps.sweep import run_configs  # noqa: E402
from runners.sweeps.table import PROVENANCE_COLUMNS  # noqa: E402

FIX = "tests.sweep_fixtures:"
# Columns that may differ between runs of one episode: timing and where/when it ran.
VOLATILE = set(PROVENANCE_COLUMNS) | {"decision_ms_median", "decision_ms_max", "row_crc32"}


def read_rows(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def by_key(rows):
    return {r["episode_key"]: {k: v for k, v in r.items() if k not in VOLATILE} for r in rows}


def configs(n, **extra):
    return [
        {"scenario": "stationary-object", "planner": "idm", "seed": s, **extra} for s in range(n)
    ]


def pids(path):
    return [int(r["worker_pid"]) for r in read_rows(path)]


def test_one_warm_worker_runs_every_episode(tmp_path):
    out = tmp_path / "t.csv"
    run_configs(configs(4), out, workers=1, episode_fn=FIX + "pid_episode", progress=False)
    assert len(set(pids(out))) == 1


def test_one_episode_per_process_gives_fresh_processes_and_the_same_rows(tmp_path):
    run_configs(
        configs(4), tmp_path / "warm.csv", workers=1, episode_fn=FIX + "pid_episode", progress=False
    )
    run_configs(
        configs(4),
        tmp_path / "fresh.csv",
        workers=1,
        episode_fn=FIX + "pid_episode",
        progress=False,
        episodes_per_process=1,
    )
    assert len(set(pids(tmp_path / "fresh.csv"))) == 4

    def strip(rows):
        return {
            k: {c: v for c, v in r.items() if c != "worker_pid"} for k, r in by_key(rows).items()
        }

    assert strip(read_rows(tmp_path / "warm.csv")) == strip(read_rows(tmp_path / "fresh.csv"))


def test_a_segfault_replaces_the_worker_and_the_sweep_goes_on(tmp_path):
    out = tmp_path / "t.csv"
    summary = run_configs(
        configs(4), out, workers=1, episode_fn=FIX + "segfault_on_seed_1_with_pid", progress=False
    )
    assert (summary.ran, summary.failed) == (4, 1)
    rows = {int(r["seed"]): r for r in read_rows(out)}
    assert rows[1]["status"] == "killed" and "SIGSEGV" in rows[1]["error"]
    assert rows[0]["worker_pid"] != rows[2]["worker_pid"] == rows[3]["worker_pid"]


def test_a_hung_worker_times_out_and_is_replaced(tmp_path):
    out = tmp_path / "t.csv"
    run_configs(
        configs(3), out, workers=1, episode_fn=FIX + "hang_on_seed_1", progress=False, timeout_s=1.0
    )
    rows = {int(r["seed"]): r for r in read_rows(out)}
    assert rows[1]["status"] == "timeout" and rows[0]["status"] == rows[2]["status"] == "ok"


SHORT = {"queries": 300, "depth": 6}  # real episodes, short decisions


@pytest.mark.sumo
@pytest.mark.slow
def test_real_episodes_same_rows_warm_fresh_one_two_workers_and_dask(tmp_path):
    episodes = configs(3, planner="ra-qmdp", sensor_range_m=45.0, **SHORT) + configs(
        2, planner="mcts-p0", sensor_range_m=40.0, **SHORT
    )
    runs = {
        "warm1": {"workers": 1},
        "warm2": {"workers": 2},
        "fresh2": {"workers": 2, "episodes_per_process": 1},
    }
    tables = {}
    for name, options in runs.items():
        out = tmp_path / f"{name}.csv"
        summary = run_configs(episodes, out, progress=False, **options)
        assert summary.failed == 0
        tables[name] = by_key(read_rows(out))
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1", dashboard_address=None
    ) as cluster:
        out = tmp_path / "dask.csv"
        run_configs(episodes, out, scheduler=cluster.scheduler_address, progress=False)
        tables["dask"] = by_key(read_rows(out))
    reference = tables["warm1"]
    assert len(reference) == 5
    assert any(r["crashed"] == "True" and r["status"] == "ok" for r in reference.values())
    for name, table in tables.items():
        assert table == reference, name


@pytest.mark.slow
def test_dask_tasks_share_warm_workers_released_at_the_end(tmp_path):
    import os

    distributed = pytest.importorskip("distributed")
    out = tmp_path / "t.csv"
    with distributed.LocalCluster(
        n_workers=1, threads_per_worker=1, processes=True, host="127.0.0.1", dashboard_address=None
    ) as cluster:
        run_configs(
            configs(3),
            out,
            scheduler=cluster.scheduler_address,
            episode_fn=FIX + "pid_episode",
            progress=False,
        )
        (pid,) = set(pids(out))  # one Dask worker thread: one warm worker for all tasks
        with pytest.raises(ProcessLookupError):
            os.kill(pid, 0)  # released when the sweep ended, with the cluster still up
