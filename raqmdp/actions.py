"""The hierarchical action space: a high-level action times its parameters (paper sec. 3).

An action is the high-level maneuver (`LaneKeep`, `LaneChangeL`, ...) and the parameters
saying how to execute it. The experiments use LaneKeep with five longitudinal acceleration
intervals; a lane change adds a target lane offset without changing this type's users.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import Enum

import numpy as np


class HighLevel(str, Enum):
    LANE_KEEP = "LaneKeep"
    LANE_CHANGE_RIGHT = "LaneChangeR"
    LANE_CHANGE_LEFT = "LaneChangeL"
    YIELD = "Yield"
    NEGOTIATE = "NegotiateLaneChange"


@dataclass(frozen=True)
class Action:
    """One element of A = A_HL x Theta: a maneuver and its acceleration interval."""

    high_level: HighLevel
    accel_min_mps2: float  # lower bound of the longitudinal acceleration [m/s^2]
    accel_max_mps2: float  # upper bound [m/s^2]
    lane_offset: int = 0  # target lane relative to the current one (lane changes)

    def __post_init__(self) -> None:
        if not (math.isfinite(self.accel_min_mps2) and math.isfinite(self.accel_max_mps2)
                and self.accel_min_mps2 <= self.accel_max_mps2):
            raise ValueError(f"Action interval [{self.accel_min_mps2}, "
                             f"{self.accel_max_mps2}] must be finite with min <= max")

    @property
    def label(self) -> str:
        return f"{self.high_level.value}[{self.accel_min_mps2:g},{self.accel_max_mps2:g}]"


@dataclass(frozen=True)
class ActionSpace:
    actions: tuple[Action, ...]

    def __post_init__(self) -> None:
        if not self.actions:
            raise ValueError("ActionSpace needs at least one action")
        if any(a.high_level is not HighLevel.LANE_KEEP for a in self.actions):
            raise NotImplementedError("the tree model implements LaneKeep actions only")

    def __len__(self) -> int:
        return len(self.actions)

    def __getitem__(self, index: int) -> Action:
        return self.actions[index]

    def bounds(self) -> np.ndarray:
        """float64 [A, 2]: lower and upper acceleration bound of each action."""
        return np.array([[a.accel_min_mps2, a.accel_max_mps2] for a in self.actions],
                        dtype=np.float64)

    @property
    def labels(self) -> tuple[str, ...]:
        return tuple(a.label for a in self.actions)


LANE_KEEP_FIVE = ActionSpace(tuple(
    Action(HighLevel.LANE_KEEP, lo, hi)
    for lo, hi in ((-8.0, -2.0), (-2.0, -1.0), (-1.0, 0.0), (0.0, 1.0), (1.0, 2.0))
))
"""The paper's five LaneKeep intervals [-8,-2], [-2,-1], [-1,0], [0,1], [1,2] m/s^2."""
