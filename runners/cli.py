"""The `raqmdp` command: run, sweep, reproduce, bench.

Bad input gets one line naming the file or flag and what is allowed, exit status 2, no
traceback; nothing already written is touched.
"""

from __future__ import annotations

import argparse
import logging
import math
import os
import sys
from pathlib import Path


from .sweeps.fields import BY_NAME, DECLARATIONS

EXIT_BAD_INPUT = 2


class UsageError(Exception):
    """Bad input the user can fix: printed as one line, exit status 2."""


# the parts of `raqmdp reproduce`, in order (runners.paper.reproduce.PARTS; a test checks)
REPRODUCE_PARTS = ("exp1", "exp2", "calibration", "sensitivity", "risk", "exp3",
                   "intention", "network", "exp4", "allocation")

def _fail(message: str) -> int:
    print(f"raqmdp: {message}", file=sys.stderr)
    return EXIT_BAD_INPUT


def _check_output(path: str | None, flag: str) -> None:
    """Refuse an output path that cannot be appended to, before anything runs."""
    if path is None:
        return
    p = Path(path)
    if p.exists() and p.is_dir():
        raise UsageError(f"{flag} {path}: is a directory; expected a CSV file path")
    parent = p.parent if str(p.parent) else Path(".")
    if not parent.exists():
        raise UsageError(f"{flag} {path}: folder {parent} does not exist")
    if p.exists() and not os.access(p, os.W_OK) or not os.access(parent, os.W_OK):
        raise UsageError(f"{flag} {path}: not writable")


def _same_file(a: str, b: str) -> bool:
    """True if two paths name one file: equal resolved paths, or one inode (hard links)."""
    pa, pb = Path(a).resolve(), Path(b).resolve()
    if pa == pb:
        return True
    try:
        return os.path.samefile(pa, pb)
    except OSError:
        return False


def _flag_type(kind: str):
    return int if kind.startswith("int") else float if kind.startswith("float") else str


def _add_field_flags(parser: argparse.ArgumentParser) -> None:
    """One flag per declared field (runners/sweeps/fields.py), named like its column."""
    for f in DECLARATIONS:
        if f.name == "scenario":
            continue
        parser.add_argument(f.flag, *f.aliases, dest=f.name, type=_flag_type(f.kind),
                            metavar=f.name.split("_")[-1].upper() if f.kind == "str"
                            else {"int": "N", "flo": "X"}.get(f.kind[:3], "NAME"),
                            help=f"{f.help}; allowed: {f.allowed}".replace("%", "%%"))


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
    config = {}
    for f in DECLARATIONS:
        text = str(row.get(f.name, "")).strip()
        if text:
            t = _flag_type(f.kind)
            config[f.name] = t(float(text)) if t is int else t(text)
    folder = str(row.get("scenario_dir", "")).strip()
    if folder and Path(folder).is_dir():
        config["scenario"] = folder  # the folder the row was made from
    return config


def _run_config(args: argparse.Namespace) -> dict:
    """The episode config of `raqmdp run`: --from/--key's row, then the flags given."""
    from .sweeps.grid import GridError, normalize_value

    config: dict = {}
    if args.from_table or args.key:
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
            raise UsageError(f"{flag} {value!r}: {getattr(exc, 'why', 'bad value')}; "
                             f"allowed: {getattr(exc, 'allowed', '')}") from None
    return config


