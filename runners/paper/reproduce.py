"""`raqmdp reproduce`: both experiments of the paper, the calibration search of the cost
weights (runners/paper/calibrate.py), experiment 1's sensitivity study
(runners/paper/sensitivity.py) and the other studies (`PARTS`), into results/.

Episodes run through the sweep machinery (warm worker processes, resumable tables, a
progress line per part), the per-step traces of the figures in this process, then tables,
figures and README.md (every claim of the paper with our numbers and a verdict, and the
revisions and seed counts of every table) are written. `--quick` runs every part smaller
(`QUICK`) into results-quick/ and refuses the committed results/.
"""

from __future__ import annotations

import json
import logging
import platform
import sys
import time
from dataclasses import dataclass
from datetime import datetime, timezone
from pathlib import Path

from ..sweeps.episodes import run_episode
from ..sweeps.progress import Progress
from ..sweeps.scenarios import identify
from ..sweeps.sweep import SweepInterrupted, run_configs
from ..sweeps.table import provenance
from . import (
    allocation_study,
    calibrate,
    exp1,
    exp2,
    exp3,
    exp4,
    intention_study,
    network_study,
    risk_study,
    sensitivity,
)
from .results_readme import write_readme

log = logging.getLogger(__name__)

SEEDS_E1, SEEDS_E1_QUICK = 10, 3
SEEDS_E2, SEEDS_E2_QUICK = 50, 10
OFFSET_SEEDS, OFFSET_SEEDS_QUICK = 10, 3
QUICK_DIR = "results-quick"  # --quick's default folder (gitignored), never results/
COMMITTED_DIR = Path(__file__).resolve().parents[2] / "results"


@dataclass(frozen=True)
class Sizes:
    """How much of each part runs. `FULL` is the paper's run; `QUICK` keeps every part
    with fewer seeds, values, candidates and beliefs (docs/sweeps.md, "A quick
    reproduce": budget per part). None: the part's full list."""

    exp1_seeds: int = SEEDS_E1
    exp2_seeds: int = SEEDS_E2
    offset_seeds: int = OFFSET_SEEDS
    calibration_candidates: int | None = None  # the default's nearest candidates
    calibration_ranges: tuple | None = None
    sensitivity_seeds: int = sensitivity.SEEDS
    sensitivity_configurations: tuple | None = None  # (cost_profile, phantom) pairs
    risk_exp1_seeds: int = risk_study.SEEDS_E1
    risk_exp2_seeds: int = SEEDS_E2
    exp3_seeds: int = exp3.SEEDS
    exp3_yield_seeds: int | None = None
    exp3_dense_densities: tuple | None = None
    intention_seeds: int = intention_study.SEEDS
    network_seeds: int = SEEDS_E2
    exp4_seeds: int = exp4.SEEDS
    beliefs: int | None = None


FULL = Sizes()
QUICK = Sizes(
    exp1_seeds=2,
    exp2_seeds=8,
    offset_seeds=2,
    calibration_candidates=6,
    calibration_ranges=(40.0, 60.0, 80.0, 120.0),
    sensitivity_seeds=1,
    sensitivity_configurations=(("calibrated", "at-range"),),
    risk_exp1_seeds=1,
    risk_exp2_seeds=4,
    exp3_seeds=1,
    exp3_yield_seeds=4,
    exp3_dense_densities=(10.0,),
    intention_seeds=3,
    network_seeds=4,
    exp4_seeds=2,
    beliefs=40,
)


@dataclass
class Run:
    """What every part gets: where to write, how much to run, and the run's record."""

    out_dir: Path
    quick: bool
    workers: int | None
    resume: str
    info: dict
    progress: bool = True

    @property
    def sizes(self) -> Sizes:
        return QUICK if self.quick else FULL


_QUIET = {"on": False}


def _say(message: str) -> None:
    if not _QUIET["on"]:
        print(f"raqmdp reproduce: {message}", file=sys.stderr, flush=True)


