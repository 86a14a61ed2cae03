"""runners/paper/allocation_study.py: the held-out half's regret by recorded episode."""

from __future__ import annotations

import pandas as pd

from runners.paper.allocation_study import SOURCE_COLUMNS, regret_sources, sources_text, summary


def _rows() -> pd.DataFrame:
    rows = []
    regrets = {"a": (0.6, 0.0, 0.3), "b": (0.0, 0.2, 0.0), "c": (0.1, 0.1, 0.1)}
    beliefs = [("a", "held-out"), ("a", "held-out"), ("b", "held-out"), ("c", "tuning")]
    for k, (source, half) in enumerate(beliefs):
        for (rule, queries), regret in zip(SOURCE_COLUMNS, regrets[source]):
            rows.append(
                dict(
                    belief=k,
                    source=source,
                    half=half,
                    rule=rule,
                    queries=queries,
                    agree=regret == 0.0,
                    regret=regret,
                    planning_ms=1.0,
                )
            )
    return pd.DataFrame(rows)


def test_each_sources_part_sums_to_the_halfs_mean_regret():
    df = _rows()
    table = regret_sources(df).set_index("source")
    assert table.loc["a", "beliefs"] == 2 and table.loc["b", "beliefs"] == 1
    assert "c" not in table.index  # the tuning half's belief is left out
    assert table.loc["a", "epsilon 1 5K"] == 1.2 / 3 and table.loc["b", "halving 5K"] == 0.2 / 3
    held = summary(df)
    held = held[held.half == "held-out"].set_index(["rule", "queries"])
    for rule, queries in SOURCE_COLUMNS:
        column = f"{rule} {queries // 1000}K"
        assert abs(table[column].sum() - held.loc[(rule, queries), "regret_mean"]) < 1e-12
    assert list(table.index) == ["b", "a"]  # largest part of halving's 5K regret first


def test_the_sources_section_is_a_markdown_table():
    text = sources_text(_rows())
    assert text[0].startswith("### Where the held-out half's mean regret comes from")
    assert any(line.startswith("| source | beliefs | epsilon 1 5K") for line in text)
