"""IDM with the RSS safe distance (paper eq. 7-8, Table 1) against hand-computed values."""

import math

import numpy as np
import pytest

import raqmdp
from raqmdp.params import IDMParams
from raqmdp.tree.models import advance


@pytest.mark.parametrize(
    "v, expected",
    [
        (18.93, 51.99),
        (19.17, 53.19),
        (23.17, 75.86),
        (13.67, 28.58),
        (16.42, 39.95),
        (16.48, 40.22),
    ],
)
def test_safe_distance_matches_paper_table(v, expected):
    # The paper's Table 2 column s*(v_mean, 0).
    assert raqmdp.safe_distance(v, 0.0) == pytest.approx(expected, abs=0.1)


def test_safe_distance_by_hand():
    # v rho + a rho^2/2 + (v + rho a)^2/(2 b_safe) - v_lead^2/(2 b_max), at v=20, v_lead=10:
    # 5 + 0.0625 + 20.5^2/8 - 100/16 = 51.34375
    assert raqmdp.safe_distance(20.0, 10.0) == pytest.approx(51.34375, abs=1e-9)
    # Floor at s0 when the lead is much faster.
    assert raqmdp.safe_distance(1.0, 30.0) == 2.0


def test_idm_free_road_and_interaction_by_hand():
    p = IDMParams()
    assert raqmdp.idm_acceleration(0.0) == pytest.approx(2.0)
    assert raqmdp.idm_acceleration(p.v_desired_mps) == pytest.approx(0.0, abs=1e-12)
    v, gap, vl = 20.0, 80.0, 15.0
    s_star = raqmdp.safe_distance(v, vl)
    expected = 2.0 * (1 - (v / 29.17) ** 4 - (s_star / gap) ** 2)
    assert raqmdp.idm_acceleration(v, gap, vl) == pytest.approx(expected, rel=1e-12)


def test_idm_bounded_by_b_max():
    assert raqmdp.idm_acceleration(29.0, 1.0, 0.0) == -8.0


def test_idm_stops_behind_stationary_object():
    # Physical test: driving the paper's IDM toward a stopped car ends stopped, not in it.
    x, v, obstacle_rear = 0.0, 29.17, 400.0
    for _ in range(4000):
        a = raqmdp.idm_acceleration(v, obstacle_rear - x, 0.0)
        x, v, _ = advance(x, v, a, 0.05)
    assert v == pytest.approx(0.0, abs=1e-3)
    assert 0.0 < obstacle_rear - x <= 2.5


def test_advance_stops_within_step():
    x, v, a_eff = advance(0.0, 1.0, -8.0, 0.5)
    assert v == 0.0
    assert x == pytest.approx(1.0 / 16.0)  # v^2 / (2 b)
    assert a_eff == pytest.approx(-2.0)  # (0 - 1) / 0.5
    assert advance(3.0, 0.0, -8.0, 0.5) == (3.0, 0.0, 0.0)


def test_table1_rejects_bad_values():
    with pytest.raises(ValueError, match="b_max"):
        IDMParams(b_max_mps2=-1.0)
    with pytest.raises(ValueError, match="v_desired"):
        IDMParams(v_desired_mps=math.nan)
    with pytest.raises(ValueError, match="b_safe"):
        IDMParams(b_safe_mps2=9.0)


def test_vectorised_safe_distance():
    v = np.array([19.17, 23.17])
    np.testing.assert_allclose(raqmdp.safe_distance(v, 0.0), [53.19, 75.86], atol=0.1)
