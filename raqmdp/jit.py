"""Compilation policy for every numba kernel of the project, in one place.

Kernels are compiled on first call and cached on disk next to the package (numba's
`cache=True`; set NUMBA_CACHE_DIR to move the cache). `error_model="numpy"` drops the
zero-division checks from the hot loops (the kernels guard their divisions themselves).
Kernels use large finite sentinels instead of infinities (see `BIG`).
"""

from __future__ import annotations

import numba

BIG = 1.0e9  # stands for +inf inside kernels (no lead, never in lane) [m]


def kernel(func=None, **overrides):
    """`numba.njit` with the project's options; usable as `@kernel` or `@kernel(...)`."""
    options = dict(cache=True, nogil=True, error_model="numpy", boundscheck=False, fastmath=True)
    options.update(overrides)
    if func is None:
        return lambda f: numba.njit(**options)(f)
    return numba.njit(**options)(func)
