"""The experiments' episodes come from the grid files in runners/grids/ (one source): a
grid's axes, with some replaced (the seeds, or --quick's shorter lists)."""

from __future__ import annotations

from pathlib import Path

from ..sweeps.grid_file import load_grid

GRID_DIR = Path(__file__).resolve().parents[1] / "grids"


def grid_configs(name: str, **replace_axes: tuple) -> list[dict]:
    """The configs of grid file `name`, with the axes named in replace_axes replaced
    ("seeds" names the seed axis)."""
    grid = load_grid(GRID_DIR / name)
    swap = {("seed" if k == "seeds" else k): v for k, v in replace_axes.items()}
    unknown = set(swap) - {k for k, _ in grid.axes}
    if unknown:
        raise ValueError(f"{name}: no axis {sorted(unknown)[0]!r} to replace")
    axes = tuple((k, tuple(swap.get(k, values))) for k, values in grid.axes)
    return type(grid)(grid.path, axes, grid.timeout_s).configs()


def axis(name: str, key: str) -> tuple:
    """The values of one axis of grid file `name`."""
    return dict(load_grid(GRID_DIR / name).axes)[key]
