"""The parts of `raqmdp reproduce`, in the order they run (`STUDIES`), each one `Study`
entry: its name as `--only` takes it, its sizes in the paper's run and in `--quick`, its
episode table, the files it writes, which episodes it runs and what it writes from them.
"""

from __future__ import annotations

import time
from pathlib import Path

from ..sweeps.progress import Progress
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
from .study import Run, Study, paper_seed, traces

SEEDS_E1 = 10
SEEDS_E2 = 50
OFFSET_SEEDS = 10


def _exp1_episodes(run: Run, sizes: dict) -> tuple[list[dict], dict]:
    return exp1.configs(sizes["seeds"], run.quick), {"seeds": sizes["seeds"]}


def _exp1_outputs(run: Run, sizes: dict, path: Path | None) -> None:
    tables = exp1.summaries(exp1._load(path), run.out_dir)
    exp1.figure1(tables["by_range"], run.out_dir)
    exp1.speed_figure(traces(exp1.trace_configs(0)), run.out_dir, 0)


def _exp2_episodes(run: Run, sizes: dict) -> tuple[list[dict], dict]:
    seed = paper_seed()
    seeds = exp2.mc_seeds(sizes["seeds"], seed)
    configs = exp2.configs(seeds, sizes["offset_seeds"], run.quick)
    return configs, {
        "seeds": len(seeds),
        "offset_seeds": sizes["offset_seeds"],
        "paper_seed": seed,
    }


def _exp2_outputs(run: Run, sizes: dict, path: Path | None) -> None:
    df, seed = exp2._load(path), paper_seed()
    exp2.table2(df, seed, run.out_dir)
    exp2.mc_summary(df, run.out_dir)
    exp2.offset_sweep(df, run.out_dir)
    exp2.distributions(df, run.out_dir)
    exp2.speed_figure(traces({p: exp2.base(p, seed) for p in exp2.PLANNERS}), run.out_dir, seed)