def _run(run: Run, configs: list[dict], name: str, label: str, **record) -> Path:
    """Run the missing episodes of one part into out_dir/name; record the part's sizes
    (`record`), and its wall time when some episodes ran.

    resume "revision" (the default): only rows of this revision (git_sha, library
    versions) count as done, so the committed tables of another revision are simulated
    again; "any": every finished row counts (regenerate the reports from the tables).
    """
    path = run.out_dir / name
    start = time.time()
    summary = run_configs(
        configs,
        path,
        workers=run.workers,
        progress=run.progress,
        source=label,
        timeout_s=900.0,
        check_scenario=identify,
        resume=run.resume,
        progress_label=label,
    )
    wall = time.time() - start
    done = "already done" if run.resume == "any" else "already done at this revision"
    _say(
        f"{label}: {summary.total} episodes ({summary.skipped} {done}, "
        f"{summary.ran} ran, {summary.failed} failed) in {wall:.0f} s -> {path}"
    )
    entry = run.info.setdefault(label, {})
    entry.update({"episodes": summary.total, "quick": run.quick, **record})
    if summary.ran:
        entry["episodes_ran_last"] = summary.ran
        entry["episodes_wall_s_last"] = round(wall, 1)
        entry["workers"] = run.workers or _cpus()
    return path


def _traces(configs: dict[str, dict]) -> dict[str, list[dict]]:
    return {planner: run_episode(cfg, keep_trace=True)[1] for planner, cfg in configs.items()}


def _paper_seed() -> int:
    from raqmdp.cosim.scenario import load_scenario
    from raqmdp.perception import SensorParams, paper_realization_seed

    return paper_realization_seed(SensorParams(**load_scenario(exp2.SCENARIO).sensor))


def _exp1(run: Run) -> None:
    seeds = run.sizes.exp1_seeds
    path = _run(run, exp1.configs(seeds, run.quick), "exp1_episodes.csv", "exp1", seeds=seeds)
    df = exp1._load(path)
    tables = exp1.summaries(df, run.out_dir)
    exp1.figure1(tables["by_range"], run.out_dir)
    exp1.speed_figure(_traces(exp1.trace_configs(0)), run.out_dir, 0)


def _exp2(run: Run) -> None:
    paper_seed = _paper_seed()
    seeds = exp2.mc_seeds(run.sizes.exp2_seeds, paper_seed)
    path = _run(
        run,
        exp2.configs(seeds, run.sizes.offset_seeds, run.quick),
        "exp2_episodes.csv",
        "exp2",
        seeds=len(seeds),
        offset_seeds=run.sizes.offset_seeds,
        paper_seed=paper_seed,
    )
    df = exp2._load(path)
    exp2.table2(df, paper_seed, run.out_dir)
    exp2.mc_summary(df, run.out_dir)
    exp2.offset_sweep(df, run.out_dir)
    exp2.distributions(df, run.out_dir)
    exp2.speed_figure(
        _traces({p: exp2.base(p, paper_seed) for p in exp2.PLANNERS}), run.out_dir, paper_seed
    )


def nearest_candidates(n: int | None) -> list[dict]:
    """The calibration's candidates, the default profile's weights first, then by how many
    weights differ from them (a quick run keeps the first n: the default and its
    neighbours)."""
    from raqmdp.planning.profiles import DEFAULT_PROFILE, cost_profile

    default = cost_profile(DEFAULT_PROFILE).weights
    steps = {k: list(v) for k, v in calibrate.GRID.items()}

    def distance(cand: dict) -> tuple:
        moved = [
            abs(steps[k].index(v) - steps[k].index(getattr(default, k[5:])))
            if getattr(default, k[5:]) in steps[k]
            else 9
            for k, v in cand.items()
        ]
        return (sum(m > 0 for m in moved), sum(moved))

    ordered = sorted(calibrate.candidates(), key=distance)  # stable: the grid's order
    return ordered if n is None else ordered[:n]


