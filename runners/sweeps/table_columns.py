"""What an episode table's columns are and which revision wrote a row.

The columns every table has, in order (docs/sweeps.md, "The table"), `header_for` a new
table's header, `provenance()` the code and library versions of this driver, and
`revision_of` the values a resume by revision compares. `runners.sweeps.table` writes
and reads the tables with them.
"""

from __future__ import annotations

import importlib.metadata
import subprocess
from pathlib import Path
from typing import Any, Mapping

from .grid_file import CONFIG_COLUMNS
from .table_format import CHECK_COLUMN, cell

# The columns every episode table has, in this order (docs/sweeps.md, "The table").
METRIC_COLUMNS = (
    "crashed",
    "v_mean_mps",
    "s_star_v_mean_m",
    "max_abs_jerk_mps3",
    "min_gap_m",
    "min_time_headway_s",
    "gap_at_merge_m",
    "headway_at_merge_s",
    "ev_speed_at_merge_mps",
    "mv_speed_at_merge_mps",
    "decisions",
    "decision_ms_median",
    "decision_ms_max",
)
PROVENANCE_COLUMNS = (
    "raqmdp_version",
    "git_sha",
    "git_dirty",
    "sumo_version",
    "numpy_version",
    "numba_version",
    "host",
    "started_at",
    "wall_s",
)
# The columns that say which code and libraries wrote a row: `EpisodeTable.revision`.
REVISION_COLUMNS = (
    "git_sha",
    "git_dirty",
    "raqmdp_version",
    "sumo_version",
    "numpy_version",
    "numba_version",
)
IDENTITY_COLUMNS = ("episode_key", "scenario_dir", "scenario_hash", "status", "error")
BASE_COLUMNS = CONFIG_COLUMNS + IDENTITY_COLUMNS + METRIC_COLUMNS + PROVENANCE_COLUMNS
# A file is an episode table of this project only if its header has all of these.
REQUIRED_COLUMNS = ("scenario", "planner", "seed", "episode_key", "status", "error")


def _version(dist: str) -> str:
    try:
        return importlib.metadata.version(dist)
    except importlib.metadata.PackageNotFoundError:
        return ""


def _git(repo: Path, *args: str) -> str | None:
    try:
        done = subprocess.run(
            ["git", "-C", str(repo), *args], capture_output=True, text=True, timeout=5
        )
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
    repo = Path(__file__).resolve().parents[2]  # runners/sweeps/ -> the checkout
    # Only the source checkout's own repository: an installed copy inside some other
    # git work tree (a venv in a project folder) has no revision of its own.
    top = (
        _git(repo, "rev-parse", "--show-toplevel") if (repo / "pyproject.toml").is_file() else None
    )
    sha = _git(repo, "rev-parse", "HEAD") if top and Path(top).resolve() == repo else None
    # results/ is written by the runs themselves: only code and data changes count.
    dirty = (
        _git(repo, "status", "--porcelain", "--untracked-files=no", "--", ".", ":(exclude)results")
        if sha
        else None
    )
    return {
        "raqmdp_version": version,
        "git_sha": sha or "",
        "git_dirty": "" if dirty is None else str(bool(dirty)),
        "sumo_version": _version("eclipse-sumo") or _version("libsumo"),
        "numpy_version": _version("numpy"),
        "numba_version": _version("numba"),
    }


def revision_of(values: Mapping[str, Any]) -> tuple[str, ...]:
    """The `REVISION_COLUMNS` cells of a row or of `provenance()`, as compared by a
    resume that reuses only this revision's rows ("" for an absent value; SUMO's own
    "SUMO 1.28.0" and the wheel's "1.28.0" are one version)."""
    cells = {c: cell(values.get(c)) for c in REVISION_COLUMNS}
    cells["sumo_version"] = cells["sumo_version"].removeprefix("SUMO ").strip()
    return tuple(cells[c] for c in REVISION_COLUMNS)


def header_for(first_row: dict[str, Any]) -> tuple[str, ...]:
    """Table columns: `BASE_COLUMNS`, with the first row's other keys before provenance."""
    extra = tuple(k for k in first_row if k not in BASE_COLUMNS and k != CHECK_COLUMN)
    cut = BASE_COLUMNS.index(PROVENANCE_COLUMNS[0])
    return BASE_COLUMNS[:cut] + extra + BASE_COLUMNS[cut:]
