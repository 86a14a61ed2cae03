"""The `raqmdp` command: run, sweep, reproduce, bench.

Bad input gets one line naming the file or flag and what is allowed, exit status 2, no
traceback; nothing already written is touched.
"""

from __future__ import annotations

import argparse
import csv
import logging
import math
import os
import sys
from pathlib import Path

from raqmdp.baselines import PHANTOM_MODELS, PLANNERS
from raqmdp.params import MAX_DEPTH, MAX_QUERIES
from raqmdp.profiles import DEFAULT_PROFILE, profile_names

from .grid import BACKUPS, COST_KEYS

CHOICE_FLAGS = ("cost_profile", "backup", "phantom")  # flags named like their columns
NUMBER_FLAGS = COST_KEYS + ("uct_c",)

EXIT_BAD_INPUT = 2


class UsageError(Exception):
    """Bad input the user can fix: printed as one line, exit status 2."""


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


def _float_arg(name: str, value: float | None, *, low: float | None = None,
               high: float | None = None, strict_low: bool = False, allowed: str = "") -> None:
    if value is None:
        return
    bad = math.isnan(value) or math.isinf(value)
    if low is not None and (value <= low if strict_low else value < low):
        bad = True
    if high is not None and value > high:
        bad = True
    if bad:
        raise UsageError(f"{name} {value!r}: must be {allowed}")


def _same_file(a: str, b: str) -> bool:
    """True if two paths name one file: equal resolved paths, or one inode (hard links)."""
    pa, pb = Path(a).resolve(), Path(b).resolve()
    if pa == pb:
        return True
    try:
        return os.path.samefile(pa, pb)
    except OSError:
        return False


