"""Tables, figures and results/README.md from episode tables (no SUMO: synthetic rows)."""

from __future__ import annotations

import csv

import numpy as np

from runners.paper import exp1, exp2
from runners.paper.results_readme import write_readme
from runners.sweeps.episodes import COLUMNS


def _write(path, rows):
    with open(path, "w", newline="") as handle:
        writer = csv.DictWriter(handle, fieldnames=list(COLUMNS) + ["ego_start_offset_m"])
        writer.writeheader()
        for row in rows:
            writer.writerow({k: ("" if v is None else v) for k, v in row.items()})


def _exp1_rows():
    rng = np.random.default_rng(0)
    rows = []
    for cfg in exp1.configs(3, quick=True):
        if cfg["planner"] == "ra-qmdp":  # the row records the alpha used: the default 0.01
            cfg = {"alpha": 0.01, **cfg}
        v = {"mcts-p0": 29.17, "mcts-p1": 15.0, "ra-qmdp": 20.0}[cfg["planner"]] - cfg.get(
            "alpha", 0.0
        ) * 10
        crashed = cfg["planner"] == "mcts-p0" and cfg["sensor_range_m"] < 53
        rows.append(
            {
                **dict.fromkeys(COLUMNS),
                **cfg,
                "status": "crashed" if crashed else "ok",
                "crashed": crashed,
                "v_mean_mps": v + rng.normal(0, 0.1),
                "s_star_v_mean_m": 50.0,
                "max_abs_jerk_mps3": 3 + rng.random(),
                "max_abs_jerk_20hz_mps3": 40.0,
                "min_gap_m": 4.0,
                "first_detection_gap_m": cfg["sensor_range_m"],
            }
        )
    return rows


def _exp2_rows(paper_seed=1):
    rows = []
    for cfg in exp2.configs(list(range(5)), 2, quick=True):
        hw = {"mcts-genie": 1.2, "mcts-noisy": 0.5, "ra-qmdp": 1.3}[cfg["planner"]]
        rows.append(
            {
                **dict.fromkeys(COLUMNS),
                **cfg,
                "status": "ok",
                "crashed": False,
                "gap_at_merge_m": hw * 20,
                "headway_at_merge_s": hw + 0.01 * cfg["seed"],
                "ev_speed_at_merge_mps": 19.0,
                "mv_speed_at_merge_mps": 25.5,
                "max_abs_jerk_mps3": 3.0,
                "max_abs_jerk_20hz_mps3": 40.0,
                "min_time_headway_s": hw,
                "min_gap_m": 10.0,
            }
        )
    return rows


def test_report_pipeline_writes_every_file(tmp_path):
    _write(tmp_path / "exp1_episodes.csv", _exp1_rows())
    _write(tmp_path / "exp2_episodes.csv", _exp2_rows())
    tables = exp1.summaries(exp1._load(tmp_path / "exp1_episodes.csv"), tmp_path)
    exp1.figure1(tables["by_range"], tmp_path)
    df = exp2._load(tmp_path / "exp2_episodes.csv")
    t2 = exp2.table2(df, 1, tmp_path)
    summary, paired = exp2.mc_summary(df, tmp_path)
    exp2.offset_sweep(df, tmp_path)
    exp2.distributions(df, tmp_path)
    trace = [{"time_s": t * 0.05, "ev_speed_mps": 20.0} for t in range(10)]
    exp1.speed_figure({"ra-qmdp": trace}, tmp_path, 0)
    exp2.speed_figure({"ra-qmdp": trace}, tmp_path, 1)
    write_readme(
        tmp_path,
        {
            "exp1": {"seeds": 3},
            "exp2": {"seeds": 5, "paper_seed": 1},
            "command": "raqmdp reproduce --quick",
            "git_sha": "abc",
        },
    )
    for name in (
        "exp1_table1.md",
        "exp1_range_summary.md",
        "exp1_fig1_velocity_jerk.png",
        "exp1_speed_r60.png",
        "exp1_detection_width.md",
        "exp2_table2.md",
        "exp2_mc_summary.md",
        "exp2_paired.csv",
        "exp2_offset_sweep.png",
        "exp2_distributions.png",
        "exp2_fig3_speed.png",
        "README.md",
    ):
        assert (tmp_path / name).exists(), name
    readme = (tmp_path / "README.md").read_text()
    # The synthetic exp1 collisions use the old status "crashed" with crashed=True:
    # finished episodes, not failures.
    assert "exp1_episodes.csv 0; exp2_episodes.csv 0" in readme
    assert (
        readme.count("**reproduced**")
        + readme.count("**not reproduced**")
        + readme.count("**partly")
        >= 10
    )
    # The synthetic numbers decide the verdicts: P0 crashes only below 53 m -> reproduced.
    assert "crashes for R < 53 m* (rule" in readme and "boundary). **reproduced**" in readme
    # Paired difference computed on matching seeds.
    row = paired[
        (paired.comparison == "RA-QMDP - MCTS-Noisy") & (paired.metric == "headway_at_merge_s")
    ]
    assert abs(float(row.mean_diff.iloc[0]) - 0.8) < 1e-9
    assert float(t2.set_index("metric").loc["headway_at_merge_s", "ours MCTS-Noisy"]) == 0.51


