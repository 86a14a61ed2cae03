"""The tree search reproduces the committed golden cases (tests/golden_search.py)."""

import json

import numpy as np
import pytest
from golden_search import PATH, cases, run_case

GOLDEN = json.loads(PATH.read_text())
CASES = list(cases())


def test_every_case_is_stored():
    assert sorted(GOLDEN) == sorted(key for key, *_ in CASES) and len(GOLDEN) == 54


@pytest.mark.parametrize("key, belief, speed, epsilon, backup", CASES, ids=[c[0] for c in CASES])
def test_search_reproduces_the_golden_case(key, belief, speed, epsilon, backup):
    got, want = run_case(belief, speed, epsilon, backup), GOLDEN[key]
    assert got["visits"] == want["visits"]
    np.testing.assert_allclose(np.array(got["q"]), np.array(want["q"]), rtol=1e-9, atol=1e-9)
    assert got["action"] == want["action"]
