"""Frozen dataclass records built without their generated __init__.

A frozen dataclass's __init__ sets each field through object.__setattr__ (it must get
past the frozen __setattr__): ~1 us for a record of 12-15 fields. The step loop makes a
VehicleTruth per vehicle, a Detection per detection and a Track per track every 0.05 s,
so on dense-highway that was a third of the snapshot's and the tracker's time.
`record_maker(cls)` returns make(*values), the same object as cls(*values) (the same
fields in the same order, the same values), written into the instance's __dict__ at once;
a missing or extra value is Python's TypeError for a call with the wrong arguments.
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
    if {"_new", "_cls"} & set(names):
        raise TypeError(f"record_maker({cls.__name__}): a field is named _new or _cls")
    # generated as dataclasses makes an __init__: one keyword update of the new instance's
    # __dict__ (~0.35 us a record against ~0.5 for update(zip(names, values)))
    args = ", ".join(names)
    source = (
        f"def make({args}):\n"
        f"    record = _new(_cls)\n"
        f"    record.__dict__.update({', '.join(f'{n}={n}' for n in names)})\n"
        f"    return record\n"
    )
    namespace: dict[str, Any] = {"_new": object.__new__, "_cls": cls}
    exec(source, namespace)
    make = namespace["make"]
    make.__qualname__ = make.__name__ = f"make_{cls.__name__}"
    make.__doc__ = f"{cls.__name__}(*values), the same object, built without its __init__."
    return make
