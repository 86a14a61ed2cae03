"""Stat stamps of files, for the process caches of what is read from them.

A sweep's worker loads the same scenario for every episode (three times: the scenario's
hash before and after, the config), ~0.8 ms each plus the hash's reads. `StampedCache`
keeps a value with the stamps of the files it was read from and gives it back only while
every file still has them: path, inode, size, modification and status-change time
(nanoseconds). Any write changes the change time, which no one can set back (`touch -d`
sets the modification time only), so an edited, replaced, added or removed file (a
folder's own stamp changes with its entries) is read again.

Files that changed within SETTLE_S of the time they were stamped are not cached: a change
within the same timestamp tick (the kernel's clock is coarse, a few ms) could keep every
field of the stamp (git calls such index entries racy). A scenario written by a test or
an editor just before it runs is read every time, as before, until it settles.
"""

from __future__ import annotations

import os
import time
from collections.abc import Hashable, Iterable
from pathlib import Path
from typing import Any

SETTLE_S = 2.0  # a file changed this recently is not cached [s]

Stamp = tuple[tuple[Any, ...], ...]


def stamps(paths: Iterable[str | Path]) -> Stamp:
    """(path, inode, size, mtime_ns, ctime_ns) of each path; (path, None) if it cannot be
    read (missing: a stamp that never matches a cached one)."""
    out: list[tuple[Any, ...]] = []
    for path in paths:
        try:
            st = os.stat(path)
        except OSError:
            out.append((str(path), None))
            continue
        out.append((str(path), st.st_ino, st.st_size, st.st_mtime_ns, st.st_ctime_ns))
    return tuple(out)


def settled(stamp: Stamp, now_ns: int | None = None) -> bool:
    """Whether every file of the stamp exists and last changed SETTLE_S or more ago."""
    now = time.time_ns() if now_ns is None else now_ns
    for entry in stamp:
        if entry[1] is None or now - max(entry[3], entry[4]) < SETTLE_S * 1e9:
            return False
    return True


def folder_paths(folder: Path) -> list[Path]:
    """The folder itself (its stamp changes with its entries) and its files, sorted."""
    try:
        entries = sorted(e.path for e in os.scandir(folder) if e.is_file())
    except OSError:
        entries = []
    return [folder, *map(Path, entries)]


class StampedCache:
    """key -> value, each kept with the paths and stamps it was read under (at most
    max_entries; cleared when full). Values are shared: treat them as read-only."""

    def __init__(self, max_entries: int = 64):
        self.max_entries = max_entries
        self._entries: dict[Hashable, tuple[tuple[Path, ...], Stamp, Any]] = {}

    def get(self, key: Hashable) -> Any | None:
        """The value of key if every one of its files still has its stamp, else None."""
        hit = self._entries.get(key)
        if hit is None:
            return None
        paths, stamp, value = hit
        if stamps(paths) != stamp:
            del self._entries[key]
            return None
        return value

    def put(self, key: Hashable, paths: Iterable[Path], before: Stamp, value: Any) -> None:
        """Keep value if its files were stamped `before` (those of them stamped before the
        read) and have not changed since, and all have settled."""
        paths = tuple(paths)
        stamp = stamps(paths)
        if stamp[: len(before)] != before or not settled(stamp):
            return
        if len(self._entries) >= self.max_entries:
            self._entries.clear()
        self._entries[key] = (paths, stamp, value)
