"""Sweep progress on stderr: redrawn in place on a terminal, plain periodic lines otherwise."""

from __future__ import annotations

import sys
import time
from typing import Callable, TextIO


def _duration(seconds: float) -> str:
    seconds = int(round(seconds))
    hours, rest = divmod(seconds, 3600)
    minutes, secs = divmod(rest, 60)
    return f"{hours}h{minutes:02d}m" if hours else f"{minutes}m{secs:02d}s"


class Progress:
    """Counts finished episodes and shows done/total, failures, rate and ETA.

    `total` is the number of episodes this run will execute (skipped ones excluded).
    On a TTY the line is redrawn at most every `redraw_s`; otherwise (a CI log) a plain
    line is written every `line_every_s`, at each further tenth of the episodes and at the
    end. `label` starts the line ("sweep", or a part of `raqmdp reproduce`); `unit` names
    what is counted. `enabled=False` shows nothing.
    """

    def __init__(
        self,
        total: int,
        skipped: int = 0,
        stream: TextIO | None = None,
        enabled: bool = True,
        line_every_s: float = 30.0,
        redraw_s: float = 0.2,
        clock: Callable[[], float] = time.monotonic,
        label: str = "sweep",
        unit: str = "episodes",
    ):
        self.total = total
        self.label = label
        self.unit = unit
        self._tenths_shown = 0
        self._done_shown = -1
        self.skipped = skipped
        self.done = 0
        self.failed = 0
        self._stream = stream if stream is not None else sys.stderr
        self._enabled = enabled
        self._tty = enabled and bool(getattr(self._stream, "isatty", lambda: False)())
        self._interval_s = redraw_s if self._tty else line_every_s
        self._clock = clock
        self._start = clock()
        self._shown_at = self._start

    def line(self) -> str:
        elapsed = self._clock() - self._start
        rate = self.done / elapsed * 60.0 if elapsed > 0 else 0.0
        left = self.total - self.done
        eta = _duration(left / rate * 60.0) if rate > 0 else "?"
        skipped = f" ({self.skipped} already in table)" if self.skipped else ""
        return (
            f"{self.label}: {self.done}/{self.total} {self.unit}{skipped}, "
            f"{self.failed} failed, {rate:.1f}/min, ETA {eta}"
        )

    def update(self, status: str) -> None:
        """Count one finished episode with its status ("ok" or a failure)."""
        self.done += 1
        if status != "ok":
            self.failed += 1
        self.tick()

    def tick(self) -> None:
        """Redraw (TTY) or print a line if it is time to."""
        if not self._enabled:
            return
        tenths = 10 * self.done // self.total if self.total else 0
        if self._clock() - self._shown_at >= self._interval_s or (
            not self._tty and tenths > self._tenths_shown and self.done < self.total
        ):
            self._show()

    def _show(self) -> None:
        self._shown_at = self._clock()
        self._tenths_shown = 10 * self.done // self.total if self.total else 0
        self._done_shown = self.done
        if self._tty:
            self._stream.write("\r" + self.line() + "\x1b[K")
        else:
            self._stream.write(self.line() + "\n")
        self._stream.flush()

    def close(self) -> None:
        """Final line (ends the redrawn line on a TTY)."""
        if self._enabled:
            if self._tty or self._done_shown != self.done:  # no repeated last line in a log
                self._show()
            if self._tty:
                self._stream.write("\n")
                self._stream.flush()