def cmd_run(args: argparse.Namespace) -> int:
    from .sweeps.episodes import build_config, run_episode
    from .sweeps.grid import episode_key
    from .sweeps.scenarios import identify
    from .sweeps.table import EpisodeTable, TableError, provenance

    config = _run_config(args)
    if args.gui_delay is not None and not (math.isfinite(args.gui_delay)
                                           and args.gui_delay >= 0):
        raise UsageError(f"--gui-delay {args.gui_delay!r}: must be a finite number >= 0 [ms]")
    if args.gui_delay is not None and not args.gui:
        raise UsageError(f"--gui-delay {args.gui_delay!r}: only with --gui")
    if args.gui and sys.platform.startswith("linux") and not (
            os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
        raise UsageError("--gui: no display (DISPLAY is not set): sumo-gui needs one; run "
                         "on a desktop, under xvfb-run, or without --gui")
    _check_output(args.out, "--out")
    _check_output(args.trace, "--trace")
    if args.out and args.trace and _same_file(args.out, args.trace):
        raise UsageError(f"--trace {args.trace} and --out {args.out} name the same file; "
                         "the trace would overwrite the episode table: give two files")
    if config.get("sumo_outputs") and "sumo_output_dir" not in config:
        from .sweeps.episodes import sumo_output_dir
        config["sumo_output_dir"] = str(sumo_output_dir(args.out))
    try:  # refuse bad input before SUMO starts
        identity = identify(config["scenario"])
        build_config(config)
    except ValueError as exc:  # ScenarioError is a ValueError
        raise UsageError(str(exc)) from None
    table = None
    if args.out:
        try:  # checked and locked before the episode runs, held until its row is in
            table = EpisodeTable.open(args.out)
        except TableError as exc:
            raise UsageError(str(exc)) from None
    try:
        prov = provenance()
        try:
            row, trace = run_episode(config, keep_trace=True, git_sha=prov["git_sha"],
                                     backend=_backend(args))
        except ValueError as exc:
            raise UsageError(f"{config['scenario']}: the episode failed: {exc}") from None
        row["status"] = "ok"
        content = table is None or table.content_keys  # an older table keeps name keys
        row["episode_key"] = episode_key(config, identity.hash if content else None)
        row["scenario_dir"], row["scenario_hash"] = identity.folder, identity.hash
        for key, value in prov.items():
            if row.get(key) in (None, ""):
                row[key] = value
        if table is not None:
            try:
                table.append(row)
            except TableError as exc:
                raise UsageError(str(exc)) from None
    finally:
        if table is not None:
            table.close()
    if args.plot:
        import tempfile

        from .episode_plot import plot_trace
        with tempfile.TemporaryDirectory() as tmp:
            path = Path(tmp) / "trace.csv"
            _write_trace(str(path), trace)
            try:
                plot_trace(path, args.plot, _summary_line(row))
            except OSError as exc:
                raise UsageError(f"--plot {args.plot}: cannot write: {exc.strerror or exc}") \
                    from None
    if args.trace:
        try:
            _write_trace(args.trace, trace)
        except OSError as exc:
            raise UsageError(f"--trace {args.trace}: cannot write: {exc.strerror or exc}") \
                from None
    print(_summary_line(row))
    return 0


def _backend(args: argparse.Namespace):
    """libsumo, or sumo-gui through TraCI with --gui (the same episode, watched)."""
    if not args.gui:
        return None
    from raqmdp.cosim.session import SumoBackend
    return SumoBackend.watch(50.0 if args.gui_delay is None else args.gui_delay)


def _write_trace(path: str, trace) -> None:
    from .episode_plot import write_trace
    write_trace(path, trace)


def _fmt(value, unit="", digits=2) -> str:
    if value is None or value == "":
        return "-"
    if isinstance(value, float):
        return f"{value:.{digits}f}{unit}"
    return f"{value}{unit}"


def _summary_line(row: dict) -> str:
    parts = [f"{row['scenario']} {row['planner']} seed={row['seed']}", f"status={row['status']}",
             f"v_mean={_fmt(row['v_mean_mps'], ' m/s')}",
             f"max|jerk|={_fmt(row['max_abs_jerk_mps3'], ' m/s^3')}",
             f"min_gap={_fmt(row['min_gap_m'], ' m')}"]
    if row.get("gap_at_merge_m") is not None:
        parts += [f"gap@merge={_fmt(row['gap_at_merge_m'], ' m')}",
                  f"headway@merge={_fmt(row['headway_at_merge_s'], ' s')}"]
    parts.append(f"decision={_fmt(row['decision_ms_median'], ' ms')} median")
    return "  ".join(parts)


def cmd_sweep(args: argparse.Namespace) -> int:
    from .sweeps.sweep import main_sweep
    return main_sweep(args)


def cmd_reproduce(args: argparse.Namespace) -> int:
    from .paper.reproduce import reproduce
    if args.workers is not None and args.workers < 1:
        raise UsageError(f"--workers {args.workers}: must be an integer >= 1")
    out_dir = Path(args.out_dir)
    if out_dir.exists() and not out_dir.is_dir():
        raise UsageError(f"--out-dir {args.out_dir}: is a file; expected a folder")
    from .sweeps.executors import ExecutorError
    from .sweeps.grid import GridError
    from .sweeps.table import TableError
    try:
        return reproduce(out_dir, quick=args.quick, workers=args.workers, only=args.only,
                         resume=args.resume)
    except (GridError, TableError, ExecutorError) as exc:
        raise UsageError(str(exc)) from None


def cmd_plot(args: argparse.Namespace) -> int:
    from .episode_plot import plot_trace
    out = args.out or (args.trace[:-4] if args.trace.endswith(".csv") else args.trace) + ".png"
    try:
        written = plot_trace(args.trace, out)
    except ValueError as exc:
        raise UsageError(str(exc)) from None
    except OSError as exc:
        raise UsageError(f"--out {out}: cannot write: {exc.strerror or exc}") from None
    print(f"raqmdp plot: wrote {written}")
    return 0


def cmd_bench(args: argparse.Namespace) -> int:
    from .checks.bench import main_bench
    if args.decisions < 1:
        raise UsageError(f"--decisions {args.decisions}: must be an integer >= 1")
    return main_bench(json_output=args.json, decisions=args.decisions, quick=args.quick)


def _version() -> str:
    from raqmdp import __version__
    return __version__


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="raqmdp", description="RA-QMDP behavior planning in a SUMO co-simulation testbed")
    common = argparse.ArgumentParser(add_help=False)  # -v/-q on every subcommand too
    common.add_argument("-v", "--verbose", action="store_true", default=argparse.SUPPRESS,
                        help="log progress")
    common.add_argument("-q", "--quiet", action="store_true", default=argparse.SUPPRESS,
                        help="only errors")
    parser.add_argument("-v", "--verbose", action="store_true", help="log progress")
    parser.add_argument("-q", "--quiet", action="store_true", help="only errors")
    parser.add_argument("--version", action="version", version=f"raqmdp {_version()}")
    sub = parser.add_subparsers(dest="command", required=True)

    run = sub.add_parser("run", help="run one episode and append its row", parents=[common])
    run.add_argument("scenario", nargs="?", default=None,
                     help="a folder under sumo_scenarios/ or a path to one")
    _add_field_flags(run)
    run.add_argument("--from", dest="from_table", metavar="TABLE.csv",
                     help="rerun a row of an episode table (with --key): its config columns, "
                          "then any flag given here")
    run.add_argument("--key", help="the row's episode_key (with --from)")
    run.add_argument("--out", help="episode table (CSV) to append the row to")
    run.add_argument("--trace", help="trace to write: TRACE.csv per step, plus "
                     "TRACE.decisions.csv and TRACE.vehicles.csv (long form)")
    run.add_argument("--plot", metavar="PNG", help="also draw the episode (as raqmdp plot)")
    run.add_argument("--gui", action="store_true",
                     help="watch the episode in sumo-gui (through TraCI; the same episode "
                          "and row as the default in-process libsumo)")
    run.add_argument("--gui-delay", type=float, metavar="MS",
                     help="sumo-gui's pause per 0.05 s step [ms] (default 50: real time)")
    run.set_defaults(func=cmd_run)

    sweep = sub.add_parser("sweep", help="run a grid of episodes (resumable)", parents=[common])
    from .sweeps.sweep import add_sweep_arguments
    add_sweep_arguments(sweep)
    sweep.set_defaults(func=cmd_sweep)

    rep = sub.add_parser("reproduce", help="the paper's two experiments into results/",
                         parents=[common])
    rep.add_argument("--quick", action="store_true", help="fewer seeds and values (minutes)")
    rep.add_argument("--out-dir", default="results", help="output folder (default results/)")
    rep.add_argument("--workers", type=int, default=None, help="episode processes")
    rep.add_argument("--only", choices=REPRODUCE_PARTS,
                     default=None, help="one part only (calibration: the cost weights' "
                     "search; sensitivity: experiment 1's open choices; risk: CVaR and "
                     "lcb beside mean-variance; intention: the merger that may yield; "
                     "exp3: the lane scenarios, docs/lanes.md; network: experiment 2 on "
                     "the real-world-shaped curved-ramp; exp4: the hazard library)")
    rep.add_argument("--resume", choices=("revision", "any"), default="revision",
                     help="which finished rows of the tables count as done: rows of this "
                     "revision only (default; a fresh clone simulates every episode), or "
                     "any row (rebuild tables and figures from the committed rows)")
    rep.set_defaults(func=cmd_reproduce)

    plot = sub.add_parser("plot", help="draw one episode from its trace (raqmdp run --trace)",
                          parents=[common])
    plot.add_argument("trace", help="TRACE.csv written by raqmdp run --trace")
    plot.add_argument("--out", help="PNG to write (default: TRACE.png)")
    plot.set_defaults(func=cmd_plot)

    bench = sub.add_parser("bench", help="planner decision timing", parents=[common])
    bench.add_argument("--json", action="store_true", help="one JSON object")
    bench.add_argument("--decisions", type=int, default=30, help="timed decisions per belief")
    bench.add_argument("--quick", action="store_true", help="skip the scaling rows")
    bench.set_defaults(func=cmd_bench)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    level = logging.ERROR if getattr(args, "quiet", False) else (
        logging.INFO if getattr(args, "verbose", False) else logging.WARNING)
    logging.basicConfig(level=level,
                        format="%(levelname)s %(name)s: %(message)s")
    try:
        return int(args.func(args) or 0)
    except UsageError as exc:
        return _fail(str(exc))
    except KeyboardInterrupt:
        print("raqmdp: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
