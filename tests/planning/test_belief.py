"""raqmdp.planning.belief: the covariance check refuses what np.allclose(cov, cov.T,
atol=1e-9) refuses, and nothing else."""

from __future__ import annotations

import math

import numpy as np
import pytest

from raqmdp.planning.belief import Belief, EgoState, ObjectEstimate

OBJECTS = (ObjectEstimate("a", 10.0, 2.0), ObjectEstimate("b", 20.0, 3.0))


def _with(i: int, j: int, value: float) -> np.ndarray:
    cov = np.diag([0.5, 1.0, 0.25, 2.0])
    cov[i, j] = value
    return cov


@pytest.mark.parametrize(
    "cov",
    [
        _with(0, 1, 1e-3),  # asymmetric by far more than atol + rtol |b|
        _with(1, 0, 2e-9),  # an element's partner 0: atol alone, exceeded
        _with(3, 3, math.nan),
        _with(2, 3, math.inf),
        _with(0, 0, 1.0) + np.triu(np.full((4, 4), 1e-4), 1),
    ],
)
def test_an_asymmetric_or_infinite_covariance_is_refused(cov):
    assert not (np.all(np.isfinite(cov)) and np.allclose(cov, cov.T, atol=1e-9))
    with pytest.raises(ValueError, match="finite and symmetric"):
        Belief(EgoState(0.0, 10.0), OBJECTS, cov)


@pytest.mark.parametrize(
    "cov",
    [
        _with(0, 1, 5e-10),  # within atol
        np.full((4, 4), 3.0) + _with(1, 2, 3.0 * 1e-5),  # within rtol |b|
        np.zeros((4, 4)),
    ],
)
def test_a_covariance_symmetric_within_the_tolerance_is_taken(cov):
    assert np.allclose(cov, cov.T, atol=1e-9)
    belief = Belief(EgoState(0.0, 10.0), OBJECTS, cov)
    assert belief.covariance is not None and np.array_equal(belief.covariance, cov)
