"""What a part of `raqmdp reproduce` is (`Study`: its name as `--only` takes it, its
sizes in the paper's run and in `--quick`, its episode table, the files it writes, which
episodes it runs and what it writes from their rows), what every part gets (`Run`) and
how one runs (`run_study`). Every study's episodes go through the one `run_episodes`, so
every study resumes as `--resume` says. The studies themselves: `runners.paper.studies`.
"""

from __future__ import annotations

import os
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

from ..sweeps.episodes import run_episode
from ..sweeps.scenarios import identify
from ..sweeps.sweep import run_configs
from . import exp2


@dataclass
class Run:
    """What every study gets: where to write, how much to run, and the run's record
    (`info`, written to run_info.json: a study's sizes, episodes and wall time)."""

    out_dir: Path
    quick: bool
    workers: int | None
    resume: str
    info: dict
    progress: bool = True
    quiet: bool = False

    def sizes(self, study: Study) -> dict:
        return study.quick if self.quick else study.full

    def say(self, message: str) -> None:
        if not self.quiet:
            print(f"raqmdp reproduce: {message}", file=sys.stderr, flush=True)


# (configs, what run_info.json records of the study's sizes) from the run and the sizes
Episodes = Callable[[Run, dict], "tuple[list[dict], dict]"]
# what the study writes from the rows of its table (None: a study without episodes)
Outputs = Callable[[Run, dict, "Path | None"], None]


@dataclass(frozen=True)
class Study:
    """One part of `raqmdp reproduce`.

    full, quick: its sizes (seeds, values, candidates, beliefs; None: the part's full
    list) in the paper's run and in `--quick` (every size smaller: docs/sweeps.md, "A
    quick reproduce"). table: its episode table in the output folder, None for a study
    that runs no episodes (the allocation study decides recorded beliefs). episodes:
    which episodes it runs (None with no table); outputs: what it writes from them.
    """

    name: str
    full: dict
    quick: dict
    table: str | None
    writes: tuple[str, ...]
    episodes: Episodes | None
    outputs: Outputs


def run_study(study: Study, run: Run) -> None:
    """Run the study's missing episodes (as run.resume says), then write its outputs."""
    sizes = run.sizes(study)
    path = None
    if study.table is not None and study.episodes is not None:
        configs, record = study.episodes(run, sizes)
        path = run_episodes(run, configs, study.table, study.name, **record)
    study.outputs(run, sizes, path)


def run_episodes(run: Run, configs: list[dict], name: str, label: str, **record) -> Path:
    """Run the missing episodes of one study into out_dir/name; record the study's sizes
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
    run.say(
        f"{label}: {summary.total} episodes ({summary.skipped} {done}, "
        f"{summary.ran} ran, {summary.failed} failed) in {wall:.0f} s -> {path}"
    )
    entry = run.info.setdefault(label, {})
    entry.update({"episodes": summary.total, "quick": run.quick, **record})
    if summary.ran:
        entry["episodes_ran_last"] = summary.ran
        entry["episodes_wall_s_last"] = round(wall, 1)
        entry["workers"] = run.workers or cpus()
    return path


def cpus() -> int:
    return os.cpu_count() or 1


def traces(configs: dict[str, dict]) -> dict[str, list[dict]]:
    """Each planner's per-step trace of one episode (the figures'), in this process."""
    return {planner: run_episode(cfg, keep_trace=True)[1] for planner, cfg in configs.items()}


def paper_seed() -> int:
    """Experiment 2's noise seed of the paper's own realization (Table 2, Fig. 3)."""
    from raqmdp.cosim.scenario import load_scenario
    from raqmdp.perception import SensorParams, paper_realization_seed

    return paper_realization_seed(SensorParams(**load_scenario(exp2.SCENARIO).sensor))
