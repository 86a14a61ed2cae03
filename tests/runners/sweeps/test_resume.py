"""Resuming by revision: `raqmdp reproduce` on a fresh clone simulates again.

Rows written by another revision (another git_sha or library version) do not count as
done when `resume="revision"`: those episodes run again, the old rows stay in the table
and the new last row of each key wins. `resume="any"` (the sweep's default) reuses them.
"""

from __future__ import annotations

import csv
import functools
from pathlib import Path

import pandas as pd  # noqa: E402
import pytest  # noqa: E402

from runners.cli import build_parser, main  # noqa: E402
from runners.paper import risk_study, studies, study  # noqa: E402
from runners.sweeps.grid_file import GridError  # noqa: E402
from runners.sweeps.statuses import latest  # noqa: E402
from runners.sweeps.sweep import run_configs  # noqa: E402
from runners.sweeps.table import EpisodeTable, provenance, revision_of  # noqa: E402
from runners.sweeps.table_format import encode_row, line  # noqa: E402

FAKE = "tests.sweep_fixtures:ok_episode"
CONFIGS = [
    {"scenario": "stationary-object", "planner": "mcts-p1", "sensor_range_m": 60.0, "seed": s}
    for s in range(4)
]


def _run(path, resume):
    return run_configs(CONFIGS, path, workers=1, episode_fn=FAKE, progress=False, resume=resume)


def _rewrite(path: Path, column: str, value: str, rows: slice = slice(None)) -> None:
    """Give some rows another provenance, as rows committed by another revision have."""
    with open(path, newline="") as handle:
        header, *records = list(csv.reader(handle))
    at = header.index(column)
    for record in records[rows]:
        record[at] = value
    data = line(header).encode() + b"".join(encode_row(r[:-1], True) for r in records)
    path.write_bytes(data)  # each row with its new row_crc32, as the writer seals it


def test_rows_of_another_revision_run_again_and_history_is_kept(tmp_path):
    out = tmp_path / "episodes.csv"
    assert _run(out, "revision").ran == 4
    _rewrite(out, "git_sha", "0123456789abcdef0123456789abcdef01234567")  # another commit
    assert _run(out, "any").ran == 0  # the sweep's resume: a finished row is done

    summary = _run(out, "revision")
    assert (summary.total, summary.skipped, summary.ran) == (4, 0, 4)
    table = pd.read_csv(out, dtype=str, keep_default_na=False)
    assert len(table) == 8  # the old rows stay
    last = latest(table)
    assert len(last) == 4
    assert set(last["git_sha"]) == {provenance()["git_sha"]}  # this revision's rows win

    assert _run(out, "revision").ran == 0  # resumable at the same revision


def test_only_the_rows_of_other_revisions_or_libraries_run_again(tmp_path):
    out = tmp_path / "episodes.csv"
    _run(out, "any")
    _rewrite(out, "numba_version", "0.1.0", rows=slice(0, 1))  # an older numba
    _rewrite(
        out,
        "git_dirty",
        "True" if provenance()["git_dirty"] != "True" else "False",
        rows=slice(1, 2),
    )
    summary = _run(out, "revision")
    assert (summary.skipped, summary.ran) == (2, 2)


def test_revision_of_treats_sumo_version_spellings_as_one():
    here = provenance()
    row = {**here, "sumo_version": "SUMO " + here["sumo_version"]}
    assert revision_of(row) == revision_of(here)
    assert revision_of({**here, "git_sha": "x"}) != revision_of(here)


def test_table_reads_the_revision_of_each_key_last_row(tmp_path):
    out = tmp_path / "episodes.csv"
    _run(out, "any")
    _rewrite(out, "git_sha", "old")
    with EpisodeTable.open(out) as table:
        assert {rev[0] for rev in table.revision.values()} == {"old"}
        assert len(table.revision) == 4


def test_unknown_resume_mode_is_refused(tmp_path):
    with pytest.raises(GridError, match="resume 'sometimes'"):
        _run(tmp_path / "episodes.csv", "sometimes")


def test_reproduce_resumes_by_revision_unless_told(tmp_path, monkeypatch):
    assert build_parser().parse_args(["reproduce"]).resume == "revision"
    assert build_parser().parse_args(["reproduce", "--resume", "any"]).resume == "any"
    monkeypatch.setattr(study, "run_configs", functools.partial(run_configs, episode_fn=FAKE))
    out = tmp_path / "exp1_episodes.csv"
    info: dict = {}
    run = study.Run(tmp_path, False, 1, "revision", info, progress=False)
    study.run_episodes(run, CONFIGS, out.name, "exp1")
    _rewrite(out, "git_sha", "committed-by-another-revision")
    study.run_episodes(run, CONFIGS, out.name, "exp1")  # a fresh clone: simulates again
    assert info["exp1"]["episodes_ran_last"] == 4
    info.clear()
    run.resume = "any"
    study.run_episodes(run, CONFIGS, out.name, "exp1")
    assert "episodes_ran_last" not in info["exp1"]


def test_reproduce_refuses_a_bad_resume_value(capsys):
    assert main(["reproduce", "--resume", "never"]) == 2  # one line, no usage
    err = capsys.readouterr().err
    assert "--resume" in err and len(err.strip().splitlines()) == 1


def test_the_risk_study_reuses_rows_of_another_revision_under_resume_any(
    tmp_path, monkeypatch, no_sumo
):
    """`raqmdp reproduce --resume any` once re-simulated the risk study's episodes (its
    part did not pass --resume on): rows committed by another revision must count."""
    monkeypatch.setattr(study, "run_configs", functools.partial(run_configs, episode_fn=FAKE))
    monkeypatch.setattr(risk_study, "load", lambda path: path)  # fake rows: no report
    monkeypatch.setattr(risk_study, "write", lambda rows, out_dir: None)
    info: dict = {}
    run = study.Run(tmp_path, True, 1, "revision", info, progress=False, quiet=True)
    study.run_study(studies.RISK, run)
    out = tmp_path / studies.RISK.table
    episodes = info["risk"]["episodes"]
    assert episodes > 0 and info["risk"]["episodes_ran_last"] == episodes
    _rewrite(out, "git_sha", "committed-by-another-revision")
    rows = out.read_bytes()
    info.clear()
    run.resume = "any"
    study.run_study(studies.RISK, run)
    assert "episodes_ran_last" not in info["risk"] and out.read_bytes() == rows
    run.resume = "revision"
    study.run_study(studies.RISK, run)
    assert info["risk"]["episodes_ran_last"] == episodes  # a fresh clone: simulates again


class _Asked(Exception):
    pass


@pytest.mark.parametrize("resume", ["any", "revision"])
def test_every_study_with_episodes_passes_resume_on(resume, tmp_path, monkeypatch, no_sumo):
    asked = {}

    def spy(configs, out_path, **options):
        asked[Path(out_path).name] = options["resume"]
        raise _Asked

    monkeypatch.setattr(study, "run_configs", spy)
    run = study.Run(tmp_path, True, 1, resume, {}, progress=False, quiet=True)
    with_table = [s for s in studies.STUDIES if s.table]
    for each in with_table:
        with pytest.raises(_Asked):
            study.run_study(each, run)
    assert asked == {s.table: resume for s in with_table}
