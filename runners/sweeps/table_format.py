"""The episode table's line format, and the check of a whole file before it is appended to.

A table is UTF-8 CSV, one physical line per record, lines ended by "\\n" only, written by
Python's csv writer (minimal quoting) so that every line is the writer's own rendering of
its record. A table made by this version ends its header with the column `row_crc32`;
each row then ends with the CRC-32 (zlib, 8 lowercase hex digits) of the bytes of its
line before that field, comma included. A line whose CRC does not match was torn or
edited, even when it kept its field count. To keep a line edited by hand, empty its
row_crc32 field: a complete line with an empty CRC is read as such (a torn last line
never is, it has no newline). Tables without the column (written before) are
read and appended to as before, without the CRC.

The check (`check_file`) reads the whole file and refuses with `TableError`, naming the
file and line, anything the writer would not have written: not UTF-8, a NUL byte, a line
that is not exactly the writer's rendering of its record (a stray quote inside a field),
a wrong field count, a CRC that does not match, a duplicate or missing header column. A
UTF-8 byte-order mark before the header is accepted and kept. The only repairs are of
the bytes after the last newline: a complete record (with a matching CRC where the table
has the column) gets its newline, anything else is removed; a header missing only its
newline gets it; a header torn in the first write (a prefix of the header this version
writes, with no newline) is emptied, which leaves a new table.
"""

from __future__ import annotations

import csv
import io
import zlib
from typing import Any, Callable, Iterable

CHECK_COLUMN = "row_crc32"
BOM = b"\xef\xbb\xbf"


class TableError(RuntimeError):
    """The output file cannot be used as an episode table (not one, malformed, locked,
    not writable); the message names the file and says why."""


def cell(value: Any) -> str:
    if value is None:
        return ""
    text = value if isinstance(value, str) else str(value)  # str(float) round-trips
    return text.replace("\r\n", " ").replace("\n", " ").replace("\r", " ").replace("\0", " ")


def line(values: Iterable[Any]) -> str:
    """One CSV line of the values (cells: `cell`), "\\n" ended."""
    buffer = io.StringIO()
    csv.writer(buffer, lineterminator="\n").writerow([cell(v) for v in values])
    return buffer.getvalue()


def crc(body: bytes) -> str:
    return f"{zlib.crc32(body):08x}"


def encode_row(values: list[Any], checked: bool) -> bytes:
    """A row's line as bytes; `checked`: `values` holds every column but the last, which
    becomes the CRC of the line before it."""
    text = line(values).encode("utf-8")
    if not checked:
        return text
    body = text[:-1] + b","
    return body + crc(body).encode() + b"\n"


def record(text: str) -> list[str] | None:
    """The one CSV record of a physical line, if the line is exactly the writer's
    rendering of it (no stray quote, no NUL, no carriage return but a CRLF line end of
    an old table), else None."""
    text = text[:-1] if text.endswith("\r") else text
    if "\0" in text or "\r" in text:
        return None
    try:
        records = list(csv.reader([text], strict=True))
    except csv.Error:
        return None
    if len(records) != 1 or line(records[0]) != text + "\n":
        return None
    return records[0]


def crc_matches(raw: bytes) -> bool:
    """True if a line (without its newline) ends in the CRC of the bytes before it."""
    cut = raw.rfind(b",") + 1
    return cut > 0 and raw[cut:].rstrip(b"\r") == crc(raw[:cut]).encode()


def decode(raw: bytes) -> str | None:
    try:
        return raw.decode("utf-8")
    except UnicodeDecodeError:
        return None


def header_problem(header: list[str] | None, required: tuple[str, ...]) -> str | None:
    if header is None or len(set(header)) != len(header) or any(c not in header for c in required):
        return "no episode-table header (it needs the columns " + ", ".join(required) + ")"
    if CHECK_COLUMN in header and header[-1] != CHECK_COLUMN:
        after = len(header) - 1 - header.index(CHECK_COLUMN)
        return (
            f"the header has {after} extra column(s) after {CHECK_COLUMN}, which must be its last"
        )
    return None


def _count_message(path, number: int, fields: int, columns: int, rest: Iterable[bytes]) -> str:
    """A field-count mismatch at line `number`: a header with an extra (or missing)
    column when every row agrees on another count, else that line."""
    counts = {fields}
    for raw in rest:
        parsed = record(decode(raw.rstrip(b"\n")) or "")
        counts.add(len(parsed) if parsed is not None else -1)
    if number == 2 and len(counts) == 1:
        what = "an extra column" if columns > fields else "a missing column"
        return (
            f"{path}: the header (line 1) has {columns} columns but every row has "
            f"{fields} fields: the header has {what}; the file is unchanged: fix the "
            "header, then run again"
        )
    return (
        f"{path}: line {number} is malformed ({fields} CSV fields where the header has "
        f"{columns}); the file is unchanged: fix or delete that line, then run again"
    )


def check_lines(
    handle, path, columns: tuple[str, ...], take: Callable[[list[str]], bool], start: int
) -> tuple[int, bytes]:
    """Check every line after the header; `take(record)` accepts a record's content.
    Returns (offset after the last complete line, the bytes after it)."""
    checked = columns[-1] == CHECK_COLUMN
    cut, number = start, 1
    for raw in handle:
        number += 1
        if not raw.endswith(b"\n"):
            return cut, raw
        text = decode(raw[:-1])
        parsed = record(text) if text is not None else None
        if parsed is not None and len(parsed) != len(columns):
            raise TableError(_count_message(path, number, len(parsed), len(columns), handle))
        why = "" if parsed is not None else "not one UTF-8 CSV record as the writer writes it"
        if not why and checked and parsed[-1] and not crc_matches(raw[:-1]):
            why = f"its {CHECK_COLUMN} does not match the line: torn or edited after it was written"
        if not why and not take(parsed):
            why = "no episode_key"
        if why:
            raise TableError(
                f"{path}: line {number} is malformed ({why}; an episode-table row is one "
                f"UTF-8 line of {len(columns)} CSV fields); the file is unchanged: fix or "
                "delete that line, then run again"
            )
        cut += len(raw)
    return cut, b""


def tail_is_row(tail: bytes, columns: tuple[str, ...], take: Callable[[list[str]], bool]) -> bool:
    """Whether the bytes after the last newline are a complete row (it gets its newline)
    rather than a torn write (removed)."""
    text = decode(tail)
    parsed = record(text) if text is not None else None
    if parsed is None or len(parsed) != len(columns):
        return False
    if columns[-1] == CHECK_COLUMN and not crc_matches(tail):
        return False
    return take(parsed)


def torn_header(raw: bytes, full_header: str, before_extras: str) -> bool:
    """A file holding only a prefix of a header this version writes (no newline): the
    first write was cut before the header ended. `full_header`: the standard header;
    `before_extras`: its columns up to where a first row's own columns go."""
    text = decode(raw)
    return text is not None and (
        0 < len(text) < len(full_header)
        and full_header.startswith(text)
        or text.startswith(before_extras)
    )
