"""The closeness term at gaps around s*: object_costs_k adds it only for an object inside
s*, and an object at or beyond s* adds nothing, to the bit."""

import numpy as np
import pytest

from raqmdp.params import kernel_params
from raqmdp.tree import rollout
from raqmdp.tree.models import safe_distance
from raqmdp.tree.road import lane_rows

V = 20.0  # the EV and the object, at a = 0: every gap below is exact in binary
S_STAR = safe_distance(V, V)  # 32.59375 m
EGO_LEN = LENGTH = 5.0
GAPS = (0.5 * S_STAR, S_STAR - 0.5, S_STAR - 2.0**-40, S_STAR, S_STAR + 0.5, 2.0 * S_STAR)


def terms_and_cost(rows):
    """(the six cost terms, step_k's cost) of one step at a = 0 (interval [0, 0])."""
    objs, start = lane_rows(np.asarray(rows, dtype=np.float64).reshape(-1, 5), 1)
    p = kernel_params()
    args = (0.0, V, 0.0, 0, 0, 0, 0.0, 0.0, 0.0, 0, 0, objs, start, EGO_LEN, p)
    return rollout.step_terms_k(*args), rollout.step_k(*args)[6]


@pytest.mark.parametrize("ahead", [True, False])
@pytest.mark.parametrize("gap", GAPS)
def test_closeness_only_inside_s_star(gap, ahead):
    # at the step's end (t = dt) the object is `gap` ahead of the EV's front or behind its rear
    pos = gap + LENGTH if ahead else -(gap + EGO_LEN)
    terms, cost = terms_and_cost([pos, V, LENGTH, -1e9, 0.0])
    _, free = terms_and_cost(np.zeros((0, 5)))
    want = kernel_params().w_close * max(0.0, 1.0 - gap / S_STAR) ** 2
    assert terms[3] == pytest.approx(want, rel=1e-12, abs=0.0)
    assert terms[4] == 0.0
    if gap >= S_STAR:
        assert terms[3] == 0.0
        assert cost == free  # to the bit: nothing added, not even rounding
    else:
        assert terms[3] > 0.0  # 2e-26 just inside s*: too small to move the cost's sum
