"""runners.checks.wall_vs_search: the tables' own columns, summed and divided."""

import pandas as pd

from runners.checks.wall_vs_search import main, report, table_figures


def _table(path, rows):
    pd.DataFrame(rows).to_csv(path, index=False)


def test_figures_from_the_rows_own_columns(tmp_path, capsys):
    rows = [
        {"status": "ok", "wall_s": 3.0, "decisions": 10, "decision_ms_median": 100.0},
        {"status": "ok", "wall_s": 1.0, "decisions": 4, "decision_ms_median": 250.0},
        {"status": "error", "wall_s": 9.0, "decisions": None, "decision_ms_median": None},
        {"status": "ok", "wall_s": 5.0, "decisions": 12, "decision_ms_median": 0.0},  # sumo
    ]
    _table(tmp_path / "a_episodes.csv", rows)
    f = table_figures(tmp_path / "a_episodes.csv")
    assert f == {
        "episodes": 2,
        "wall_s": 4.0,
        "search_s": 2.0,
        "ratio": 2.0,
        "unsearched": 1,
        "unsearched_wall_s": 5.0,
    }
    old = tmp_path / "old"
    old.mkdir()
    _table(old / "a_episodes.csv", [{**rows[0], "wall_s": 6.0}])
    lines = report(tmp_path, old, workers=2)
    assert lines[1].split()[1:] == ["2", "4", "2", "2.00", "4", "1", "5", "6", "6.00"]
    assert main([str(tmp_path / "missing")]) == 2
    assert main([str(tmp_path)]) == 0 and "a_episodes" in capsys.readouterr().out


def test_an_episode_counts_once_its_last_row(tmp_path):
    old_row = {"episode_key": "k1", "status": "ok", "wall_s": 8.0, "decisions": 10}
    rows = [
        {**old_row, "decision_ms_median": 100.0},  # an earlier revision's row of k1
        {
            "episode_key": "k2",
            "status": "ok",
            "wall_s": 1.0,
            "decisions": 4,
            "decision_ms_median": 250.0,
        },
        {**old_row, "wall_s": 3.0, "decision_ms_median": 100.0},  # k1's last row
    ]
    _table(tmp_path / "a_episodes.csv", rows)
    assert table_figures(tmp_path / "a_episodes.csv") == {
        "episodes": 2,
        "wall_s": 4.0,
        "search_s": 2.0,
        "ratio": 2.0,
        "unsearched": 0,
        "unsearched_wall_s": 0.0,
    }
