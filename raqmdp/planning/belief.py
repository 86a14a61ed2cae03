"""The belief b(s) the behavior planner receives, and the samples drawn from it.

The planner's model is along the road, in lanes (`raqmdp.tree.road`): the EV (position, speed,
acceleration, lane and lane change) and other vehicles (position, speed, length, lane,
and `lane_from_m`, the road coordinate from which it is in that lane). The belief holds the
mean of every object's state, one covariance over the stacked continuous variables
[position_0, speed_0, position_1, speed_1, ...], and the discrete variable of each object's
existence (`existence_prob` < 1: present with that probability, else absent). Objects that
share a non-empty `group` are alternatives of one categorical variable: at most one of
them is present (each with its existence_prob, none with the rest), e.g. one undetected
object at one of several distances.
Positions are front-bumper road coordinates [m]; speeds [m/s].
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..tree.road import SINGLE_LANE, Road
from ..world import IN_LANE


@dataclass(frozen=True)
class EgoState:
    position_m: float  # front bumper, road coordinate [m]
    speed_mps: float  # [m/s]
    accel_mps2: float = 0.0  # acceleration applied over the last step (for jerk) [m/s^2]
    lane: int = 0  # main-road lane (0 = rightmost); while changing, the lane it leaves
    target_lane: int | None = None  # the lane it is changing into (None: not changing)
    lane_change_steps: int = 0  # planner steps the change still takes (0: not changing)

    def __post_init__(self) -> None:
        if self.lane_change_steps < 0:
            raise ValueError(f"EgoState.lane_change_steps = {self.lane_change_steps}: must be >= 0")
        if self.lane_change_steps > 0 and (
            self.target_lane is None or abs(self.target_lane - self.lane) != 1
        ):
            raise ValueError(
                f"EgoState: a lane change from lane {self.lane} needs an "
                f"adjacent target_lane, got {self.target_lane!r}"
            )

    @property
    def lateral(self) -> tuple[int, int, int]:
        """(lane, target, remaining) as the tree's kernels take it (raqmdp.tree.road)."""
        if self.lane_change_steps > 0:
            assert self.target_lane is not None  # __post_init__: a change has a target
            return self.lane, int(self.target_lane), self.lane_change_steps
        return self.lane, self.lane, 0


@dataclass(frozen=True)
class ObjectEstimate:
    """Mean estimate of one other object."""

    id: str
    position_m: float  # front bumper [m]
    speed_mps: float  # [m/s]
    length_m: float = 5.0  # [m]
    lane_from_m: float = IN_LANE  # road coordinate from which it is in `lane` [m]
    existence_prob: float = 1.0  # discrete variable: probability the object is there
    group: str = ""  # objects sharing a group: at most one of them is present
    lane: int = 0  # main-road lane it drives in (or merges into), 0 = rightmost

    def __post_init__(self) -> None:
        for name in ("position_m", "speed_mps", "length_m"):
            value = getattr(self, name)
            if not math.isfinite(value):
                raise ValueError(f"ObjectEstimate {self.id!r}: {name} = {value!r} must be finite")
        if self.length_m < 0:
            raise ValueError(f"ObjectEstimate {self.id!r}: length_m must be >= 0")
        if not 0.0 <= self.existence_prob <= 1.0:
            raise ValueError(
                f"ObjectEstimate {self.id!r}: existence_prob = "
                f"{self.existence_prob!r} must be in [0, 1]"
            )


@dataclass(frozen=True)
class Belief:
    """b(s): mean mu_s (ego and objects), covariance Sigma_s, existence probabilities.

    covariance: float64 [2K, 2K] over [position_0, speed_0, ..., position_K-1, speed_K-1]
    for the K objects in order; None means all zero (a point belief).
    """

    ego: EgoState
    objects: tuple[ObjectEstimate, ...] = ()
    covariance: np.ndarray | None = field(default=None, compare=False)
    road: Road = SINGLE_LANE  # the lanes (map knowledge); default one unbounded lane

    def __post_init__(self) -> None:
        k = len(self.objects)
        totals: dict[str, float] = {}
        for obj in self.objects:
            if obj.group:
                if obj.existence_prob >= 1.0:
                    raise ValueError(
                        f"ObjectEstimate {obj.id!r}: an object of group "
                        f"{obj.group!r} must have existence_prob < 1"
                    )
                totals[obj.group] = totals.get(obj.group, 0.0) + obj.existence_prob
        for group, total in totals.items():
            if total > 1.0 + 1e-12:
                raise ValueError(
                    f"Belief: the existence probabilities of group {group!r} "
                    f"sum to {total!r}; they must sum to at most 1"
                )
        if self.covariance is not None:
            cov = np.asarray(self.covariance, dtype=np.float64)
            if cov.shape != (2 * k, 2 * k):
                raise ValueError(
                    f"Belief.covariance has shape {cov.shape}, expected "
                    f"({2 * k}, {2 * k}) for {k} objects"
                )
            # np.allclose(cov, cov.T, atol=1e-9) of a finite matrix, without isclose's
            # generality (~25 us a decision): |a - b| <= atol + rtol |b|, rtol = 1e-5
            if not np.all(np.isfinite(cov)) or not np.all(
                np.abs(cov - cov.T) <= 1e-9 + 1e-5 * np.abs(cov.T)
            ):
                raise ValueError("Belief.covariance must be finite and symmetric")
            object.__setattr__(self, "covariance", cov)

    def mean_vector(self) -> np.ndarray:
        """mu over the continuous variables, [2K]."""
        out = np.empty(2 * len(self.objects))
        for j, obj in enumerate(self.objects):
            out[2 * j] = obj.position_m
            out[2 * j + 1] = obj.speed_mps
        return out

    def covariance_matrix(self) -> np.ndarray:
        if self.covariance is None:
            return np.zeros((2 * len(self.objects), 2 * len(self.objects)))
        return self.covariance


@dataclass(frozen=True)
class Sample:
    """One state drawn from the belief (a sigma point x a discrete realization).

    objects: float64 [K, 5] with columns position_m, speed_mps, length_m, lane_from_m,
    lane (`raqmdp.tree.road`); only the objects present in this realization.
    """

    ego: EgoState
    objects: np.ndarray
    weight: float
    label: str = ""
