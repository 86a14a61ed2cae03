"""`raqmdp reproduce --quick`: its own folder, every part smaller, and READMEs that say
which revisions and seeds their numbers come from."""

from __future__ import annotations

import io
import json
from fnmatch import fnmatch

import pandas as pd
import pytest

from runners import cli
from runners.paper import reproduce as rep
from runners.paper import studies
from runners.paper.results_readme import table_provenance, write_readme
from runners.paper.study import Run
from runners.sweeps.progress import Progress


def _table(path, shas, seeds):
    rows = [
        {
            "scenario": "s",
            "planner": "p",
            "seed": seed,
            "episode_key": f"k{i}",
            "status": "ok",
            "error": "",
            "crashed": False,
            "git_sha": sha,
            "git_dirty": "False",
        }
        for i, (sha, seed) in enumerate(zip(shas, seeds))
    ]
    pd.DataFrame(rows).to_csv(path, index=False)


def test_the_readme_states_each_tables_revision_and_seeds_and_never_mixes_silently(tmp_path):
    this, old = "a" * 40, "b" * 40
    _table(tmp_path / "exp1_episodes.csv", [this] * 4, [0, 1, 0, 1])
    _table(tmp_path / "exp2_episodes.csv", [this] * 2 + [old] * 3, [0, 1, 2, 3, 4])
    _table(tmp_path / "risk_episodes.csv", [old] * 3, [0, 1, 2])
    info = {
        "git_sha": this,
        "git_dirty": "False",
        "quick": True,
        "command": "raqmdp reproduce --quick",
    }
    lines = table_provenance(tmp_path, info)
    by = {line.split("`")[1]: line for line in lines}
    assert by["exp1_episodes.csv"].endswith("4 episodes, 2 seeds (0-1); revision aaaaaaaaaaaa")
    assert (
        "**mixed revisions**: 3 of bbbbbbbbbbbb, 2 of aaaaaaaaaaaa (this run's)"
        in by["exp2_episodes.csv"]
    )
    assert "revision bbbbbbbbbbbb, **not this README's aaaaaaaaaaaa**" in by["risk_episodes.csv"]
    write_readme(tmp_path, info)
    readme = (tmp_path / "README.md").read_text()
    assert readme.startswith("# Results (quick, indicative)")
    assert "verdicts are indicative only" in readme
    assert all(line in readme for line in lines)


def test_a_full_runs_readme_has_no_quick_banner_but_its_provenance(tmp_path):
    _table(tmp_path / "exp1_episodes.csv", ["c" * 40] * 2, [0, 1])
    write_readme(tmp_path, {"git_sha": "c" * 40, "quick": False})
    readme = (tmp_path / "README.md").read_text()
    assert readme.startswith("# Results\n") and "indicative" not in readme
    assert "`exp1_episodes.csv`: 2 episodes, 2 seeds (0-1); revision cccccccccccc" in readme


def test_quick_writes_to_its_own_folder_and_refuses_the_committed_results(tmp_path, monkeypatch):
    seen = {}
    monkeypatch.setattr(rep, "reproduce", lambda out, **kw: seen.setdefault("out", out) and 0)
    assert cli.main(["reproduce", "--quick"]) == 0
    assert str(seen["out"]) == rep.QUICK_DIR == "results-quick"
    assert rep.refuses(rep.COMMITTED_DIR, quick=True)
    assert rep.refuses(rep.COMMITTED_DIR, quick=False) is None
    assert rep.refuses(tmp_path, quick=True) is None
    (tmp_path / "run_info.json").write_text(json.dumps({"command": "raqmdp reproduce"}))
    assert "full run" in rep.refuses(tmp_path, quick=True)
    monkeypatch.undo()
    assert rep.reproduce(rep.COMMITTED_DIR, quick=True) == 2  # before anything is written


def test_quick_reduces_every_part():
    for study in studies.STUDIES:  # every size of every study is smaller
        assert set(study.quick) == set(study.full) and study.quick, study.name
        assert all(study.quick[k] != study.full[k] for k in study.full), study.name
    cands = studies.nearest_candidates(studies.CALIBRATION.quick["candidates"])
    from raqmdp.planning.profiles import DEFAULT_PROFILE, cost_profile

    default = cost_profile(DEFAULT_PROFILE).weights
    assert all(getattr(default, k[5:]) == v for k, v in cands[0].items())
    assert len(studies.nearest_candidates(None)) == len(studies.calibrate.candidates())


def test_every_study_declares_what_it_writes_and_results_holds_nothing_else():
    declared = {"README.md", "run_info.json"}
    for study in studies.STUDIES:
        declared |= {*study.writes, *([study.table] if study.table else [])}
        assert (study.table is None) == (study.episodes is None), study.name
    # what a run leaves beside the tables and .gitignore keeps out of git: table locks,
    # rescued tables, SUMO's output folders
    left = ("*.csv.lock", "*.csv.rescued-*.csv", "*.sumo")
    names = {p.name for p in rep.COMMITTED_DIR.iterdir()}
    assert {n for n in names if not any(fnmatch(n, g) for g in left)} == declared
    assert list(rep.PARTS) == [s.name for s in studies.STUDIES]  # --only's names, in order


def test_the_belief_subset_is_spread_and_counted():
    items = list(range(100))
    assert studies.belief_subset(items, 4) == [0, 25, 50, 75]
    assert studies.belief_subset(items, None) == items
    from runners.paper.allocation_study import parallel_map

    stream = io.StringIO()
    bar = Progress(4, stream=stream, line_every_s=1e9, label="allocation", unit="beliefs")
    seen = []
    out = parallel_map(
        abs, [-1, -2, -3, -4], workers=2, on_done=lambda: (seen.append(bar.done), bar.update("ok"))
    )
    assert out == [1, 2, 3, 4] and seen == [0, 1, 2, 3]  # one tick per result, in order
    assert parallel_map(abs, [-5], workers=1, on_done=lambda: seen.append("one")) == [5]
    bar.close()
    assert bar.done == 4 and stream.getvalue().splitlines()[-1].startswith(
        "allocation: 4/4 beliefs"
    )


@pytest.mark.parametrize("quick", [True, False])
def test_parts_record_their_seed_counts(quick, tmp_path):
    run = Run(tmp_path, quick, None, "revision", {})
    assert all(run.sizes(s) is (s.quick if quick else s.full) for s in studies.STUDIES)


def test_a_table_of_several_scenarios_gives_its_seeds_per_scenario(tmp_path):
    _table(tmp_path / "risk_episodes.csv", ["a" * 40] * 3, [0, 0, 1])
    df = pd.read_csv(tmp_path / "risk_episodes.csv")
    df["scenario"] = ["one", "two", "two"]
    df.to_csv(tmp_path / "risk_episodes.csv", index=False)
    (line,) = table_provenance(tmp_path, {"git_sha": "a" * 40, "git_dirty": "False"})
    assert "3 episodes, seeds per scenario: one 1 seed (0-0), two 2 seeds (0-1);" in line
