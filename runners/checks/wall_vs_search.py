"""An episode's wall time against its search time, from the tables' own columns (issue 22).

`python -m runners.checks.wall_vs_search [FOLDER] [--against OTHER_FOLDER]`: for every
*_episodes.csv of FOLDER (default results/), the episodes that search (each its last row,
as the tables' summaries count them: a table keeps earlier revisions' rows too), the sum
of wall_s, the search time estimated as decisions x decision_ms_median, their ratio
(target 1.3), and every episode's wall_s / workers (what the part costs on that many cores);
beside, the episodes without a search (`idm`, `sumo`: their wall has nothing to be a
multiple of, so it is counted apart, not in the ratio) and their wall; with
--against, the same tables of another folder beside (e.g. the previous revision's rows),
matched by file name.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import pandas as pd

from ..sweeps.statuses import latest


def table_figures(path: Path) -> dict:
    """The "ok" episodes (each its last row) of a table that search (a behavior planner's
    decisions, decision_ms_median > 0): their count, wall, search and ratio; and how many
    episodes did not search (`idm`, `sumo`: no tree, so no ratio) and their wall."""
    df = latest(pd.read_csv(path, low_memory=False))
    df = df[df["status"] == "ok"] if "status" in df else df
    search = df["decisions"].fillna(0) * df["decision_ms_median"].fillna(0) / 1e3
    searching = search > 0
    wall = df["wall_s"][searching].sum()
    return {
        "episodes": int(searching.sum()),
        "wall_s": wall,
        "search_s": search[searching].sum(),
        "ratio": wall / search[searching].sum() if searching.any() else float("nan"),
        "unsearched": int((~searching).sum()),
        "unsearched_wall_s": df["wall_s"][~searching].sum(),
    }


def report(folder: Path, against: Path | None, workers: int) -> list[str]:
    lines = [
        f"{'table':34} {'episodes':>8} {'wall_s':>8} {'search_s':>8} {'ratio':>6} "
        f"{'wall/' + str(workers):>8} {'no search':>9} {'its wall':>8}"
        + ("   against: wall_s ratio" if against else "")
    ]
    total = dict.fromkeys(("wall_s", "search_s", "all_wall_s", "old_wall_s", "old_search_s"), 0.0)
    for path in sorted(folder.glob("*_episodes.csv")):
        f = table_figures(path)
        line = (
            f"{path.stem:34} {f['episodes']:8d} {f['wall_s']:8.0f} {f['search_s']:8.0f} "
            f"{f['ratio']:6.2f} {(f['wall_s'] + f['unsearched_wall_s']) / workers:8.0f} "
            f"{f['unsearched']:9d} "
            f"{f['unsearched_wall_s']:8.0f}"
        )
        total["wall_s"] += f["wall_s"]
        total["search_s"] += f["search_s"]
        total["all_wall_s"] += f["wall_s"] + f["unsearched_wall_s"]
        other = against / path.name if against else None
        if other is not None and other.exists():
            o = table_figures(other)
            line += f"   {o['wall_s']:8.0f} {o['ratio']:6.2f}"
            total["old_wall_s"] += o["wall_s"]
            total["old_search_s"] += o["search_s"]
        lines.append(line)
    ratio = total["wall_s"] / total["search_s"] if total["search_s"] else float("nan")
    line = (
        f"{'all':34} {'':8} {total['wall_s']:8.0f} {total['search_s']:8.0f} {ratio:6.2f} "
        f"{total['all_wall_s'] / workers:8.0f} {'':9} {'':8}"
    )
    if total["old_search_s"]:
        line += f"   {total['old_wall_s']:8.0f} {total['old_wall_s'] / total['old_search_s']:6.2f}"
    lines.append(line)
    return lines


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m runners.checks.wall_vs_search",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("folder", nargs="?", default="results", type=Path)
    parser.add_argument("--against", type=Path, help="another folder of the same tables")
    parser.add_argument("--workers", type=int, default=2)
    args = parser.parse_args(argv)
    if not args.folder.is_dir():
        print(f"wall_vs_search: {args.folder}: not a folder", file=sys.stderr)
        return 2
    print("\n".join(report(args.folder, args.against, args.workers)))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
