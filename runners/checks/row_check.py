"""Do experiments 1 and 2 give the same rows as before a change? Two ways to check.

    python -m runners.checks.row_check [--rows N]
        re-run N sampled rows of each committed table (results/exp1_episodes.csv,
        results/exp2_episodes.csv) at this revision and compare their metrics;
    python -m runners.checks.row_check --against REV TABLE.csv [TABLE.csv ...]
        compare every episode of each table (its last row) with the same episode in the
        table as committed at git revision REV, without simulating; --by-config matches
        episodes by their config columns (those both tables have, but the SUMO output
        folder) instead of `episode_key`, which holds the scenario's content hash: after
        a change to a scenario's files that must not change its episodes (a
        scenario.toml whose [merge] now comes from the net). --from DIR reads the new
        tables from DIR (a `raqmdp reproduce --out-dir DIR` run), each by its file name,
        against the committed TABLE.csv.

A change that must not change the experiments (the multi-lane road model, the sensor model
on every vehicle) is checked this way. Prints the differing metrics per row, and
"k/n rows identical"; exit status 1 if any differs.
"""

from __future__ import annotations

import argparse
import io
import math
import subprocess
import sys
from pathlib import Path

import pandas as pd

KEYS = (
    "scenario",
    "planner",
    "alpha",
    "epsilon",
    "sensor_range_m",
    "seed",
    "speed_noise_mps",
    "ego_start_offset_m",
)
METRICS = (
    "crashed",
    "v_mean_mps",
    "max_abs_jerk_mps3",
    "min_gap_m",
    "min_time_headway_s",
    "headway_at_merge_s",
    "decisions",
    "end_reason",
    "final_gap_m",
)
TABLES = ("results/exp1_episodes.csv", "results/exp2_episodes.csv")
TOLERANCE = 1e-6  # the CSV's rounding


def _missing(x) -> bool:
    return x is None or (isinstance(x, float) and math.isnan(x))


def differences(want: dict, got: dict, metrics=METRICS) -> list[tuple]:
    out = []
    for m in metrics:
        a, b = want.get(m), got.get(m)
        if _missing(a) and _missing(b):
            continue
        try:
            if abs(float(a) - float(b)) > TOLERANCE:
                out.append((m, a, b))
        except (TypeError, ValueError):
            if str(a) != str(b):
                out.append((m, a, b))
    return out


def rerun(n_rows: int) -> int:
    from ..sweeps.episodes import run_episode

    bad = total = 0
    for path in TABLES:
        df = pd.read_csv(path)
        for _, row in (df.sample(n_rows, random_state=1) if len(df) > n_rows else df).iterrows():
            cfg = {k: row[k] for k in KEYS if k in row and not _missing(row[k])}
            cfg["seed"] = int(cfg["seed"])
            diffs = differences(row.to_dict(), run_episode(cfg))
            total += 1
            bad += bool(diffs)
            print(
                cfg["planner"], cfg.get("sensor_range_m"), cfg["seed"], diffs or "SAME", flush=True
            )
    print(f"{total - bad}/{total} rows identical")
    return 1 if bad else 0


def _last(df: pd.DataFrame, columns: list[str] | None = None) -> pd.DataFrame:
    """The last row of each episode, indexed by its episode_key (or by `columns`)."""
    if columns is None:
        return df.drop_duplicates("episode_key", keep="last").set_index("episode_key")
    df = df.assign(_config=df[columns].apply(lambda r: "|".join(map(str, r)), axis=1))
    return df.drop_duplicates("_config", keep="last").set_index("_config")


NOT_MATCHED = ("sumo_output_dir",)  # where SUMO's files went: not what the episode was


def against(
    rev: str, tables: list[str], by_config: bool = False, new_dir: str | None = None
) -> int:
    from ..sweeps.grid_file import CONFIG_COLUMNS

    bad = total = 0
    for table in tables:
        old_text = subprocess.run(
            ["git", "show", f"{rev}:{table}"], capture_output=True, text=True, check=True
        ).stdout
        new_path = Path(new_dir) / Path(table).name if new_dir else Path(table)
        old = pd.read_csv(io.StringIO(old_text), low_memory=False)
        new = pd.read_csv(new_path, low_memory=False)
        columns = (
            [c for c in CONFIG_COLUMNS if c in old and c in new and c not in NOT_MATCHED]
            if by_config
            else None
        )
        old, new = _last(old, columns), _last(new, columns)
        shared = old.index.intersection(new.index)
        for key in shared:
            diffs = differences(old.loc[key].to_dict(), new.loc[key].to_dict())
            total += 1
            if diffs:
                bad += 1
                print(table, key, diffs)
        print(f"{new_path}: {len(shared)} episodes in both ({len(old)} at {rev}, {len(new)} now)")
    print(f"{total - bad}/{total} rows identical")
    return 1 if bad else 0


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m runners.checks.row_check", description=__doc__.splitlines()[0]
    )
    parser.add_argument("--rows", type=int, default=6, help="rows re-run per table")
    parser.add_argument("--against", metavar="REV", help="compare tables with revision REV")
    parser.add_argument(
        "--by-config",
        action="store_true",
        help="with --against: match episodes by their config columns",
    )
    parser.add_argument(
        "--from",
        dest="new_dir",
        metavar="DIR",
        help="with --against: the new tables are DIR/<each table's file name>",
    )
    parser.add_argument("tables", nargs="*", help="tables for --against")
    args = parser.parse_args(argv)
    if args.against:
        return against(args.against, args.tables or list(TABLES), args.by_config, args.new_dir)
    return rerun(args.rows)


if __name__ == "__main__":
    sys.exit(main())
