"""Compilation policy for every numba kernel of the project, in one place.

Kernels are compiled on first call and cached on disk, in a folder named after a hash of
the kernels' sources (`kernel_key`): every module that defines a kernel (imports `kernel`
or numba) and every project module those import, transitively. numba checks only the
file that defines a kernel, not the modules whose kernels or constants it inlines
(raqmdp.tree.road, raqmdp.params, ...), so without the key an edit there would run stale
machine code; an edit anywhere else (raqmdp.cosim, the planners' Python) keeps the cache.

No import-time side effect: nothing is hashed, created, deleted or set in numba's
configuration until a kernel is first compiled or loaded (`_LazyCache`). The folder is
raqmdp/__pycache__/numba-<key> (the project's own: other keys' folders there are pruned),
or $NUMBA_CACHE_DIR/raqmdp-<key> when that is set (nothing there is ever deleted).
Before the first compile of a process one line says so on stderr (`compile_notice`), and
numba's IR inliner gets its compile-time fix (`raqmdp.tree.inline_copy`).
`error_model="numpy"` drops the zero-division checks from the hot loops (the kernels
guard their divisions themselves). Kernels use large finite sentinels instead of
infinities (see `BIG`).
"""

from __future__ import annotations

import ast
import hashlib
import logging
import os
import re
import shutil
import sys
import threading
from pathlib import Path
from typing import Any

import numba
from numba.core import caching

from . import inline_copy

BIG = 1.0e9  # stands for +inf inside kernels (no lead, never in lane) [m]
PACKAGE = Path(__file__).resolve().parents[1]  # the raqmdp package
COMPILE_ESTIMATE_S = 10  # a cold first decision: 6 s on one core (2026-12-24, with
# raqmdp.tree.inline_copy; 19 s without it)
_KERNEL_MODULE = re.compile(
    r"^\s*(from\s+\S*jit\s+import\s+[^\n]*\bkernel\b|import numba"
    r"|from numba)",
    re.M,
)
_lock = threading.Lock()
_state: dict = {}  # "dir": the resolved cache folder; "noticed": the notice was shown


def source_key(paths, root: Path | None = None) -> str:
    """A short hash of the given source files' names (relative to `root` if given) and
    contents."""
    digest = hashlib.sha256()
    for path in sorted(Path(p).resolve() for p in paths):
        digest.update((path.relative_to(root).as_posix() if root else path.name).encode())
        digest.update(path.read_bytes())
    return digest.hexdigest()[:16]


def _module_file(name: str, package: Path) -> Path | None:
    parts = name.split(".")[1:]
    base = package.joinpath(*parts)
    for path in (base.with_suffix(".py"), base / "__init__.py"):
        if path.is_file():
            return path
    return None


def _imports(path: Path, package: Path) -> set[Path]:
    """The project modules `path` imports (absolute `raqmdp.x` or relative)."""
    rel = path.relative_to(package).with_suffix("").parts
    pkg = [package.name, *rel[:-1]]  # the package a relative import starts from
    found: set[Path] = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.ImportFrom):
            base = ".".join(
                (pkg[: len(pkg) - node.level + 1] if node.level else [])
                + ([node.module] if node.module else [])
            )
            names = [base] + [f"{base}.{a.name}" for a in node.names]
        elif isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        else:
            continue
        for name in names:
            if name.split(".")[0] == package.name:
                target = _module_file(name, package)
                if target is not None:
                    found.add(target)
    return found


def kernel_modules(package: Path = PACKAGE) -> set[Path]:
    """The modules whose edits can change compiled code: those that define kernels and
    every project module they import, transitively."""
    files = [p for p in package.rglob("*.py") if "__pycache__" not in p.parts]
    todo = [p for p in files if _KERNEL_MODULE.search(p.read_text(encoding="utf-8"))]
    found = set(todo)
    while todo:
        for other in _imports(todo.pop(), package):
            if other not in found:
                found.add(other)
                todo.append(other)
    return found


def kernel_key(package: Path = PACKAGE) -> str:
    return source_key(kernel_modules(package), package.resolve())


def cache_dir() -> Path:
    """The cache folder of this revision of the kernels (resolved once per process; the
    in-tree folder's other keys are removed then, best effort)."""
    with _lock:
        if "dir" not in _state:
            key = kernel_key()
            user = os.environ.get("NUMBA_CACHE_DIR")
            if user:  # the user's folder: never prune anything in it
                _state["dir"] = Path(user) / f"raqmdp-{key}"
            else:
                base = PACKAGE / "__pycache__"
                for old in base.glob("numba-*") if base.is_dir() else ():
                    if old.name != f"numba-{key}" and old.is_dir():
                        shutil.rmtree(old, ignore_errors=True)  # another key's machine code
                _state["dir"] = base / f"numba-{key}"
        return _state["dir"]


def is_cold() -> bool:
    """True when this revision's kernel cache holds no compiled kernel yet (a first run)."""
    folder = cache_dir()
    return not (folder.is_dir() and any(folder.rglob("*.nbi")))


def compile_notice() -> None:
    """One line on stderr before this process's first compilation (not with -q)."""
    with _lock:
        if _state.get("noticed"):
            return
        _state["noticed"] = True
    if logging.getLogger("raqmdp").isEnabledFor(logging.WARNING):
        print(
            f"raqmdp: compiling the planner once, about {COMPILE_ESTIMATE_S} s "
            f"(cached in {cache_dir()})",
            file=sys.stderr,
            flush=True,
        )


class _Locator(caching._SourceFileBackedLocatorMixin, caching._CacheLocator):
    """numba's source-file locator, in the project's keyed folder."""

    def __init__(self, py_func, py_file):
        self._py_file = py_file
        self._lineno = py_func.__code__.co_firstlineno
        self._cache_path = str(cache_dir() / self.get_suitable_cache_subpath(py_file))

    def get_cache_path(self):
        return self._cache_path


class _Impl(caching.CompileResultCacheImpl):
    _locator_classes = [_Locator]


class _Cache(caching.FunctionCache):
    _impl_class = _Impl


class _LazyCache:
    """Stands for a dispatcher's cache; builds the real one when numba first asks."""

    def __init__(self, py_func):
        self._py_func = py_func
        self._real = None

    def _cache(self):
        if self._real is None:
            try:
                self._real = _Cache(self._py_func)
            except RuntimeError:  # no writable folder: compile every time
                self._real = caching.NullCache()
        return self._real

    def load_overload(self, sig, target_context):
        data = self._cache().load_overload(sig, target_context)
        if data is None:  # about to compile
            inline_copy.apply()
            compile_notice()
        return data

    def __getattr__(self, name):
        if name.startswith("_"):  # not half-built (copy, pickle): never recurse
            raise AttributeError(name)
        return getattr(self._cache(), name)


def kernel(func=None, **overrides):
    """`numba.njit` with the project's options; usable as `@kernel` or `@kernel(...)`."""
    options: dict[str, Any] = dict(
        cache=True, nogil=True, error_model="numpy", boundscheck=False, fastmath=True
    )
    options.update(overrides)

    cache = options.pop("cache")

    def make(f):
        dispatcher = numba.njit(**options)(f)
        if cache:
            dispatcher._cache = _LazyCache(f)
        return dispatcher

    return make if func is None else make(func)
