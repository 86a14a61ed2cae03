"""The episode table: a crash-safe, resumable CSV with one row per episode.

Invariants:
- Only the sweep driver writes. Each row is appended as one line and flushed and fsynced
  at once, so a kill loses at most the line being written; `EpisodeTable.open` repairs
  such a torn last line (no final newline, or the wrong field count) by truncating it.
- Every row is one physical line: newlines inside values are replaced by spaces.
- The header is written once and fixes the columns. A later row with extra keys loses
  them (with a warning); a missing column stays empty.
- `episode_key` (see `runners.grid.episode_key`) identifies a row; on resume the keys
  already present are skipped, so each grid point ends with exactly one row.
"""

from __future__ import annotations

import csv
import importlib.metadata
import io
import logging
import os
import subprocess
from pathlib import Path
from typing import Any, Iterable

from runners.grid import CONFIG_COLUMNS

try:
    import fcntl
except ImportError:  # not POSIX: no advisory lock, the rest works
    fcntl = None

log = logging.getLogger(__name__)

# DESIGN section 6: the columns every episode table has, in this order.
METRIC_COLUMNS = (
    "crashed", "v_mean_mps", "s_star_v_mean_m", "max_abs_jerk_mps3", "min_gap_m",
    "min_time_headway_s", "gap_at_merge_m", "headway_at_merge_s", "ev_speed_at_merge_mps",
    "mv_speed_at_merge_mps", "decisions", "decision_ms_median", "decision_ms_max",
)
PROVENANCE_COLUMNS = (
    "raqmdp_version", "git_sha", "git_dirty", "sumo_version", "numpy_version",
    "numba_version", "host", "started_at", "wall_s",
)
BASE_COLUMNS = (CONFIG_COLUMNS + ("episode_key", "status", "error") + METRIC_COLUMNS
                + PROVENANCE_COLUMNS)


class TableError(RuntimeError):
    """The output file cannot be used as an episode table (wrong format, locked)."""


def _version(dist: str) -> str:
    try:
        return importlib.metadata.version(dist)
    except importlib.metadata.PackageNotFoundError:
        return ""


def _git(repo: Path, *args: str) -> str | None:
    try:
        done = subprocess.run(["git", "-C", str(repo), *args], capture_output=True,
                              text=True, timeout=5)
    except (OSError, subprocess.SubprocessError):
        return None
    return done.stdout.strip() if done.returncode == 0 else None


def provenance() -> dict[str, str]:
    """Code and library versions of this driver; a value that cannot be found is "".

    Never raises: no git, no repository or a missing library give empty values.
    """
    try:
        import raqmdp
        version = raqmdp.__version__
    except Exception:  # a broken package must not stop the sweep from recording rows
        version = _version("raqmdp")
    repo = Path(__file__).resolve().parent.parent
    sha = _git(repo, "rev-parse", "HEAD")
    # results/ is written by the runs themselves: only code and data changes count.
    dirty = _git(repo, "status", "--porcelain", "--untracked-files=no", "--", ".",
                 ":(exclude)results") if sha else None
    return {
        "raqmdp_version": version,
        "git_sha": sha or "",
        "git_dirty": "" if dirty is None else str(bool(dirty)),
        "sumo_version": _version("eclipse-sumo") or _version("libsumo"),
        "numpy_version": _version("numpy"),
        "numba_version": _version("numba"),
    }


def _cell(value: Any) -> str:
    if value is None:
        return ""
    text = value if isinstance(value, str) else str(value)
    return text.replace("\r\n", " ").replace("\n", " ").replace("\r", " ")


def _line(values: Iterable[Any]) -> str:
    buffer = io.StringIO()
    csv.writer(buffer, lineterminator="\n").writerow([_cell(v) for v in values])
    return buffer.getvalue()


def header_for(first_row: dict[str, Any]) -> tuple[str, ...]:
    """Table columns: `BASE_COLUMNS`, with the first row's other keys before provenance."""
    extra = tuple(k for k in first_row if k not in BASE_COLUMNS)
    cut = BASE_COLUMNS.index(PROVENANCE_COLUMNS[0])
    return BASE_COLUMNS[:cut] + extra + BASE_COLUMNS[cut:]


class EpisodeTable:
    """An episode table opened for appending by the one driver that writes it.

    Use `EpisodeTable.open(path)`; `keys` holds the episode keys already present.
    """

    def __init__(self, path: Path, columns: tuple[str, ...] | None, keys: set[str],
                 handle: io.BufferedRandom):
        self.path = path
        self.columns = columns
        self.keys = keys
        self._handle = handle
        self._warned: set[str] = set()

    @classmethod
    def open(cls, path: str | Path) -> "EpisodeTable":
        """Open (or create) `path`, repair a torn last line and read the keys present."""
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        handle = open(path, "a+b")
        try:
            if fcntl is not None:
                try:
                    fcntl.flock(handle.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
                except OSError:
                    raise TableError(f"{path}: another sweep is writing this table") from None
            columns, keys = _repair_and_read(handle, path)
        except BaseException:
            handle.close()
            raise
        return cls(path, columns, keys, handle)

    def append(self, row: dict[str, Any]) -> None:
        """Write one row durably (flush + fsync); the first row also fixes the header."""
        if self.columns is None:
            self.columns = header_for(row)
            self._write(_line(self.columns))
        extra = [k for k in row if k not in self.columns and k not in self._warned]
        if extra:
            self._warned.update(extra)
            log.warning("%s: columns %s are not in the table header; their values are "
                        "dropped", self.path, ", ".join(extra))
        self._write(_line(row.get(c) for c in self.columns))
        self.keys.add(str(row.get("episode_key", "")))

    def _write(self, text: str) -> None:
        self._handle.write(text.encode("utf-8"))
        self._handle.flush()
        os.fsync(self._handle.fileno())

    def close(self) -> None:
        self._handle.close()

    def __enter__(self) -> "EpisodeTable":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def _repair_and_read(handle: io.BufferedRandom,
                     path: Path) -> tuple[tuple[str, ...] | None, set[str]]:
    """Truncate a torn last line away; return (header or None if empty, keys present)."""
    handle.seek(0)
    data = handle.read()
    keep = data if data.endswith(b"\n") else data[: data.rfind(b"\n") + 1]
    # Split on "\n" only: str.splitlines() would also split on \x1e, \x85, \u2028, ...
    lines = keep.decode("utf-8", errors="replace").split("\n")[:-1]
    records = list(csv.reader(lines))
    columns = tuple(records[0]) if records else None
    if records and len(records) > 1 and len(records[-1]) != len(columns):
        keep = keep[: keep.rstrip(b"\n").rfind(b"\n") + 1]
        records.pop()
    if len(keep) != len(data):
        log.warning("%s: removed a torn last line (%d bytes) left by an interrupted "
                    "write", path, len(data) - len(keep))
        handle.truncate(len(keep))
        handle.flush()
        os.fsync(handle.fileno())
    handle.seek(0, os.SEEK_END)
    if columns is None:
        return None, set()
    if "episode_key" not in columns:
        raise TableError(f"{path}: not an episode table (no 'episode_key' column); "
                         "choose another --out file")
    index = columns.index("episode_key")
    return columns, {r[index] for r in records[1:] if len(r) == len(columns)}
