"""The stepping core (raqmdp.cosim.stepping) gives the rows the episode loop gave before
it: 20 committed rows (tests/data/golden_rows.json, runners/checks/golden_rows.py), every
column but the timing ones and the provenance compared exactly."""

from __future__ import annotations

import json
import multiprocessing
from concurrent.futures import ProcessPoolExecutor

import pytest

from runners.checks import golden_rows

GOLDEN = json.loads(golden_rows.GOLDEN.read_text())


def test_the_golden_file_holds_every_case():
    assert [r["config"] for r in GOLDEN] == list(golden_rows.CASES)
    assert len({r["row"]["scenario"] for r in GOLDEN}) == 4


def test_differences_name_the_column():
    assert golden_rows.differences({"a": 1, "b": 2}, {"a": 1, "b": 3}) == ["b: 2 -> 3"]


def _rows(configs):
    return [golden_rows.row_of(c) for c in configs]


@pytest.mark.sumo
@pytest.mark.slow
def test_every_golden_row_is_reproduced():
    with ProcessPoolExecutor(1, mp_context=multiprocessing.get_context("spawn")) as pool:
        rows = pool.submit(_rows, [r["config"] for r in GOLDEN]).result(timeout=900)
    for want, got in zip(GOLDEN, rows):
        assert golden_rows.differences(want["row"], got) == [], want["config"]
