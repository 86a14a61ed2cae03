"""`raqmdp reproduce`: both experiments of the paper, the calibration search of the cost
weights (runners/paper/calibrate.py) and experiment 1's sensitivity study (runners/paper/sensitivity.py),
into results/.

Episodes run through the sweep machinery (warm worker processes, resumable tables), the
per-step traces of the figures in this process, then tables, figures and
results/README.md (every claim of the paper with our numbers and a verdict) are written.
"""

from __future__ import annotations

import json
import logging
import platform
import sys
import time
from datetime import datetime, timezone
from pathlib import Path

from . import (allocation_study, calibrate, exp1, exp2, exp3, exp4, intention_study,
               network_study, risk_study, sensitivity)
from .claims import write_readme
from ..sweeps.episodes import run_episode
from ..sweeps.scenarios import identify
from ..sweeps.sweep import SweepInterrupted, run_configs
from ..sweeps.table import provenance

log = logging.getLogger(__name__)

SEEDS_E1, SEEDS_E1_QUICK = 10, 3
SEEDS_E2, SEEDS_E2_QUICK = 50, 10
OFFSET_SEEDS, OFFSET_SEEDS_QUICK = 10, 3


def _say(message: str) -> None:
    print(f"raqmdp reproduce: {message}", file=sys.stderr, flush=True)


def _run(configs: list[dict], path: Path, workers: int | None, label: str, info: dict,
         resume: str = "revision") -> None:
    """Run the missing episodes; record their wall time only when some ran.

    resume "revision" (the default): only rows of this revision (git_sha, library
    versions) count as done, so the committed tables of another revision are simulated
    again; "any": every finished row counts (regenerate the reports from the tables).
    """
    start = time.time()
    summary = run_configs(configs, path, workers=workers, progress=sys.stderr.isatty(),
                          source=label, timeout_s=900.0, check_scenario=identify,
                          resume=resume)
    wall = time.time() - start
    done = "already done" if resume == "any" else "already done at this revision"
    _say(f"{label}: {summary.total} episodes ({summary.skipped} {done}, "
         f"{summary.ran} ran, {summary.failed} failed) in {wall:.0f} s -> {path}")
    entry = info.setdefault(label, {})
    entry["episodes"] = summary.total
    if summary.ran:
        entry["episodes_ran_last"] = summary.ran
        entry["episodes_wall_s_last"] = round(wall, 1)
        entry["workers"] = workers or _cpus()


def _traces(configs: dict[str, dict]) -> dict[str, list[dict]]:
    return {planner: run_episode(cfg, keep_trace=True)[1] for planner, cfg in configs.items()}


def _paper_seed() -> int:
    from raqmdp.cosim.scenario import load_scenario
    from raqmdp.perception import SensorParams, paper_realization_seed

    return paper_realization_seed(SensorParams(**load_scenario(exp2.SCENARIO).sensor))


def _exp1(out_dir: Path, quick: bool, workers, resume: str, info: dict) -> None:
    path = out_dir / "exp1_episodes.csv"
    _run(exp1.configs(SEEDS_E1_QUICK if quick else SEEDS_E1, quick), path, workers,
         "exp1", info, resume)
    df = exp1._load(path)
    tables = exp1.summaries(df, out_dir)
    exp1.figure1(tables["by_range"], out_dir)
    exp1.speed_figure(_traces(exp1.trace_configs(0)), out_dir, 0)
    info["exp1"].update({"quick": quick, "seeds": SEEDS_E1_QUICK if quick else SEEDS_E1})


def _exp2(out_dir: Path, quick: bool, workers, resume: str, info: dict) -> None:
    paper_seed = _paper_seed()
    seeds = exp2.mc_seeds(SEEDS_E2_QUICK if quick else SEEDS_E2, paper_seed)
    path = out_dir / "exp2_episodes.csv"
    _run(exp2.configs(seeds, OFFSET_SEEDS_QUICK if quick else OFFSET_SEEDS, quick),
         path, workers, "exp2", info, resume)
    df = exp2._load(path)
    exp2.table2(df, paper_seed, out_dir)
    exp2.mc_summary(df, out_dir)
    exp2.offset_sweep(df, out_dir)
    exp2.distributions(df, out_dir)
    exp2.speed_figure(_traces({p: exp2.base(p, paper_seed) for p in exp2.PLANNERS}),
                      out_dir, paper_seed)
    info["exp2"].update({"quick": quick, "seeds": len(seeds), "paper_seed": paper_seed})


def _calibration(out_dir: Path, quick: bool, workers, resume: str, info: dict) -> None:
    path = out_dir / "exp1_calibration_episodes.csv"
    _run(calibrate.configs(), path, workers, "calibration", info, resume)
    table = calibrate.score(sensitivity.load(path))
    calibrate.write(table, out_dir)
    info["calibration"].update({"best_is_default": calibrate.best_is_default(table)})