EXP1 = Study(
    "exp1",
    full={"seeds": SEEDS_E1},
    quick={"seeds": 2},
    table="exp1_episodes.csv",
    writes=(
        "exp1_range_summary.csv",
        "exp1_range_summary.md",
        "exp1_table1.csv",
        "exp1_table1.md",
        "exp1_detection_width.csv",
        "exp1_detection_width.md",
        "exp1_fig1_velocity_jerk.png",
        "exp1_speed_r60.png",
    ),
    episodes=_exp1_episodes,
    outputs=_exp1_outputs,
)
EXP2 = Study(
    "exp2",
    full={"seeds": SEEDS_E2, "offset_seeds": OFFSET_SEEDS},
    quick={"seeds": 8, "offset_seeds": 2},
    table="exp2_episodes.csv",
    writes=(
        "exp2_table2.csv",
        "exp2_table2.md",
        "exp2_mc_summary.csv",
        "exp2_mc_summary.md",
        "exp2_paired.csv",
        "exp2_offset_sweep.csv",
        "exp2_offset_sweep.md",
        "exp2_offset_sweep.png",
        "exp2_distributions.png",
        "exp2_fig3_speed.png",
    ),
    episodes=_exp2_episodes,
    outputs=_exp2_outputs,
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


def _calibration_episodes(run: Run, sizes: dict) -> tuple[list[dict], dict]:
    cands = nearest_candidates(sizes["candidates"])
    ranges = sizes["ranges"] or exp1.ranges_m()
    record = {"candidates": len(cands), "seeds": 1, "ranges": list(ranges)}
    return calibrate.configs(cands, ranges), record


def _calibration_outputs(run: Run, sizes: dict, path: Path | None) -> None:
    ranges = sizes["ranges"] or exp1.ranges_m()
    table = calibrate.score(sensitivity.load(path), ranges)
    calibrate.write(table, run.out_dir, ranges)
    run.info["calibration"]["best_is_default"] = calibrate.best_is_default(table)


def _sensitivity_episodes(run: Run, sizes: dict) -> tuple[list[dict], dict]:
    seeds, keep = sizes["seeds"], sizes["configurations"]
    configs = [
        c
        for c in sensitivity.configs(seeds)
        if keep is None
        or any(c["cost_profile"] == p and c.get("phantom", ph) == ph for p, ph in keep)
    ]
    shown = "all" if keep is None else [f"{p}/*/{ph}" for p, ph in keep]
    return configs, {"seeds": seeds, "configurations": shown}


def _risk_episodes(run: Run, sizes: dict) -> tuple[list[dict], dict]:
    seeds = exp2.mc_seeds(sizes["exp2_seeds"], paper_seed())
    e1 = sizes["exp1_seeds"]
    return risk_study.configs(e1, seeds), {"exp1_seeds": e1, "exp2_seeds": len(seeds)}


def _exp3_episodes(run: Run, sizes: dict) -> tuple[list[dict], dict]:
    seeds, yield_seeds, dense = sizes["seeds"], sizes["yield_seeds"], sizes["dense_densities"]

    def kept(c: dict) -> bool:
        if c["scenario"] == exp3.YIELD_SCENARIO:
            return yield_seeds is None or c["seed"] < yield_seeds
        return c["seed"] < seeds and (
            dense is None
            or c["scenario"] != "dense-highway"
            or float(c["traffic_density"]) in dense
        )

    configs = [c for c in exp3.configs(run.quick or seeds < exp3.SEEDS) if kept(c)]
    return configs, {
        "seeds": seeds,
        "yield_seeds": yield_seeds or "all",
        "dense_densities": list(dense or ()) or "all",
    }


def _network_episodes(run: Run, sizes: dict) -> tuple[list[dict], dict]:
    seeds = exp2.mc_seeds(sizes["seeds"], paper_seed())
    return network_study.configs(seeds), {"seeds": len(seeds)}


def _network_outputs(run: Run, sizes: dict, path: Path | None) -> None:
    """Experiment 2's planners on curved-ramp, paired by seed with experiment 2's rows."""
    straight = run.out_dir / "exp2_episodes.csv"
    if straight.exists():
        network_study.write(network_study.load(path), network_study.load(straight), run.out_dir)
    else:
        run.say("network: no exp2_episodes.csv to compare with (run --only exp2 first)")


def _exp4_episodes(run: Run, sizes: dict) -> tuple[list[dict], dict]:
    """The hazard library (issue 19): its own wall time beside the others'."""
    seeds = sizes["seeds"]
    return exp4.configs(seeds), {"seeds": seeds, "hazards": list(exp4.hazards())}


def belief_subset(beliefs: list, n: int | None) -> list:
    """n of the recorded beliefs, evenly spread over the file (its scenarios in turn)."""
    if n is None or n >= len(beliefs):
        return list(beliefs)
    step = len(beliefs) / n
    return [beliefs[int(i * step)] for i in range(n)]


def _allocation_outputs(run: Run, sizes: dict, path: Path | None) -> None:
    """No episode table: the study decides the recorded beliefs here."""
    start_s = time.time()
    recorded = allocation_study.load_beliefs()
    beliefs = belief_subset(recorded, sizes["beliefs"])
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
    run.say(
        f"allocation: {len(beliefs)} of {len(recorded)} recorded beliefs in "
        f"{run.info['allocation']['wall_s']:.0f} s"
    )


CALIBRATION = Study(
    "calibration",
    full={"candidates": None, "ranges": None},  # None: every candidate, every range
    quick={"candidates": 6, "ranges": (40.0, 60.0, 80.0, 120.0)},
    table="exp1_calibration_episodes.csv",
    writes=("exp1_calibration.csv", "exp1_calibration.md"),
    episodes=_calibration_episodes,
    outputs=_calibration_outputs,
)
SENSITIVITY = Study(
    "sensitivity",
    full={"seeds": sensitivity.SEEDS, "configurations": None},  # (cost_profile, phantom)
    quick={"seeds": 1, "configurations": (("calibrated", "at-range"),)},
    table="exp1_sensitivity_episodes.csv",
    writes=("exp1_sensitivity.csv", "exp1_sensitivity.md", "exp1_sensitivity.png"),
    episodes=_sensitivity_episodes,
    outputs=lambda run, sizes, path: sensitivity.write(sensitivity.load(path), run.out_dir),
)
RISK = Study(
    "risk",
    full={"exp1_seeds": risk_study.SEEDS_E1, "exp2_seeds": SEEDS_E2},
    quick={"exp1_seeds": 1, "exp2_seeds": 4},
    table="risk_episodes.csv",
    writes=("risk_measures.csv", "risk_measures.md", "risk_measures.png"),
    episodes=_risk_episodes,
    outputs=lambda run, sizes, path: risk_study.write(risk_study.load(path), run.out_dir),
)
EXP3 = Study(
    "exp3",
    full={"seeds": exp3.SEEDS, "yield_seeds": None, "dense_densities": None},
    quick={"seeds": 1, "yield_seeds": 4, "dense_densities": (10.0,)},
    table="exp3_episodes.csv",
    writes=("exp3_lanes.csv", "exp3_lanes.md", "exp3_yield.csv", "exp3_speed_ttc.png"),
    episodes=_exp3_episodes,
    outputs=lambda run, sizes, path: exp3.write(exp3.load(path), run.out_dir),
)
INTENTION = Study(
    "intention",
    full={"seeds": intention_study.SEEDS},
    quick={"seeds": 3},
    table="intention_episodes.csv",
    writes=("intention.csv", "intention.md", "intention.png"),
    episodes=lambda run, sizes: (
        intention_study.configs(sizes["seeds"]),
        {"seeds": sizes["seeds"]},
    ),
    outputs=lambda run, sizes, path: intention_study.write(intention_study.load(path), run.out_dir),
)
NETWORK = Study(
    "network",
    full={"seeds": SEEDS_E2},
    quick={"seeds": 4},
    table="exp2_curved_ramp_episodes.csv",
    writes=("exp2_curved_ramp.csv", "exp2_curved_ramp.md"),
    episodes=_network_episodes,
    outputs=_network_outputs,
)
EXP4 = Study(
    "exp4",
    full={"seeds": exp4.SEEDS},
    quick={"seeds": 2},
    table="exp4_episodes.csv",
    writes=("exp4_hazards.csv", "exp4_hazards.md", "exp4_paired.csv", "exp4_rates.png"),
    episodes=_exp4_episodes,
    outputs=lambda run, sizes, path: exp4.write(exp4.load(path), run.out_dir),
)
ALLOCATION = Study(
    "allocation",
    full={"beliefs": None},  # None: every recorded belief
    quick={"beliefs": 40},
    table=None,
    writes=("allocation.csv", "allocation.md", "allocation.png"),
    episodes=None,
    outputs=_allocation_outputs,
)

STUDIES = (EXP1, EXP2, CALIBRATION, SENSITIVITY, RISK, EXP3, INTENTION, NETWORK, EXP4, ALLOCATION)
