"""Compilation policy for every numba kernel of the project, in one place.

Kernels are compiled on first call and cached on disk (numba's `cache=True`), in a folder
named after a hash of every module of the package (`source_key`): numba checks only the
file that defines a kernel, not the modules whose kernels it inlines (raqmdp.road,
raqmdp.costs, ...), so without the key an edit there would run stale machine code. The
folder is raqmdp/__pycache__/numba-<key>, or $NUMBA_CACHE_DIR/raqmdp-<key> when that is
set; older keys' folders next to it are removed. `error_model="numpy"` drops the
zero-division checks from the hot loops (the kernels guard their divisions themselves).
Kernels use large finite sentinels instead of infinities (see `BIG`).
"""

from __future__ import annotations

import hashlib
import os
import shutil
from pathlib import Path

import numba

BIG = 1.0e9  # stands for +inf inside kernels (no lead, never in lane) [m]
PACKAGE = Path(__file__).resolve().parent


def source_key(paths) -> str:
    """A short hash of the given source files' names and contents."""
    digest = hashlib.sha256()
    for path in sorted(Path(p) for p in paths):
        digest.update(path.name.encode())
        digest.update(path.read_bytes())
    return digest.hexdigest()[:16]


def _cache_dir() -> Path:
    key = source_key(p for p in PACKAGE.rglob("*.py") if "__pycache__" not in p.parts)
    user = os.environ.get("NUMBA_CACHE_DIR")
    base, prefix = (Path(user), "raqmdp-") if user else (PACKAGE / "__pycache__", "numba-")
    for old in base.glob(prefix + "*") if base.is_dir() else ():
        if old.name != prefix + key and old.is_dir():
            shutil.rmtree(old, ignore_errors=True)  # best effort: another key's machine code
    return base / (prefix + key)


numba.config.CACHE_DIR = str(_cache_dir())


def kernel(func=None, **overrides):
    """`numba.njit` with the project's options; usable as `@kernel` or `@kernel(...)`."""
    options = dict(cache=True, nogil=True, error_model="numpy", boundscheck=False, fastmath=True)
    options.update(overrides)
    if func is None:
        return lambda f: numba.njit(**options)(f)
    return numba.njit(**options)(func)
