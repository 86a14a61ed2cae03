"""`raqmdp run`: one episode, its row appended to `--out`, its trace to `--trace`.

Everything the user gave is checked before SUMO starts (`check_run`): the config, the
outputs (no two may name one file), the SUMO options and folders. A failed run leaves
nothing behind that it created (no empty table, no lock) and nothing it found changed.
"""

from __future__ import annotations

import argparse
import math
import os
import sys
from pathlib import Path

from .sweeps.fields import BY_NAME, DECLARATIONS
from .sweeps.inputs import InputError, check_distinct_outputs, check_output_dir


class UsageError(Exception):
    """Bad input the user can fix: printed as one line, exit status 2."""


def flag_type(kind: str):
    return int if kind.startswith("int") else float if kind.startswith("float") else str


def _check_output(path: str | None, flag: str) -> None:
    """Refuse an output path that cannot be appended to, before anything runs."""
    if path is None:
        return
    if "\0" in path:
        raise UsageError(f"{flag} {path!r}: holds a NUL byte; expected a file path")
    p = Path(path)
    if p.exists() and p.is_dir():
        raise UsageError(f"{flag} {path}: is a directory; expected a CSV file path")
    parent = p.parent if str(p.parent) else Path(".")
    if not parent.exists():
        raise UsageError(f"{flag} {path}: folder {parent} does not exist")
    if p.exists() and not os.access(p, os.W_OK) or not os.access(parent, os.W_OK):
        raise UsageError(f"{flag} {path}: not writable")


def _table_config(path: str, key: str) -> dict:
    """The config of row `key` of episode table `path` (its last row), from its columns."""
    import pandas as pd

    from .sweeps.statuses import latest

    try:
        df = latest(pd.read_csv(path, dtype=str, keep_default_na=False))
    except (OSError, UnicodeDecodeError, pd.errors.ParserError, pd.errors.EmptyDataError) as exc:
        raise UsageError(f"--from {path}: cannot read it as an episode table ({exc})") from None
    if "episode_key" not in df.columns:
        raise UsageError(f"--from {path}: not an episode table (no episode_key column)")
    hit = df[df["episode_key"] == key]
    if hit.empty:
        raise UsageError(f"--key {key}: no such episode in {path}")
    row = hit.iloc[-1]
    config: dict = {}
    for f in DECLARATIONS:
        text = str(row.get(f.name, "")).strip()
        if text:
            t = flag_type(f.kind)
            config[f.name] = t(float(text)) if t is int else t(text)
        elif f.name in row.index and f.rule is not None and f.rule.inf:
            config[f.name] = math.inf  # rows hold finite numbers: an empty range is unlimited
    folder = str(row.get("scenario_dir", "")).strip()
    if folder and Path(folder).is_dir():
        config["scenario"] = folder  # the folder the row was made from
    return config


def run_config(args: argparse.Namespace) -> dict:
    """The episode config of `raqmdp run`: --from/--key's row, then the flags given."""
    from .sweeps.grid_file import GridError, normalize_value

    config: dict = {}
    if args.from_table is not None or args.key is not None:
        if not (args.from_table and args.key):
            raise UsageError("--from TABLE.csv and --key KEY go together")
        config = _table_config(args.from_table, args.key)
    elif args.scenario is None:
        raise UsageError("SCENARIO is required (or --from TABLE.csv --key KEY)")
    if args.scenario is not None:
        config["scenario"] = args.scenario
    config.setdefault("planner", "ra-qmdp")
    config.setdefault("seed", 0)
    for f in DECLARATIONS:
        value = getattr(args, f.name, None)
        if f.name != "scenario" and value is not None:
            config[f.name] = value
    for name, value in list(config.items()):
        try:
            config[name] = normalize_value(name, value)
        except GridError as exc:
            flag = BY_NAME[name].flag if name != "scenario" else "SCENARIO"
            why = getattr(exc, "why", "bad value").rstrip(":")
            raise UsageError(
                f"{flag} {value!r}: {why}; allowed: {getattr(exc, 'allowed', '')}"
            ) from None
    return config


def _check_gui(args: argparse.Namespace) -> None:
    if args.gui_delay is not None and not (math.isfinite(args.gui_delay) and args.gui_delay >= 0):
        raise UsageError(f"--gui-delay {args.gui_delay!r}: must be a finite number >= 0 [ms]")
    if args.gui_delay is not None and not args.gui:
        raise UsageError(f"--gui-delay {args.gui_delay!r}: only with --gui")
    if args.record is not None and not args.gui:
        raise UsageError(
            f"--record {args.record}: only with --gui (the frames are sumo-gui's screenshots)"
        )
    if (
        args.gui
        and sys.platform.startswith("linux")
        and not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))
    ):
        raise UsageError(
            "--gui: no display (DISPLAY is not set): sumo-gui needs one; run "
            "on a desktop, under xvfb-run, or without --gui"
        )


def output_files(args: argparse.Namespace) -> list[tuple[str, str]]:
    """Every file `raqmdp run` may write, as (flag, path): the table and its lock, the
    trace's three files, the plot."""
    from .episode_plot import sibling

    files: list[tuple[str, str]] = []
    if args.out:
        files += [("--out", args.out), ("--out's lock", str(Path(args.out).resolve()) + ".lock")]
    if args.trace:
        files += [
            ("--trace", args.trace),
            ("--trace's decisions", str(sibling(args.trace, "decisions"))),
            ("--trace's vehicles", str(sibling(args.trace, "vehicles"))),
        ]
    if args.plot:
        files.append(("--plot", args.plot))
    return files


