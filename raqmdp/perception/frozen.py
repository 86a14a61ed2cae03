"""Frozen dataclass records built without their generated __init__.

A frozen dataclass's __init__ sets each field through object.__setattr__ (it must get
past the frozen __setattr__): ~1 us for a record of 12-15 fields. The step loop makes a
VehicleTruth per vehicle, a Detection per detection and a Track per track every 0.05 s,
so on dense-highway that was a third of the snapshot's and the tracker's time.
`record_maker(cls)` returns make(*values), the same object as cls(*values) (the same
fields in the same order, the same values), written into the instance's __dict__ at once.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from typing import Any, TypeVar

T = TypeVar("T")


def record_maker(cls: type[T]) -> Callable[..., T]:
    """make(*values) -> cls(*values) for a frozen dataclass whose __init__ only stores its
    fields: every value given (no defaults filled in), no __post_init__, no __slots__."""
    if not dataclasses.is_dataclass(cls) or hasattr(cls, "__post_init__"):
        raise TypeError(f"record_maker({cls.__name__}): needs a dataclass without __post_init__")
    if "__slots__" in vars(cls):
        raise TypeError(f"record_maker({cls.__name__}): a dataclass with __slots__ has no __dict__")
    names = tuple(f.name for f in dataclasses.fields(cls) if f.init)
    new = object.__new__

    def make(*values: Any) -> T:
        if len(values) != len(names):
            raise TypeError(f"{cls.__name__}: {len(names)} values, got {len(values)}")
        record = new(cls)
        record.__dict__.update(zip(names, values))
        return record

    make.__doc__ = f"{cls.__name__}(*values), the same object, built without its __init__."
    return make
