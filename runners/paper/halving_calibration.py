"""Choosing root_rule "halving"'s settings on the tuning half of the recorded beliefs.

    python -m runners.paper.halving_calibration [--out tests/data/halving_calibration.csv]

Every candidate of `CANDIDATES` (raqmdp.planning.allocation.HalvingSettings) decides every belief
of the tuning half (`allocation_study.halves`) at `QUERIES` queries; each is scored by
its mean regret against the study's 200K-query reference (the same seeds as the study).
The chosen settings are the lowest mean regret, ties to the earlier candidate (Karnin's
own settings come first); `raqmdp.planning.allocation.HALVING` must be them
(tests/planning/test_allocation_halving.py checks it against the committed table). The held-out
half is never decided here.
"""

from __future__ import annotations

import argparse
import itertools
import sys
import time
from dataclasses import asdict
from pathlib import Path

import pandas as pd

from raqmdp.planning.allocation import HalvingSettings

from . import allocation_study as study
from .stats import markdown_table

OUT = Path(__file__).resolve().parents[2] / "tests" / "data" / "halving_calibration.csv"
QUERIES = 5_000  # the target's budget (issue 22)
CANDIDATES = tuple(
    HalvingSettings(first=first, floor=floor, halve=halve, final=final, ties=ties)
    for first, floor, halve, final, ties in itertools.product(
        (0.0, 0.25, 0.5, 0.75), (2, 3), ("ceil", "floor"), ("all", "survivors"), ("keep", "index")
    )
)


def _belief_rows(item) -> list[dict]:
    k, (source, belief, actions) = item
    ref = study.reference(belief, k, actions)
    rows = []
    for c, settings in enumerate(CANDIDATES):
        d = study._decide(belief, QUERIES, k, actions, halving=settings, root_rule="halving")
        rows.append(
            {
                "candidate": c,
                "belief": k,
                "agree": d.action_index == ref.action_index,
                "regret": study.regret_of(ref, d),
            }
        )
    return rows


def search(beliefs, workers: int | None = None) -> pd.DataFrame:
    """Per candidate: its settings, the tuning half's mean regret and agreement at QUERIES,
    and whether it is the chosen one."""
    halves = study.halves(beliefs)
    items = [(k, b) for k, (b, h) in enumerate(zip(beliefs, halves)) if h == "tuning"]
    df = pd.DataFrame(
        [r for rows in study.parallel_map(_belief_rows, items, workers) for r in rows]
    )
    g = df.groupby("candidate").agg(
        beliefs=("belief", "nunique"), regret_mean=("regret", "mean"), agreement=("agree", "mean")
    )
    table = pd.DataFrame([asdict(s) for s in CANDIDATES]).join(g)
    table.insert(0, "candidate", range(len(CANDIDATES)))
    table["queries"] = QUERIES
    best = table.regret_mean.min()
    table["chosen"] = False
    table.loc[int(table[table.regret_mean <= best + 1e-12].candidate.iloc[0]), "chosen"] = True
    return table


def chosen(table: pd.DataFrame) -> HalvingSettings:
    row = table[table.chosen].iloc[0]
    return HalvingSettings(
        first=float(row["first"]),
        floor=int(row["floor"]),
        final=str(row["final"]),
        ties=str(row["ties"]),
        halve=str(row["halve"]),
    )


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m runners.paper.halving_calibration",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--out", default=str(OUT), help=f"the table (default {OUT})")
    parser.add_argument("--workers", type=int, default=None)
    args = parser.parse_args(argv)
    start = time.time()
    table = search(study.load_beliefs(), args.workers)
    table.to_csv(args.out, index=False, float_format="%.6g")
    print(markdown_table(table.sort_values("regret_mean").head(12)))
    print(
        f"chosen: {chosen(table)}; {len(CANDIDATES)} candidates on "
        f"{int(table.beliefs.max())} tuning beliefs in {time.time() - start:.0f} s"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