def check_run(args: argparse.Namespace):
    """Check everything `raqmdp run` was given, before SUMO starts; returns the config
    and the scenario's identity."""
    from .sweeps.episodes import build_config, sumo_output_dir
    from .sweeps.scenarios import identify
    from .sweeps.sumo_args import sumo_rejects

    config = run_config(args)
    _check_gui(args)
    for flag, path in (("--out", args.out), ("--trace", args.trace), ("--plot", args.plot)):
        _check_output(path, flag)
    try:
        check_distinct_outputs(output_files(args))
        if "sumo_output_dir" in config:
            check_output_dir(config["sumo_output_dir"], "--sumo-output-dir")
    except InputError as exc:
        raise UsageError(str(exc)) from None
    if config.get("sumo_args"):
        why = sumo_rejects(config["sumo_args"])
        if why:
            raise UsageError(
                f"--sumo-args {config['sumo_args']!r}: {why}; allowed: "
                f"{BY_NAME['sumo_args'].allowed}"
            )
    if config.get("sumo_outputs") and "sumo_output_dir" not in config:
        config["sumo_output_dir"] = str(sumo_output_dir(args.out))
    try:
        identity = identify(config["scenario"])
        build_config(config)
    except ValueError as exc:  # ScenarioError is a ValueError
        raise UsageError(str(exc)) from None
    return config, identity


def cmd_run(args: argparse.Namespace) -> int:
    from .sweeps.table import EpisodeTable, TableError

    config, identity = check_run(args)
    table = None
    if args.out:
        try:  # checked and locked before the episode runs, held until its row is in
            table = EpisodeTable.open(args.out)
        except TableError as exc:
            raise UsageError(str(exc)) from None
    written = False
    try:
        row, trace = _episode_row(args, config, identity, table)
        if table is not None:
            try:
                table.append(row)
            except TableError as exc:
                raise UsageError(str(exc)) from None
        written = True
    finally:
        if table is not None:
            table.close(discard_if_new=not written)
    _write_outputs(args, row, trace)
    print(summary_line(row))
    return 0


def _episode_row(args: argparse.Namespace, config: dict, identity, table):
    """Run the episode; its row (keyed, with provenance) and trace. The scenario must
    be the one identified before: a scenario edited during the episode gives no row."""
    from .sweeps.episodes import run_episode
    from .sweeps.grid_file import episode_key
    from .sweeps.scenarios import identify
    from .sweeps.table import provenance

    prov = provenance()
    try:
        row, trace = run_episode(
            config, keep_trace=True, git_sha=prov["git_sha"], backend=_backend(args)
        )
    except ValueError as exc:
        raise UsageError(f"{config['scenario']}: the episode failed: {exc}") from None
    try:
        after = identify(config["scenario"]).hash
    except ValueError:
        after = None
    if after != identity.hash:
        raise UsageError(
            f"{config['scenario']}: its files changed during the episode "
            f"(scenario_hash {identity.hash} before, {after} after); no row "
            "written: run it again"
        )
    row["status"] = "ok"
    content = table is None or table.content_keys  # an older table keeps name keys
    row["episode_key"] = episode_key(config, identity.hash if content else None)
    row["scenario_dir"], row["scenario_hash"] = identity.folder, identity.hash
    for key, value in prov.items():
        if row.get(key) in (None, ""):
            row[key] = value
    return row, trace


def _write_outputs(args: argparse.Namespace, row: dict, trace) -> None:
    from .episode_plot import plot_trace, write_trace

    if args.plot:
        import tempfile

        with tempfile.TemporaryDirectory() as tmp:
            path = Path(tmp) / "trace.csv"
            write_trace(str(path), trace)
            try:
                plot_trace(path, args.plot, summary_line(row))
            except OSError as exc:
                raise UsageError(
                    f"--plot {args.plot}: cannot write: {exc.strerror or exc}"
                ) from None
    if args.trace:
        try:
            write_trace(args.trace, trace)
        except OSError as exc:
            raise UsageError(f"--trace {args.trace}: cannot write: {exc.strerror or exc}") from None


def _backend(args: argparse.Namespace):
    """libsumo, or sumo-gui through TraCI with --gui (the same episode, watched)."""
    if not args.gui:
        return None
    from raqmdp.cosim.sumo_command import SumoBackend

    return SumoBackend.watch(
        50.0 if args.gui_delay is None else args.gui_delay, record_dir=args.record or ""
    )


def _fmt(value, unit="", digits=2) -> str:
    if value is None or value == "":
        return "-"
    if isinstance(value, float):
        return f"{value:.{digits}f}{unit}"
    return f"{value}{unit}"


def summary_line(row: dict) -> str:
    parts = [
        f"{row['scenario']} {row['planner']} seed={row['seed']}",
        f"status={row['status']}",
        f"v_mean={_fmt(row['v_mean_mps'], ' m/s')}",
        f"max|jerk|={_fmt(row['max_abs_jerk_mps3'], ' m/s^3')}",
        f"min_gap={_fmt(row['min_gap_m'], ' m')}",
    ]
    if row.get("gap_at_merge_m") is not None:
        parts += [
            f"gap@merge={_fmt(row['gap_at_merge_m'], ' m')}",
            f"headway@merge={_fmt(row['headway_at_merge_s'], ' s')}",
        ]
    parts.append(f"decision={_fmt(row['decision_ms_median'], ' ms')} median")
    return "  ".join(parts)
