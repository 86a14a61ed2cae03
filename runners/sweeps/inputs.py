"""Checks of the command line's own input, before anything runs: argument syntax in one
line, output paths that must not name one file, and output folders.

Every check raises `InputError` (a ValueError) with one line naming the flag and what is
allowed; the CLI prints it and exits with status 2.
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path


class InputError(ValueError):
    """Bad command-line input: one line naming the flag, printed by the CLI (exit 2)."""


class OneLineParser(argparse.ArgumentParser):
    """An ArgumentParser whose errors are one line without the usage: `InputError`.

    `--help` and `--version` still print and exit as usual.
    """

    def error(self, message: str):  # type: ignore[override]
        raise InputError(f"{message} (see {self.prog} --help)")


def number(kind: str, allowed: str):
    """An argparse type for an int or float flag whose error says what is allowed."""

    def parse(text: str):
        try:
            if kind == "int":
                return int(text.strip())
            return float(text)
        except ValueError:
            word = "an integer" if kind == "int" else "a number"
            raise argparse.ArgumentTypeError(
                f"{text!r} is not {word}; allowed: {allowed}"
            ) from None

    parse.__name__ = kind  # argparse names the type in some messages
    return parse


def _is_number(word: str) -> bool:
    try:
        float(word)
    except ValueError:
        return False
    return True


def values_joined(
    argv: list[str], flags: set[str], options: frozenset[str] = frozenset({"--sumo-args"})
) -> list[str]:
    """`--flag -5` -> `--flag=-5` for flags that take a number, so that a negative number
    or `-inf` is read as the flag's value (argparse takes `-inf` for an option); and
    `--sumo-args --random` -> `--sumo-args=--random` (its value is options)."""
    out: list[str] = []
    i = 0
    while i < len(argv):
        word = argv[i]
        if word == "--":
            out += argv[i:]
            break
        if (
            i + 1 < len(argv)
            and argv[i + 1].startswith("-")
            and (word in options or word in flags and _is_number(argv[i + 1]))
        ):
            out.append(f"{word}={argv[i + 1]}")
            i += 2
            continue
        out.append(word)
        i += 1
    return out


def _identity(path: Path) -> tuple:
    """What names one file: (st_dev, st_ino) if it exists, else the resolved folder's
    identity and the name case-folded (a folding filesystem gives one file for both)."""
    real = path.resolve()
    try:
        st = os.stat(real)
        return ("inode", st.st_dev, st.st_ino)
    except OSError:
        pass
    try:
        st = os.stat(real.parent)
        return ("name", st.st_dev, st.st_ino, real.name.casefold())
    except OSError:
        return ("path", str(real).casefold())


def _spellings(path: Path) -> set[tuple]:
    """Every identity of a path: the file (resolved), and, where that differs, the
    case-folded name in its folder (a new file beside an existing one of another case)."""
    real = path.resolve()
    names = {_identity(path)}
    try:
        st = os.stat(real.parent)
        names.add(("name", st.st_dev, st.st_ino, real.name.casefold()))
        if real.exists():
            for other in os.listdir(real.parent):  # T.csv given, t.csv exists
                if other.casefold() == real.name.casefold():
                    names.add(_identity(real.parent / other))
    except OSError:
        pass
    return names


def check_distinct_outputs(outputs: list[tuple[str, str]]) -> None:
    """Refuse two outputs (flag, path) that name one file: by spelling (./, .., case),
    symlink or hard link. The same flag may name a file once only as well."""
    seen: dict[tuple, tuple[str, str]] = {}
    for flag, path in outputs:
        for identity in _spellings(Path(path)):
            if identity in seen:
                other_flag, other = seen[identity]
                raise InputError(
                    f"{flag} {path} and {other_flag} {other} name the same file (by "
                    "spelling, case, symlink or hard link); one would overwrite the "
                    "other: give files that are distinct"
                )
        for identity in _spellings(Path(path)):
            seen[identity] = (flag, path)


def check_output_dir(path: str, flag: str) -> None:
    """Refuse a folder for outputs that exists as something else or cannot be made: an
    existing file, a path under a file, a NUL byte, an unwritable parent."""
    allowed = "allowed: a folder path (existing, or one that can be created)"
    if "\0" in path:
        raise InputError(f"{flag} {path!r}: holds a NUL byte; {allowed}")
    p = Path(path)
    if p.exists() and not p.is_dir():
        raise InputError(f"{flag} {path}: exists and is not a folder; {allowed}")
    ancestor = p.resolve()
    while not ancestor.exists():
        ancestor = ancestor.parent
    if not ancestor.is_dir():
        raise InputError(
            f"{flag} {path}: {ancestor} is a file, so the folder cannot be created; {allowed}"
        )
    if not os.access(ancestor, os.W_OK | os.X_OK):
        raise InputError(f"{flag} {path}: {ancestor} is not writable; {allowed}")