def _calibration(run: Run) -> None:
    cands = nearest_candidates(run.sizes.calibration_candidates)
    ranges = run.sizes.calibration_ranges or calibrate.RANGES_M
    path = _run(
        run,
        calibrate.configs(cands, ranges),
        "exp1_calibration_episodes.csv",
        "calibration",
        candidates=len(cands),
        seeds=1,
        ranges=list(ranges),
    )
    table = calibrate.score(sensitivity.load(path), ranges)
    calibrate.write(table, run.out_dir, ranges)
    run.info["calibration"]["best_is_default"] = calibrate.best_is_default(table)


def _sensitivity(run: Run) -> None:
    seeds, keep = run.sizes.sensitivity_seeds, run.sizes.sensitivity_configurations
    configs = [
        c
        for c in sensitivity.configs(seeds)
        if keep is None
        or any(c["cost_profile"] == p and c.get("phantom", ph) == ph for p, ph in keep)
    ]
    path = _run(
        run,
        configs,
        "exp1_sensitivity_episodes.csv",
        "sensitivity",
        seeds=seeds,
        configurations="all" if keep is None else [f"{p}/*/{ph}" for p, ph in keep],
    )
    sensitivity.write(sensitivity.load(path), run.out_dir)


def _risk(run: Run) -> None:
    seeds = exp2.mc_seeds(run.sizes.risk_exp2_seeds, _paper_seed())
    e1 = run.sizes.risk_exp1_seeds
    path = _run(
        run,
        risk_study.configs(e1, seeds),
        "risk_episodes.csv",
        "risk",
        exp1_seeds=e1,
        exp2_seeds=len(seeds),
    )
    risk_study.write(risk_study.load(path), run.out_dir)


def _exp3(run: Run) -> None:
    s = run.sizes

    def kept(c: dict) -> bool:
        if c["scenario"] == exp3.YIELD_SCENARIO:
            return s.exp3_yield_seeds is None or c["seed"] < s.exp3_yield_seeds
        dense = s.exp3_dense_densities
        return c["seed"] < s.exp3_seeds and (
            dense is None
            or c["scenario"] != "dense-highway"
            or float(c["traffic_density"]) in dense
        )

    configs = [c for c in exp3.configs(run.quick or s.exp3_seeds < exp3.SEEDS) if kept(c)]
    path = _run(
        run,
        configs,
        "exp3_episodes.csv",
        "exp3",
        seeds=s.exp3_seeds,
        yield_seeds=s.exp3_yield_seeds or "all",
        dense_densities=list(s.exp3_dense_densities or ()) or "all",
    )
    exp3.write(exp3.load(path), run.out_dir)


def _intention(run: Run) -> None:
    seeds = run.sizes.intention_seeds
    path = _run(
        run, intention_study.configs(seeds), "intention_episodes.csv", "intention", seeds=seeds
    )
    intention_study.write(intention_study.load(path), run.out_dir)


def _network(run: Run) -> None:
    """Experiment 2's planners on curved-ramp, paired by seed with experiment 2's rows."""
    seeds = exp2.mc_seeds(run.sizes.network_seeds, _paper_seed())
    path = _run(
        run,
        network_study.configs(seeds),
        "exp2_curved_ramp_episodes.csv",
        "network",
        seeds=len(seeds),
    )
    straight = run.out_dir / "exp2_episodes.csv"
    if straight.exists():
        network_study.write(network_study.load(path), network_study.load(straight), run.out_dir)
    else:
        _say("network: no exp2_episodes.csv to compare with (run --only exp2 first)")


def _exp4(run: Run) -> None:
    """The hazard library (issue 19): its own wall time beside the others'."""
    seeds = run.sizes.exp4_seeds
    path = _run(
        run,
        exp4.configs(seeds),
        "exp4_episodes.csv",
        "exp4",
        seeds=seeds,
        hazards=list(exp4.hazards()),
    )
    exp4.write(exp4.load(path), run.out_dir)


def belief_subset(beliefs: list, n: int | None) -> list:
    """n of the recorded beliefs, evenly spread over the file (its scenarios in turn)."""
    if n is None or n >= len(beliefs):
        return list(beliefs)
    step = len(beliefs) / n
    return [beliefs[int(i * step)] for i in range(n)]


