"""The episode table: a strictly checked, append-only CSV with one line per episode run.

Invariants (docs/sweeps.md, "The table"; the line format: `runners.sweeps.table_format`):
- Nothing is written to a file that is not already an episode table: `EpisodeTable.open`
  reads and checks the whole file before any byte changes; an empty or missing file is
  a new table; a malformed line raises `TableError` naming the file and line.
- Rows are only appended, one line per row (with its CRC), fsynced; the header goes out
  with the first row in one write. Only the bytes after the last newline are repaired.
- History is kept: a key may have several rows; the last row of a key is its state.
  `keys` are the keys whose last row is a finished episode (`runners.sweeps.statuses`).
- One writer: an exclusive lock on a sidecar `<resolved path>.lock` and on the table
  itself (hard links). The lock file stays, so deleting the table or reaching it through
  a symlink does not bypass it; only a run that created both and wrote no row removes
  them (`close(discard_if_new=True)`). Before each append the path must still be the
  open file: a deleted table is recreated with this run's rows (loudly); a replaced one
  is left alone and this run's rows go to a rescue file.
"""

from __future__ import annotations

import errno
import logging
import os
import time
from pathlib import Path
from typing import Any

from .statuses import OK, normalized

# The columns and the provenance live in table_columns.py; these names stay importable
# from here too, where the table's users (runners, tests, examples) import them.
from .table_columns import (
    BASE_COLUMNS,
    PROVENANCE_COLUMNS,
    REQUIRED_COLUMNS,
    REVISION_COLUMNS,
    header_for,
    provenance,  # noqa: F401 (a re-export)
    revision_of,
)
from .table_format import (
    BOM,
    CHECK_COLUMN,
    TableError,
    cell,
    check_lines,
    decode,
    encode_row,
    header_problem,
    line,
    record,
    tail_is_row,
    torn_header,
)

try:
    import fcntl
except ImportError:  # not POSIX: no advisory lock, the rest works
    fcntl = None

log = logging.getLogger(__name__)

_os_write = os.write  # the one call that writes table bytes (tests simulate a full disk)


def _lock(path: Path, flags: int) -> int:
    """An open fd holding an exclusive lock on `path` (created if missing), or TableError."""
    while True:
        try:
            fd = os.open(path, flags, 0o644)
        except OSError as exc:
            raise TableError(f"{path}: cannot open: {exc.strerror or exc}") from None
        if fcntl is None:
            return fd
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            os.close(fd)
            raise TableError(f"{path}: another sweep or run is writing this table") from None
        try:  # the file we locked must still be the one at `path`
            same = os.path.samestat(os.fstat(fd), os.stat(path))
        except FileNotFoundError:
            same = False
        if same:
            return fd
        os.close(fd)