def test_readme_counts_failures_apart(tmp_path):
    from runners.paper.results_readme import _failures

    rows = _exp2_rows()
    rows[0] = {**rows[0], "status": "timeout", "crashed": None}
    rows[1] = {**rows[1], "status": "crashed", "crashed": None}  # old: a dead process
    _write(tmp_path / "exp2_episodes.csv", rows)
    assert "exp2_episodes.csv 2 (1 timeout, 1 killed)" in _failures(
        tmp_path
    ) or "exp2_episodes.csv 2 (1 killed, 1 timeout)" in _failures(tmp_path)


def test_reproduce_parts_are_the_cli_choices():
    from runners.cli import REPRODUCE_PARTS
    from runners.paper.reproduce import PARTS

    assert tuple(PARTS) == REPRODUCE_PARTS


def test_row_check_by_config_matches_episodes_whose_keys_changed(tmp_path, monkeypatch):
    """--by-config pairs episodes by their config columns: a scenario whose files changed
    (another episode_key) but whose episodes must not is still compared, and a changed
    metric is found."""
    import subprocess

    import pandas as pd

    from runners.checks import row_check

    repo = tmp_path / "repo"
    repo.mkdir()
    table = "t.csv"
    rows = pd.DataFrame(
        {
            "episode_key": ["a", "b"],
            "scenario": ["s", "s"],
            "planner": ["ra-qmdp", "ra-qmdp"],
            "seed": [0, 1],
            "v_mean_mps": [20.0, 21.0],
            "crashed": [False, False],
        }
    )
    rows.to_csv(repo / table, index=False)
    for args in (
        ["init", "-q"],
        ["add", table],
        ["-c", "user.email=x@y", "-c", "user.name=x", "commit", "-qm", "t"],
    ):
        subprocess.run(["git", *args], cwd=repo, check=True)
    monkeypatch.chdir(repo)
    rows.assign(episode_key=["c", "d"]).to_csv(table, index=False)  # new keys, same rows
    assert row_check.against("HEAD", [table]) == 0  # nothing shared by key: nothing compared
    assert row_check.against("HEAD", [table], by_config=True) == 0
    rows.assign(episode_key=["c", "d"], v_mean_mps=[20.0, 21.5]).to_csv(table, index=False)
    assert row_check.against("HEAD", [table], by_config=True) == 1
    # --from: the new table of another folder (reproduce --out-dir), its SUMO output folder
    # another path: matched by config all the same
    other = tmp_path / "out"
    other.mkdir()
    moved = rows.assign(episode_key=["e", "f"], sumo_output_dir=[str(other)] * 2)
    moved.to_csv(other / table, index=False)
    rows.assign(sumo_output_dir=["results"] * 2).to_csv(table, index=False)
    commit = ["-c", "user.email=x@y", "-c", "user.name=x", "commit", "-qam", "u"]
    subprocess.run(["git", *commit], cwd=repo, check=True)
    assert row_check.against("HEAD", [table], by_config=True, new_dir=str(other)) == 0
    moved.assign(v_mean_mps=[20.0, 22.0]).to_csv(other / table, index=False)
    assert row_check.main(["--against", "HEAD", "--by-config", "--from", str(other), table]) == 1
