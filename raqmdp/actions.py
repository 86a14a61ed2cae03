"""The hierarchical action space: a high-level action times its parameters (paper sec. 3).

An action is the high-level maneuver (`LaneKeep`, `LaneChangeL`, ...) and the parameters
saying how to execute it. The experiments use LaneKeep with five longitudinal acceleration
intervals (`LANE_KEEP_FIVE`); the lane scenarios add LaneChange_L/R and Yield
(`LANE_CHANGE_SEVEN`, `LANE_CHANGE_YIELD`; docs/lanes.md).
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
        if not (
            math.isfinite(self.accel_min_mps2)
            and math.isfinite(self.accel_max_mps2)
            and self.accel_min_mps2 <= self.accel_max_mps2
        ):
            raise ValueError(
                f"Action interval [{self.accel_min_mps2}, "
                f"{self.accel_max_mps2}] must be finite with min <= max"
            )

    @property
    def label(self) -> str:
        return f"{self.high_level.value}[{self.accel_min_mps2:g},{self.accel_max_mps2:g}]"


KIND_LANE_KEEP, KIND_LANE_CHANGE, KIND_YIELD = 0.0, 1.0, 2.0  # column KIND of `table()`


@dataclass(frozen=True)
class ActionSpace:
    """The planner's actions, and how a lane change is executed (docs/lanes.md).

    lane_change_s: duration of a lane change [s]; the tree moves the EV over in
        round(lane_change_s / step_s) planner steps, during which it occupies both lanes
        (closeness and crash checked in each) and follows the nearer of the two lanes'
        leads; SUMO executes the same duration (`--lanechange.duration`).
    A LaneChange action's interval bounds the acceleration of the step it starts; the
    change then continues whatever LaneKeep interval the next steps choose, and no second
    change starts before it ends. Yield is LaneKeep toward the nearest vehicle that will
    merge into the EV's lane (a virtual lead) as well as the actual lead, offered while a
    merge into the EV's lane lies ahead.
    """

    actions: tuple[Action, ...]
    lane_change_s: float = 3.0

    def __post_init__(self) -> None:
        if not self.actions:
            raise ValueError("ActionSpace needs at least one action")
        if not (math.isfinite(self.lane_change_s) and self.lane_change_s > 0):
            raise ValueError(
                f"ActionSpace.lane_change_s = {self.lane_change_s!r}: must be a finite number > 0"
            )
        for a in self.actions:
            if a.high_level is HighLevel.NEGOTIATE:
                raise NotImplementedError("NegotiateLaneChange is not modelled by the tree")
            want = {HighLevel.LANE_CHANGE_LEFT: 1, HighLevel.LANE_CHANGE_RIGHT: -1}.get(
                a.high_level, 0
            )
            if a.lane_offset != want:
                raise ValueError(
                    f"{a.label}: lane_offset = {a.lane_offset} must be {want} "
                    f"for {a.high_level.value}"
                )

    def __len__(self) -> int:
        return len(self.actions)

    def __getitem__(self, index: int) -> Action:
        return self.actions[index]

    def bounds(self) -> np.ndarray:
        """float64 [A, 2]: lower and upper acceleration bound of each action."""
        return np.array(
            [[a.accel_min_mps2, a.accel_max_mps2] for a in self.actions], dtype=np.float64
        )

    def table(self) -> np.ndarray:
        """float64 [A, 4] for the kernels: lower bound, upper bound, lane offset (+1 left,
        -1 right, 0 none) and kind (KIND_LANE_KEEP, KIND_LANE_CHANGE, KIND_YIELD)."""
        kinds = {
            HighLevel.LANE_KEEP: KIND_LANE_KEEP,
            HighLevel.LANE_CHANGE_LEFT: KIND_LANE_CHANGE,
            HighLevel.LANE_CHANGE_RIGHT: KIND_LANE_CHANGE,
            HighLevel.YIELD: KIND_YIELD,
        }
        return np.array(
            [
                [a.accel_min_mps2, a.accel_max_mps2, float(a.lane_offset), kinds[a.high_level]]
                for a in self.actions
            ],
            dtype=np.float64,
        )

    @property
    def changes_lanes(self) -> bool:
        return any(a.lane_offset != 0 for a in self.actions)

    @property
    def labels(self) -> tuple[str, ...]:
        return tuple(a.label for a in self.actions)


_FIVE = tuple(
    Action(HighLevel.LANE_KEEP, lo, hi)
    for lo, hi in ((-8.0, -2.0), (-2.0, -1.0), (-1.0, 0.0), (0.0, 1.0), (1.0, 2.0))
)

LANE_KEEP_FIVE = ActionSpace(_FIVE)
"""The paper's five LaneKeep intervals [-8,-2], [-2,-1], [-1,0], [0,1], [1,2] m/s^2."""

LANE_CHANGE_INTERVAL = (-2.0, 1.0)  # acceleration while starting a lane change [m/s^2]
YIELD_INTERVAL = (-4.0, 0.0)  # Yield: at most b_safe of braking toward the merger [m/s^2]

LANE_CHANGE_SEVEN = ActionSpace(
    _FIVE
    + (
        Action(HighLevel.LANE_CHANGE_LEFT, *LANE_CHANGE_INTERVAL, lane_offset=1),
        Action(HighLevel.LANE_CHANGE_RIGHT, *LANE_CHANGE_INTERVAL, lane_offset=-1),
    )
)
"""The five LaneKeep intervals, LaneChange_L and LaneChange_R (7 actions)."""

LANE_CHANGE_YIELD = ActionSpace(
    LANE_CHANGE_SEVEN.actions + (Action(HighLevel.YIELD, *YIELD_INTERVAL),)
)
"""LANE_CHANGE_SEVEN and Yield (8 actions): for merges."""

LANE_KEEP_YIELD = ActionSpace(_FIVE + (Action(HighLevel.YIELD, *YIELD_INTERVAL),))
"""The five LaneKeep intervals and Yield (6 actions): a merge without a lane to move to."""

ACTION_SPACES = {
    "lane-keep": LANE_KEEP_FIVE,
    "lane-keep-yield": LANE_KEEP_YIELD,
    "lane-change": LANE_CHANGE_SEVEN,
    "lane-change-yield": LANE_CHANGE_YIELD,
}
"""The `actions` config key's values."""