class EpisodeTable:
    """An episode table opened for appending by the one process that writes it.

    Use `EpisodeTable.open(path)`. `columns`: the header (None for a new table); `keys`:
    episode keys whose last row is a finished episode; `last`: key -> the status of its
    last row (normalized: `runners.sweeps.statuses.normalized`); `revision`: key -> the
    `REVISION_COLUMNS` values of its last row (empty strings for absent columns).
    """

    def __init__(
        self,
        path: Path,
        columns: tuple[str, ...] | None,
        last: dict[str, str],
        fd: int,
        lock_fd: int,
        revision: dict[str, tuple[str, ...]] | None = None,
    ):
        self.path = path
        self.columns = columns
        self.last = last
        self.revision = revision if revision is not None else {}
        self.keys = {k for k, status in last.items() if status == OK}
        self._fd = fd
        self._lock_fd = lock_fd
        self._warned: set[str] = set()
        self._written: list[bytes] = []  # this run's row lines
        self._pending: list[bytes] = []  # lines to write again into a recreated table
        self._recreated = False
        self._created = (False, False)  # (the table file, its lock) made by this open

    @classmethod
    def open(cls, path: str | Path) -> "EpisodeTable":
        """Lock and check `path` (a new, empty or existing episode table); `TableError`
        for anything else, before any byte of it changes."""
        path = Path(path)
        real = path.resolve()
        if real.is_dir():
            raise TableError(f"{path}: is a directory; expected a CSV file path")
        if real.exists() and not real.is_file():
            raise TableError(f"{path}: not a regular file; expected a CSV file path")
        try:
            real.parent.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise TableError(
                f"{path}: cannot create folder {real.parent}: {exc.strerror or exc}"
            ) from None
        lock_path = real.with_name(real.name + ".lock")
        new_lock = not lock_path.exists()
        new_table = not real.exists()
        lock_fd = _lock(lock_path, os.O_RDWR | os.O_CREAT)
        try:
            fd = _lock(real, os.O_RDWR | os.O_CREAT)
            try:
                columns, last, revision = _check_and_repair(fd, path)
            except BaseException:
                os.close(fd)
                raise
        except TableError:
            if new_lock:  # refused: leave no lock file beside a file that is not ours
                try:
                    os.unlink(lock_path)
                except OSError:
                    pass
            os.close(lock_fd)
            raise
        except BaseException:
            os.close(lock_fd)
            raise
        table = cls(real, columns, last, fd, lock_fd, revision)
        table._created = (new_table, new_lock)
        return table

    @property
    def content_keys(self) -> bool:
        """True if the table's episode keys stand for scenarios by content: a new table,
        or one with a `scenario_hash` column. A table written before keys scenarios by
        the name as given, and keeps doing so, so that resuming it stays consistent."""
        return self.columns is None or "scenario_hash" in self.columns

    def append(self, row: dict[str, Any]) -> None:
        """Write one row durably (flush + fsync); the first row also fixes the header."""
        columns = self.columns or header_for(row) + (CHECK_COLUMN,)
        extra = [k for k in row if k not in columns and k not in self._warned]
        if extra:
            self._warned.update(extra)
            log.warning(
                "%s: columns %s are not in the table header; their values are dropped",
                self.path,
                ", ".join(extra),
            )
        checked = columns[-1] == CHECK_COLUMN  # tables written before have no CRC
        data = encode_row([row.get(c) for c in columns[: -1 if checked else None]], checked)
        header = b"" if self.columns else line(columns).encode("utf-8")
        self._check_still_here(columns)
        if self._recreated:
            header, self._recreated = line(columns).encode("utf-8"), False
        self._write(header + b"".join(self._pending) + data)
        self.columns = columns
        self._written.append(data)
        key = str(row.get("episode_key", ""))
        self.last[key] = normalized(cell(row.get("status")), cell(row.get("crashed")))
        self.revision[key] = revision_of({c: row.get(c) for c in columns})
        if self.last[key] == OK:
            self.keys.add(key)
        else:
            self.keys.discard(key)

    def _write(self, data: bytes) -> None:
        size = os.lseek(self._fd, 0, os.SEEK_END)
        try:
            view = memoryview(data)
            while view:
                view = view[_os_write(self._fd, view) :]
            os.fsync(self._fd)
        except OSError as exc:
            try:  # leave no torn line behind: the table keeps exactly its complete rows
                os.ftruncate(self._fd, size)
            except OSError:
                pass
            raise TableError(
                f"{self.path}: cannot write: {exc.strerror or exc}; the table "
                "keeps its complete rows: fix that and run again to resume"
            ) from None
        self._pending = []

    def _check_still_here(self, columns: tuple[str, ...]) -> None:
        """The path must still name the open file: a deleted table is recreated with this
        run's rows (logged as an error); a replaced one is refused, its rows rescued."""
        try:
            same = os.path.samestat(os.fstat(self._fd), os.stat(self.path))
        except FileNotFoundError:
            same = None
        if same:
            return
        if same is None:
            try:
                fd = os.open(self.path, os.O_RDWR | os.O_CREAT | os.O_EXCL, 0o644)
            except FileExistsError:
                fd = None
            if fd is not None:
                os.close(self._fd)
                self._fd = fd
                if fcntl is not None:
                    fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
                log.error(
                    "%s was deleted during the run: recreated it with this run's %d "
                    "rows; rows from before this run are not in it",
                    self.path,
                    len(self._written),
                )
                self._pending = list(self._written)
                self._recreated = True
                return
        rescue = self.path.with_name(f"{self.path.name}.rescued-{int(time.time())}.csv")
        with open(rescue, "wb") as handle:
            handle.write(line(columns).encode("utf-8") + b"".join(self._written))
        raise TableError(
            f"{self.path}: replaced by another file during the run; left it "
            f"alone and wrote this run's {len(self._written)} rows to {rescue}"
        )

    def close(self, discard_if_new: bool = False) -> None:
        """Release the table. discard_if_new: a table this open created and that is still
        empty goes, with a lock file this open created (a failed run leaves nothing)."""
        if discard_if_new and self._created[0] and not self._written:
            try:
                if os.fstat(self._fd).st_size == 0 and os.path.samestat(
                    os.fstat(self._fd), os.stat(self.path)
                ):
                    os.unlink(self.path)
                    if self._created[1]:
                        os.unlink(self.path.with_name(self.path.name + ".lock"))
            except OSError:
                pass
        for fd in (self._fd, self._lock_fd):
            try:
                os.close(fd)
            except OSError:
                pass

    def __enter__(self) -> "EpisodeTable":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def _read_header(handle, path: Path) -> tuple[tuple[str, ...] | None, int, bytes]:
    """(columns or None for an empty file, offset after the header, a header line that
    still needs its newline (b"\n") or b""). Refuses a file that is not a table."""
    first = handle.readline()
    body = first[len(BOM) :] if first.startswith(BOM) else first
    if not first:
        return None, 0, b""
    complete = body.endswith(b"\n")
    text = decode(body[:-1] if complete else body)
    header = record(text) if text is not None else None
    why = header_problem(header, REQUIRED_COLUMNS)
    if not complete and not why and header[-1] not in (CHECK_COLUMN, BASE_COLUMNS[-1]):
        why = "its only line is an unfinished header"
    if not complete and why:
        standard = line(header_for({}) + (CHECK_COLUMN,))[:-1]
        cut = BASE_COLUMNS.index(PROVENANCE_COLUMNS[0])
        if torn_header(body, standard, line(BASE_COLUMNS[:cut])[:-1] + ","):
            return None, -1, b""  # the first write was cut in its header: empty the file
    if why:
        if text is None and complete:
            why = "not UTF-8 text"
        raise TableError(
            f"{path}: {why}; not an episode table of this project, so it is "
            "left untouched: choose another file"
        )
    return tuple(header), len(first), b"" if complete else b"\n"


