"""The `raqmdp` command: run, sweep, reproduce, bench.

Bad input gets one line naming the file or flag and what is allowed, exit status 2, no
traceback; nothing already written is touched.
"""

from __future__ import annotations

import argparse
import logging
import os
import sys
from pathlib import Path

from .run_command import UsageError, _backend, cmd_run, flag_type  # noqa: F401
from .sweeps.fields import DECLARATIONS
from .sweeps.inputs import InputError, OneLineParser, number, values_joined

EXIT_BAD_INPUT = 2


# the parts of `raqmdp reproduce`, in order (runners.paper.reproduce.PARTS; a test checks)
REPRODUCE_PARTS = (
    "exp1",
    "exp2",
    "calibration",
    "sensitivity",
    "risk",
    "exp3",
    "intention",
    "network",
    "exp4",
    "allocation",
)


def _fail(message: str) -> int:
    print(f"raqmdp: {message}", file=sys.stderr)
    return EXIT_BAD_INPUT


def _add_field_flags(parser: argparse.ArgumentParser) -> None:
    """One flag per declared field (runners/sweeps/fields.py), named like its column, with
    its rule's choices and its help (what, unit, default; allowed). No argparse default: a
    flag left out leaves the field out of the config (the episode's default applies and
    the episode key is the one without it)."""
    for f in DECLARATIONS:
        if f.name == "scenario":
            continue
        kind = flag_type(f.kind)
        parser.add_argument(
            f.flag,
            *f.aliases,
            dest=f.name,
            type=number(kind.__name__, f.allowed) if kind is not str else str,
            choices=f.choices or None,
            metavar=f.name.split("_")[-1].upper()
            if f.kind == "str"
            else {"int": "N", "flo": "X"}.get(f.kind[:3], "NAME"),
            help=f"{f.help}; allowed: {f.allowed}".replace("%", "%%"),
        )


def _number_flags() -> set[str]:
    """The flags whose value is a number (a negative one is a value, not a flag)."""
    flags = {"--gui-delay", "--timeout", "--workers", "--decisions", "--episodes-per-process"}
    for f in DECLARATIONS:
        if flag_type(f.kind) is not str:
            flags.update((f.flag, *f.aliases))
    return flags


def cmd_sweep(args: argparse.Namespace) -> int:
    from .sweeps.sweep import main_sweep

    return main_sweep(args)


def cmd_reproduce(args: argparse.Namespace) -> int:
    from .paper.reproduce import reproduce

    if args.workers is not None and args.workers < 1:
        raise UsageError(f"--workers {args.workers}: must be an integer >= 1")
    out_dir = Path(args.out_dir or ("results-quick" if args.quick else "results"))
    if out_dir.exists() and not out_dir.is_dir():
        raise UsageError(f"--out-dir {args.out_dir}: is a file; expected a folder")
    from .sweeps.executors import ExecutorError
    from .sweeps.grid_file import GridError
    from .sweeps.table import TableError

    try:
        return reproduce(
            out_dir,
            quick=args.quick,
            workers=args.workers,
            only=args.only,
            resume=args.resume,
            quiet=getattr(args, "quiet", False),
            progress=not args.no_progress,
        )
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
    parser = OneLineParser(
        prog="raqmdp", description="RA-QMDP behavior planning in a SUMO co-simulation testbed"
    )
    common = OneLineParser(add_help=False)  # -v/-q on every subcommand too
    common.add_argument(
        "-v", "--verbose", action="store_true", default=argparse.SUPPRESS, help="log progress"
    )
    common.add_argument(
        "-q", "--quiet", action="store_true", default=argparse.SUPPRESS, help="only errors"
    )
    parser.add_argument("-v", "--verbose", action="store_true", help="log progress")
    parser.add_argument("-q", "--quiet", action="store_true", help="only errors")
    parser.add_argument("--version", action="version", version=f"raqmdp {_version()}")
    sub = parser.add_subparsers(dest="command", required=True)
    _add_run(sub.add_parser("run", help="run one episode and append its row", parents=[common]))
    sweep = sub.add_parser("sweep", help="run a grid of episodes (resumable)", parents=[common])
    from .sweeps.sweep import add_sweep_arguments

    add_sweep_arguments(sweep)
    sweep.set_defaults(func=cmd_sweep)
    _add_reproduce(
        sub.add_parser(
            "reproduce", help="the paper's two experiments into results/", parents=[common]
        )
    )
    plot = sub.add_parser(
        "plot", help="draw one episode from its trace (raqmdp run --trace)", parents=[common]
    )
    plot.add_argument("trace", help="TRACE.csv written by raqmdp run --trace")
    plot.add_argument("--out", help="PNG to write (default: TRACE.png)")
    plot.set_defaults(func=cmd_plot)
    bench = sub.add_parser("bench", help="planner decision timing", parents=[common])
    bench.add_argument("--json", action="store_true", help="one JSON object")
    bench.add_argument(
        "--decisions",
        type=number("int", "an integer >= 1"),
        default=30,
        help="timed decisions per belief",
    )
    bench.add_argument("--quick", action="store_true", help="skip the scaling rows")
    bench.set_defaults(func=cmd_bench)
    return parser


