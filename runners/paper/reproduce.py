"""`raqmdp reproduce`: both experiments of the paper, the calibration search of the cost
weights (runners/paper/calibrate.py), experiment 1's sensitivity study
(runners/paper/sensitivity.py) and the other studies, into results/: a loop over
`runners.paper.studies.STUDIES` (`PARTS` by name, as `--only` takes them).

Episodes run through the sweep machinery (warm worker processes, resumable tables, a
progress line per part), the per-step traces of the figures in this process, then tables,
figures and README.md (every claim of the paper with our numbers and a verdict, and the
revisions and seed counts of every table) are written. `--quick` runs every part smaller
(each study's `quick` sizes) into results-quick/ and refuses the committed results/.
"""

from __future__ import annotations

import json
import logging
import platform
import sys
import time
from datetime import datetime, timezone
from pathlib import Path

from ..sweeps.episodes import run_episode
from ..sweeps.sweep import SweepInterrupted
from ..sweeps.table import provenance
from . import exp1
from .results_readme import write_readme
from .studies import STUDIES
from .study import Run, cpus, run_study

log = logging.getLogger(__name__)

QUICK_DIR = "results-quick"  # --quick's default folder (gitignored), never results/
COMMITTED_DIR = Path(__file__).resolve().parents[2] / "results"
PARTS = {study.name: study for study in STUDIES}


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
    why = refuses(out_dir, quick)
    if why:
        print(f"raqmdp reproduce: {why}", file=sys.stderr)
        return 2
    out_dir.mkdir(parents=True, exist_ok=True)
    start = time.time()
    info_path = out_dir / "run_info.json"
    info = json.loads(info_path.read_text()) if info_path.exists() else {}
    run = Run(out_dir, quick, workers, resume, info, progress and not quiet, quiet)
    info["warm_up_s"] = round(warm_up(), 1)
    try:
        for study in STUDIES:
            if only in (None, study.name):
                run_study(study, run)
    except SweepInterrupted as exc:
        run.say(f"{exc}")
        return 128 + exc.signum
    info.update(
        {
            "finished_at": datetime.now(timezone.utc).isoformat(timespec="seconds"),
            "command": _command(quick, only, resume),
            "quick": quick,
            "last_wall_s": round(time.time() - start, 1),
            "host_cpus": cpus(),
            "python": platform.python_version(),
            **provenance(),
        }
    )
    info_path.write_text(json.dumps(info, indent=2) + "\n")
    write_readme(out_dir, info)
    run.say(f"done in {time.time() - start:.0f} s; see {out_dir / 'README.md'}")
    return 0


def _command(quick: bool, only: str | None, resume: str) -> str:
    """The command line this run stands for, as run_info.json and the README record it."""
    return (
        "raqmdp reproduce"
        + (" --quick" if quick else "")
        + (f" --only {only}" if only else "")
        + (f" --resume {resume}" if resume != "revision" else "")
    )
