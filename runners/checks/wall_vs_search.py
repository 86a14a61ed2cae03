"""An episode's wall time against its search time, from the tables' own columns (issue 22).

`python -m runners.checks.wall_vs_search [FOLDER] [--against OTHER_FOLDER]`: for every
*_episodes.csv of FOLDER (default results/), the episodes (each its last row, as the
tables' summaries count them: a table keeps earlier revisions' rows too), the sum of
wall_s, the search time estimated as decisions x decision_ms_median, their ratio (target
1.3), and the sum of wall_s / workers (what the part costs on that many cores); with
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
    df = latest(pd.read_csv(path, low_memory=False))
    df = df[df["status"] == "ok"] if "status" in df else df
    search = (df["decisions"].fillna(0) * df["decision_ms_median"].fillna(0) / 1e3).sum()
    wall = df["wall_s"].sum()
    return {
        "episodes": len(df),
        "wall_s": wall,
        "search_s": search,
        "ratio": wall / search if search > 0 else float("nan"),
    }


def report(folder: Path, against: Path | None, workers: int) -> list[str]:
    lines = [
        f"{'table':34} {'episodes':>8} {'wall_s':>8} {'search_s':>8} {'ratio':>6} "
        f"{'wall/' + str(workers):>8}" + ("   against: wall_s ratio" if against else "")
    ]
    total = {"wall_s": 0.0, "search_s": 0.0, "old_wall_s": 0.0, "old_search_s": 0.0}
    for path in sorted(folder.glob("*_episodes.csv")):
        f = table_figures(path)
        line = (
            f"{path.stem:34} {f['episodes']:8d} {f['wall_s']:8.0f} {f['search_s']:8.0f} "
            f"{f['ratio']:6.2f} {f['wall_s'] / workers:8.0f}"
        )
        total["wall_s"] += f["wall_s"]
        total["search_s"] += f["search_s"]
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
        f"{total['wall_s'] / workers:8.0f}"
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