def _add_run(run: argparse.ArgumentParser) -> None:
    """`raqmdp run`'s arguments: SCENARIO, a flag per episode field, and its outputs."""
    run.add_argument(
        "scenario", nargs="?", default=None, help="a folder under sumo_scenarios/ or a path to one"
    )
    _add_field_flags(run)
    run.add_argument(
        "--from",
        dest="from_table",
        metavar="TABLE.csv",
        help="rerun a row of an episode table (with --key): its config columns, "
        "then any flag given here",
    )
    run.add_argument("--key", help="the row's episode_key (with --from)")
    run.add_argument("--out", help="episode table (CSV) to append the row to")
    run.add_argument(
        "--trace",
        help="trace to write: TRACE.csv per step, plus "
        "TRACE.decisions.csv and TRACE.vehicles.csv (long form)",
    )
    run.add_argument("--plot", metavar="PNG", help="also draw the episode (as raqmdp plot)")
    run.add_argument(
        "--gui",
        action="store_true",
        help="watch the episode in sumo-gui (through TraCI; the same episode "
        "and row as the default in-process libsumo)",
    )
    run.add_argument(
        "--gui-delay",
        type=number("float", "a finite number >= 0 [ms]"),
        metavar="MS",
        help="sumo-gui's pause per 0.05 s step [ms] (default 50: real time)",
    )
    run.add_argument(
        "--record",
        metavar="DIR",
        help="with --gui: save one screenshot per decision into DIR "
        "(frame_00000.png, ...) and DIR/episode.mp4 at the end",
    )
    run.set_defaults(func=cmd_run)


def _add_reproduce(rep: argparse.ArgumentParser) -> None:
    rep.add_argument(
        "--quick",
        action="store_true",
        help="every part with fewer seeds, values and candidates (about 3 "
        "minutes on 2 cores; indicative verdicts), into results-quick/",
    )
    rep.add_argument(
        "--out-dir",
        default=None,
        help="output folder (default results/, with --quick results-quick/; "
        "--quick refuses results/ and any folder of a full run)",
    )
    rep.add_argument(
        "--no-progress", action="store_true", help="no progress line per part (-q: none either)"
    )
    rep.add_argument(
        "--workers", type=number("int", "an integer >= 1"), default=None, help="episode processes"
    )
    rep.add_argument(
        "--only",
        choices=REPRODUCE_PARTS,
        default=None,
        help="one part only (calibration: the cost weights' "
        "search; sensitivity: experiment 1's open choices; risk: CVaR and "
        "lcb beside mean-variance; intention: the merger that may yield; "
        "exp3: the lane scenarios, docs/lanes.md; network: experiment 2 on "
        "the real-world-shaped curved-ramp; exp4: the hazard library)",
    )
    rep.add_argument(
        "--resume",
        choices=("revision", "any"),
        default="revision",
        help="which finished rows of the tables count as done: rows of this "
        "revision only (default; a fresh clone simulates every episode), or "
        "any row (rebuild tables and figures from the committed rows)",
    )
    rep.set_defaults(func=cmd_reproduce)


def main(argv: list[str] | None = None) -> int:
    # the command draws into files only: matplotlib's file backend, chosen by the program
    # (a library module never sets it), unless the user's environment names one
    os.environ.setdefault("MPLBACKEND", "Agg")
    parser = build_parser()
    argv = sys.argv[1:] if argv is None else list(argv)
    try:
        args = parser.parse_args(values_joined(argv, _number_flags()))
    except InputError as exc:
        return _fail(str(exc))
    level = (
        logging.ERROR
        if getattr(args, "quiet", False)
        else (logging.INFO if getattr(args, "verbose", False) else logging.WARNING)
    )
    logging.basicConfig(level=level, format="%(levelname)s %(name)s: %(message)s")
    try:
        return int(args.func(args) or 0)
    except UsageError as exc:
        return _fail(str(exc))
    except KeyboardInterrupt:
        print("raqmdp: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