def _allocation(run: Run) -> None:
    start_s = time.time()
    recorded = allocation_study.load_beliefs()
    beliefs = belief_subset(recorded, run.sizes.beliefs)
    bar = Progress(len(beliefs), enabled=run.progress, label="allocation", unit="beliefs")
    try:
        allocation_study.write(
            allocation_study.run(beliefs, run.workers, on_done=lambda: bar.update("ok")),
            run.out_dir,
        )
    finally:
        bar.close()
    run.info["allocation"] = {
        "beliefs": len(beliefs),
        "recorded_beliefs": len(recorded),
        "quick": run.quick,
        "wall_s": round(time.time() - start_s, 1),
    }
    _say(
        f"allocation: {len(beliefs)} of {len(recorded)} recorded beliefs in "
        f"{run.info['allocation']['wall_s']:.0f} s"
    )


PARTS = {
    "exp1": _exp1,
    "exp2": _exp2,
    "calibration": _calibration,
    "sensitivity": _sensitivity,
    "risk": _risk,
    "exp3": _exp3,
    "intention": _intention,
    "network": _network,
    "exp4": _exp4,
    "allocation": _allocation,
}


def warm_up() -> float:
    """Compile (or load) the kernels once in this process before workers start, so two
    workers do not both compile; seconds taken."""
    start = time.time()
    run_episode(exp1.trace_configs(0)["ra-qmdp"])
    return time.time() - start


def refuses(out_dir: Path, quick: bool) -> str | None:
    """Why a --quick run must not write into out_dir (None: it may): the committed
    results/ folder, or any folder holding a full run's tables."""
    if not quick:
        return None
    if out_dir.resolve() == COMMITTED_DIR.resolve():
        return (
            f"--quick does not write into the committed {out_dir}/ (its tables are the "
            f"full run's); its default folder is {QUICK_DIR}/, or give --out-dir"
        )
    info_path = out_dir / "run_info.json"
    if info_path.exists():
        try:
            command = json.loads(info_path.read_text()).get("command", "")
        except (OSError, ValueError):
            command = ""
        if command.startswith("raqmdp reproduce") and "--quick" not in command:
            return (
                f"--out-dir {out_dir}: holds a full run's results ({command!r}); "
                "--quick would mix its rows into them; pick another folder"
            )
    return None


def reproduce(
    out_dir: Path,
    quick: bool = False,
    workers: int | None = None,
    only: str | None = None,
    resume: str = "revision",
    progress: bool = True,
    quiet: bool = False,
) -> int:
    _QUIET["on"] = quiet
    why = refuses(out_dir, quick)
    if why:
        print(f"raqmdp reproduce: {why}", file=sys.stderr)
        return 2
    out_dir.mkdir(parents=True, exist_ok=True)
    start = time.time()
    info_path = out_dir / "run_info.json"
    info = json.loads(info_path.read_text()) if info_path.exists() else {}
    run = Run(out_dir, quick, workers, resume, info, progress and not quiet)
    info["warm_up_s"] = round(warm_up(), 1)
    try:
        for name, part in PARTS.items():
            if only in (None, name):
                part(run)
    except SweepInterrupted as exc:
        _say(f"{exc}")
        return 128 + exc.signum
    prov = provenance()
    info.update(
        {
            "finished_at": datetime.now(timezone.utc).isoformat(timespec="seconds"),
            "command": "raqmdp reproduce"
            + (" --quick" if quick else "")
            + (f" --only {only}" if only else "")
            + (f" --resume {resume}" if resume != "revision" else ""),
            "quick": quick,
            "last_wall_s": round(time.time() - start, 1),
            "host_cpus": _cpus(),
            "python": platform.python_version(),
            **prov,
        }
    )
    info_path.write_text(json.dumps(info, indent=2) + "\n")
    write_readme(out_dir, info)
    _say(f"done in {time.time() - start:.0f} s; see {out_dir / 'README.md'}")
    return 0


def _cpus() -> int:
    import os

    return os.cpu_count() or 1
