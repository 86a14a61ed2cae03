"""Episode statuses, and reading tables written by older versions of the testbed.

Status contract (docs/sweeps.md, "The table"): "ok" means the episode finished; a vehicle collision
is an outcome of a finished episode (`crashed` = true). Failures say why in `error`:
"killed" (the process died: signal, segfault, exit without a result), "timeout",
"error" (the episode raised). Reports count failures apart, never as safe episodes.

Tables written before this contract used "crashed" for both a collision and a dead
process: an old "crashed" row with `crashed` true is a finished collision, one with
`crashed` empty is a failure ("killed").
"""

from __future__ import annotations

from typing import Any, Mapping

OK = "ok"
FAILURES = ("killed", "timeout", "error")
STATUSES = (OK,) + FAILURES


def _true(value: Any) -> bool:
    return str(value).strip().lower() in ("true", "1", "yes")


def normalized(status: Any, crashed: Any) -> str:
    """The status under the current contract of a row's (status, crashed) cells."""
    status = "" if status is None else str(status).strip()
    if status == "crashed":  # the old, ambiguous status
        return OK if _true(crashed) else "killed"
    return status


def finished(row: Mapping[str, Any]) -> bool:
    """True if the row is a finished episode (status ok, or an old collision row)."""
    return normalized(row.get("status"), row.get("crashed")) == OK


def latest(df):
    """pandas: the last row per episode_key (the table keeps history, the last row wins),
    with old statuses normalized; tables without episode_key are returned as they are."""
    df = df.copy()
    if "status" in df.columns:
        crashed = df["crashed"] if "crashed" in df.columns else [None] * len(df)
        df["status"] = [normalized(s, c) for s, c in zip(df["status"], crashed)]
    if "episode_key" in df.columns:
        df = df.drop_duplicates("episode_key", keep="last")
    return df.reset_index(drop=True)