def _repair(fd: int, path: Path, cut: int, fixed: bytes) -> None:
    """Truncate the file to `cut` bytes and append `fixed`; fsynced."""
    try:
        os.ftruncate(fd, cut)
        if fixed:
            os.lseek(fd, 0, os.SEEK_END)
            _os_write(fd, fixed)
        os.fsync(fd)
    except OSError as exc:
        code = errno.errorcode.get(exc.errno or 0, "")
        raise TableError(f"{path}: cannot repair the last line: {exc.strerror or code}") from None


def _check_and_repair(
    fd: int, path: Path
) -> tuple[tuple[str, ...] | None, dict[str, str], dict[str, tuple[str, ...]]]:
    """Check the whole file (`runners.sweeps.table_format`), then repair what is after
    the last newline (the only change). Returns (header or None for an empty file,
    key -> status of its last row, key -> `REVISION_COLUMNS` values of its last row)."""
    # Binary lines split on b"\n" only, as the writer ends lines (str.splitlines would
    # also split on \x1e, \x85, \u2028, ...); read as a stream: tables can be large.
    with os.fdopen(os.dup(fd), "rb") as handle:
        handle.seek(0)
        columns, start, fix_header = _read_header(handle, path)
        if columns is None:
            if start < 0:
                log.warning("%s: removed a header torn in the first write", path)
                _repair(fd, path, 0, b"")
            return None, {}, {}
        last: dict[str, str] = {}
        revision: dict[str, tuple[str, ...]] = {}
        at = [columns.index(c) if c in columns else None for c in REVISION_COLUMNS]
        index, status_at = columns.index("episode_key"), columns.index("status")
        crashed_at = columns.index("crashed") if "crashed" in columns else None

        def take(parsed: list[str]) -> bool:
            if not parsed[index]:
                return False
            crashed = parsed[crashed_at] if crashed_at is not None else ""
            last[parsed[index]] = normalized(parsed[status_at], crashed)
            revision[parsed[index]] = revision_of(
                {c: parsed[i] for c, i in zip(REVISION_COLUMNS, at) if i is not None}
            )
            return True

        if fix_header:
            log.warning("%s: the header had no final newline; added it", path)
            _repair(fd, path, start, fix_header)
            return columns, {}, {}
        cut, tail = check_lines(handle, path, columns, take, start)
    if tail:
        if tail_is_row(tail, columns, take):
            log.warning("%s: the last row had no final newline; added it", path)
            _repair(fd, path, cut + len(tail), b"\n")
        else:
            log.warning(
                "%s: removed a torn last line (%d bytes, an interrupted write): %r",
                path,
                len(tail),
                tail[:200],
            )
            _repair(fd, path, cut, b"")
    return columns, last, revision
