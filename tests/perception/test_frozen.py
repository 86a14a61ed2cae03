"""raqmdp.perception.frozen: records built without their __init__ equal the constructor's."""

from __future__ import annotations

import dataclasses
import math

import pytest

from raqmdp.perception import Detection, Track
from raqmdp.perception.frozen import record_maker
from raqmdp.world import VehicleTruth

VALUES = {
    Detection: ("d", 1.5, 30.0, 12.0, 4.5, -math.inf, False, 1, None),
    Track: ("t", 30.0, 12.0, 0.25, 4.5, math.inf, 0.5, 1.0, 1.5, 12.1, 0, 80.0),
    VehicleTruth: ("v", 1.0, 2.0, -0.5, 4.5, 1, "e0", -math.inf, 2, 10.0, 3.0, -4.0, 90.0, 1.9),
}


@pytest.mark.parametrize("cls", list(VALUES), ids=lambda c: c.__name__)
def test_a_made_record_is_the_constructors(cls):
    values = VALUES[cls]
    assert len(values) == len(dataclasses.fields(cls))  # every field, in order
    fast, slow = record_maker(cls)(*values), cls(*values)
    assert fast == slow and vars(fast) == vars(slow) and type(fast) is cls
    with pytest.raises(dataclasses.FrozenInstanceError):
        fast.id = "other"  # still frozen
    with pytest.raises(TypeError, match="missing 1 required positional argument"):
        record_maker(cls)(*values[:-1])  # a default is never filled in silently
    with pytest.raises(TypeError, match="positional arguments but"):
        record_maker(cls)(*values, None)


def test_a_dataclass_with_post_init_or_slots_is_refused():
    @dataclasses.dataclass(frozen=True)
    class Checked:
        x: float

        def __post_init__(self) -> None:
            if self.x < 0:
                raise ValueError("x < 0")

    @dataclasses.dataclass(frozen=True, slots=True)
    class Slotted:
        x: float

    with pytest.raises(TypeError, match="__post_init__"):
        record_maker(Checked)
    with pytest.raises(TypeError, match="__slots__"):
        record_maker(Slotted)