def cmd_run(args: argparse.Namespace) -> int:
    from .episodes import build_config, run_episode
    from .grid import FIELDS, FLOAT_UPPER, GridError, episode_key, normalize_value
    from .scenarios import identify
    from .table import EpisodeTable, TableError, provenance

    _float_arg("--sensor-range", args.sensor_range, low=0.0, strict_low=True,
               allowed="a finite number > 0 [m]")
    _float_arg("--alpha", args.alpha, low=0.0, high=FLOAT_UPPER["alpha"],
               allowed=f"a finite number >= 0 and <= {FLOAT_UPPER['alpha']:g}")
    _float_arg("--epsilon", args.epsilon, low=0.0, high=1.0, allowed="a number in [0, 1]")
    _float_arg("--detection-width", args.detection_width, low=0.0, strict_low=True,
               allowed="a finite number > 0 [m]")
    _float_arg("--speed-noise", args.speed_noise, low=0.0, allowed="a finite number >= 0 [m/s]")
    _float_arg("--gui-delay", args.gui_delay, low=0.0, allowed="a finite number >= 0 [ms]")
    if args.gui_delay is not None and not args.gui:
        raise UsageError(f"--gui-delay {args.gui_delay!r}: only with --gui")
    if args.gui and sys.platform.startswith("linux") and not (
            os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
        raise UsageError("--gui: no display (DISPLAY is not set): sumo-gui needs one; run "
                         "on a desktop, under xvfb-run, or without --gui")
    if args.queries is not None and not 1 <= args.queries <= MAX_QUERIES:
        raise UsageError(f"--queries {args.queries}: must be an integer in [1, {MAX_QUERIES}]")
    if args.depth is not None and not 1 <= args.depth <= MAX_DEPTH:
        raise UsageError(f"--depth {args.depth}: must be an integer in [1, {MAX_DEPTH}]")
    if args.seed < 0:
        raise UsageError(f"--seed {args.seed}: must be an integer >= 0")
    _check_output(args.out, "--out")
    _check_output(args.trace, "--trace")
    if args.out and args.trace and _same_file(args.out, args.trace):
        raise UsageError(f"--trace {args.trace} and --out {args.out} name the same file; "
                         "the trace would overwrite the episode table: give two files")
    config = {"scenario": args.scenario, "planner": args.planner, "seed": args.seed}
    for key, value in (("alpha", args.alpha), ("epsilon", args.epsilon),
                       ("sensor_range_m", args.sensor_range), ("queries", args.queries),
                       ("depth", args.depth), ("detection_width_m", args.detection_width),
                       ("speed_noise_mps", args.speed_noise)):
        if value is not None:
            config[key] = value
    for key in CHOICE_FLAGS + NUMBER_FLAGS:
        value = getattr(args, key)
        if value is not None:
            try:
                config[key] = normalize_value(key, value)
            except GridError:
                raise UsageError(f"--{key.replace('_', '-')} {value!r}: must be "
                                 f"{FIELDS[key][1]}") from None
    try:  # refuse bad input before SUMO starts
        identity = identify(args.scenario)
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
            raise UsageError(f"{args.scenario}: the episode failed: {exc}") from None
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


def _write_trace(path: str, trace: list[dict]) -> None:
    columns: list[str] = []
    for row in trace:
        for key in row:
            if key not in columns:
                columns.append(key)
    tmp = Path(str(path) + ".tmp")
    with open(tmp, "w", newline="") as handle:
        writer = csv.DictWriter(handle, fieldnames=columns)
        writer.writeheader()
        for row in trace:
            writer.writerow({k: ("" if v is None else v) for k, v in row.items()})
    os.replace(tmp, path)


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
    from .sweep import main_sweep
    return main_sweep(args)


def cmd_reproduce(args: argparse.Namespace) -> int:
    from .reproduce import reproduce
    if args.workers is not None and args.workers < 1:
        raise UsageError(f"--workers {args.workers}: must be an integer >= 1")
    out_dir = Path(args.out_dir)
    if out_dir.exists() and not out_dir.is_dir():
        raise UsageError(f"--out-dir {args.out_dir}: is a file; expected a folder")
    from .executors import ExecutorError
    from .grid import GridError
    from .table import TableError
    try:
        return reproduce(out_dir, quick=args.quick, workers=args.workers, only=args.only,
                         resume=args.resume)
    except (GridError, TableError, ExecutorError) as exc:
        raise UsageError(str(exc)) from None


def cmd_bench(args: argparse.Namespace) -> int:
    from .bench import main_bench
    if args.decisions < 1:
        raise UsageError(f"--decisions {args.decisions}: must be an integer >= 1")
    return main_bench(json_output=args.json, decisions=args.decisions, quick=args.quick)


def _version() -> str:
    from raqmdp import __version__
    return __version__


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="raqmdp", description="RA-QMDP behavior planning in a SUMO co-simulation testbed")
    parser.add_argument("-v", "--verbose", action="store_true", help="log progress")
    parser.add_argument("--version", action="version", version=f"raqmdp {_version()}")
    sub = parser.add_subparsers(dest="command", required=True)

    run = sub.add_parser("run", help="run one episode and append its row")
    run.add_argument("scenario", help="a folder under sumo_scenarios/ or a path to one")
    run.add_argument("--planner", choices=PLANNERS, default="ra-qmdp")
    run.add_argument("--alpha", type=float, help="risk aversion alpha of eq. 1 (default 0.01)")
    run.add_argument("--epsilon", type=float, help="root epsilon-greedy (default 1.0)")
    run.add_argument("--sensor-range", type=float, metavar="M",
                     help="sensor range R: 10%% detection probability [m]")
    run.add_argument("--detection-width", type=float, metavar="M",
                     help="width k of the logistic detection curve [m]")
    run.add_argument("--speed-noise", type=float, metavar="MPS",
                     help="initial std of the merging vehicle's speed noise [m/s]")
    run.add_argument("--queries", type=int, help="tree queries per decision (default 20000)")
    run.add_argument("--depth", type=int, help="tree depth in 0.5 s steps (default 15)")
    run.add_argument("--seed", type=int, default=0)
    run.add_argument("--cost-profile", dest="cost_profile", choices=profile_names(),
                     help=f"named cost weights and UCT constant (default {DEFAULT_PROFILE}; "
                          "raqmdp/data/cost_profiles.toml)")
    for key in COST_KEYS:
        run.add_argument("--" + key.replace("_", "-"), dest=key, type=float, metavar="W",
                         help=f"override the profile's {key.removeprefix('cost_')} weight")
    run.add_argument("--uct-c", dest="uct_c", type=float, metavar="C",
                     help="UCT exploration constant C in cost units (default: the profile's)")
    run.add_argument("--backup", choices=BACKUPS, help="tree backup (default max)")
    run.add_argument("--phantom", choices=PHANTOM_MODELS,
                     help="where an undetected stationary object is assumed (default at-range)")
    run.add_argument("--out", help="episode table (CSV) to append the row to")
    run.add_argument("--trace", help="per-step trace (CSV) to write")
    run.add_argument("--gui", action="store_true",
                     help="watch the episode in sumo-gui (through TraCI; the same episode "
                          "and row as the default in-process libsumo)")
    run.add_argument("--gui-delay", type=float, metavar="MS",
                     help="sumo-gui's pause per 0.05 s step [ms] (default 50: real time)")
    run.set_defaults(func=cmd_run)

    sweep = sub.add_parser("sweep", help="run a grid of episodes (resumable)")
    from .sweep import add_sweep_arguments
    add_sweep_arguments(sweep)
    sweep.set_defaults(func=cmd_sweep)

    rep = sub.add_parser("reproduce", help="the paper's two experiments into results/")
    rep.add_argument("--quick", action="store_true", help="fewer seeds and values (minutes)")
    rep.add_argument("--out-dir", default="results", help="output folder (default results/)")
    rep.add_argument("--workers", type=int, default=None, help="episode processes")
    rep.add_argument("--only", choices=("exp1", "exp2", "calibration", "sensitivity"),
                     default=None, help="one part only (calibration: the cost weights' "
                     "search; sensitivity: experiment 1's open choices)")
    rep.add_argument("--resume", choices=("revision", "any"), default="revision",
                     help="which finished rows of the tables count as done: rows of this "
                     "revision only (default; a fresh clone simulates every episode), or "
                     "any row (rebuild tables and figures from the committed rows)")
    rep.set_defaults(func=cmd_reproduce)

    bench = sub.add_parser("bench", help="planner decision timing")
    bench.add_argument("--json", action="store_true", help="one JSON object")
    bench.add_argument("--decisions", type=int, default=30, help="timed decisions per belief")
    bench.add_argument("--quick", action="store_true", help="skip the scaling rows")
    bench.set_defaults(func=cmd_bench)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.INFO if args.verbose else logging.WARNING,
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