def _sensitivity(out_dir: Path, quick: bool, workers, resume: str, info: dict) -> None:
    seeds = sensitivity.SEEDS_QUICK if quick else sensitivity.SEEDS
    path = out_dir / "exp1_sensitivity_episodes.csv"
    _run(sensitivity.configs(seeds), path, workers, "sensitivity", info, resume)
    sensitivity.write(sensitivity.load(path), out_dir)
    info["sensitivity"].update({"quick": quick, "seeds": seeds})


def _risk(out_dir: Path, quick: bool, workers, resume: str, info: dict) -> None:
    seeds = exp2.mc_seeds(SEEDS_E2_QUICK if quick else SEEDS_E2, _paper_seed())
    e1 = risk_study.SEEDS_E1_QUICK if quick else risk_study.SEEDS_E1
    path = out_dir / "risk_episodes.csv"
    _run(risk_study.configs(e1, seeds), path, workers, "risk", info, resume)
    risk_study.write(risk_study.load(path), out_dir)
    info["risk"].update({"quick": quick, "exp1_seeds": e1, "exp2_seeds": len(seeds)})


def _exp3(out_dir: Path, quick: bool, workers, resume: str, info: dict) -> None:
    path = out_dir / "exp3_episodes.csv"
    _run(exp3.configs(quick), path, workers, "exp3", info, resume)
    exp3.write(exp3.load(path), out_dir)
    info["exp3"].update({"quick": quick, "seeds": exp3.SEEDS_QUICK if quick else exp3.SEEDS})


def _intention(out_dir: Path, quick: bool, workers, resume: str, info: dict) -> None:
    seeds = intention_study.SEEDS_QUICK if quick else intention_study.SEEDS
    path = out_dir / "intention_episodes.csv"
    _run(intention_study.configs(seeds), path, workers, "intention", info, resume)
    intention_study.write(intention_study.load(path), out_dir)
    info["intention"].update({"quick": quick, "seeds": seeds})


def _network(out_dir: Path, quick: bool, workers, resume: str, info: dict) -> None:
    """Experiment 2's planners on curved-ramp, paired by seed with experiment 2's rows."""
    seeds = exp2.mc_seeds(SEEDS_E2_QUICK if quick else SEEDS_E2, _paper_seed())
    path = out_dir / "exp2_curved_ramp_episodes.csv"
    _run(network_study.configs(seeds), path, workers, "network", info, resume)
    straight = out_dir / "exp2_episodes.csv"
    if straight.exists():
        network_study.write(network_study.load(path), network_study.load(straight), out_dir)
    else:
        _say("network: no exp2_episodes.csv to compare with (run --only exp2 first)")
    info["network"].update({"quick": quick, "seeds": len(seeds)})


def _exp4(out_dir: Path, quick: bool, workers, resume: str, info: dict) -> None:
    """The hazard library (issue 19): its own wall time beside the others'."""
    seeds = exp4.SEEDS_QUICK if quick else exp4.SEEDS
    path = out_dir / "exp4_episodes.csv"
    _run(exp4.configs(seeds), path, workers, "exp4", info, resume)
    exp4.write(exp4.load(path), out_dir)
    info["exp4"].update({"quick": quick, "seeds": seeds, "hazards": list(exp4.hazards())})


def _allocation(out_dir: Path, quick: bool, workers, resume: str, info: dict) -> None:
    start_s = time.time()
    beliefs = allocation_study.load_beliefs()
    allocation_study.write(allocation_study.run(beliefs), out_dir)
    info["allocation"] = {"beliefs": len(beliefs), "wall_s": round(time.time() - start_s, 1)}
    _say(f"allocation: {info['allocation']['beliefs']} recorded beliefs in "
         f"{info['allocation']['wall_s']:.0f} s")


PARTS = {"exp1": _exp1, "exp2": _exp2, "calibration": _calibration,
         "sensitivity": _sensitivity, "risk": _risk, "exp3": _exp3,
         "intention": _intention, "network": _network, "exp4": _exp4,
         "allocation": _allocation}


def reproduce(out_dir: Path, quick: bool = False, workers: int | None = None,
              only: str | None = None, resume: str = "revision") -> int:
    out_dir.mkdir(parents=True, exist_ok=True)
    start = time.time()
    info_path = out_dir / "run_info.json"
    info = json.loads(info_path.read_text()) if info_path.exists() else {}
    try:
        for name, part in PARTS.items():
            if only in (None, name):
                part(out_dir, quick, workers, resume, info)
    except SweepInterrupted as exc:
        _say(f"{exc}")
        return 128 + exc.signum
    prov = provenance()
    info.update({"finished_at": datetime.now(timezone.utc).isoformat(timespec="seconds"),
                 "command": "raqmdp reproduce" + (" --quick" if quick else "")
                 + (f" --only {only}" if only else "")
                 + (f" --resume {resume}" if resume != "revision" else ""),
                 "last_wall_s": round(time.time() - start, 1), "host_cpus": _cpus(),
                 "python": platform.python_version(), **prov})
    info_path.write_text(json.dumps(info, indent=2) + "\n")
    write_readme(out_dir, info)
    _say(f"done in {time.time() - start:.0f} s; see {out_dir / 'README.md'}")
    return 0


def _cpus() -> int:
    import os
    return os.cpu_count() or 1
