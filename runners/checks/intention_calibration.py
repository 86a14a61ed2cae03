"""Record the intention estimate over seeds, for its reliability table (docs/intention.md).

    python -m runners.checks.intention_calibration --seeds 100:160 \
        --out tests/data/intention_calibration.json

Runs highway-ramp-yield at yield_share 0.5 with RA-QMDP not modelling the intention
(intention none: the EV's driving does not depend on the estimate) and 2,000 queries, and
stores per seed the true intention (mv_yields), whether the merger passed the merge point
behind the EV, and p(yield) 1, 2 and 3 s after the start. `reliability` bins such records.
"""

from __future__ import annotations

import argparse
import json
import sys

import numpy as np

from raqmdp.planning.intention import INTENTION_COLUMNS

CONFIG = {
    "scenario": "highway-ramp-yield",
    "planner": "ra-qmdp",
    "yield_share": 0.5,
    "queries": 2000,
    "intention": "none",
}
PROBES = ("p_yield_1s", "p_yield_2s", "p_yield_3s")


def record(seeds) -> list[dict]:
    from ..sweeps.episodes import run_episode

    rows = []
    for seed in seeds:
        row = run_episode({**CONFIG, "seed": int(seed)})
        rows.append({"seed": int(seed), **{k: row[k] for k in INTENTION_COLUMNS}})
    return rows


def reliability(records: list[dict], bins: int = 5) -> list[dict]:
    """Per bin of predicted p (all probe times pooled): count, mean p, observed yield
    frequency."""
    p = np.array([r[k] for r in records for k in PROBES], dtype=float)
    y = np.array([bool(r["mv_yields"]) for r in records for _ in PROBES], dtype=float)
    index = np.clip((p * bins).astype(int), 0, bins - 1)
    out = []
    for b in range(bins):
        mask = index == b
        out.append(
            {
                "bin": f"[{b / bins:.1f}, {(b + 1) / bins:.1f})",
                "n": int(mask.sum()),
                "mean_p": float(p[mask].mean()) if mask.any() else None,
                "observed": float(y[mask].mean()) if mask.any() else None,
            }
        )
    return out


def expected_calibration_error(table: list[dict]) -> float:
    n = sum(row["n"] for row in table)
    return sum(row["n"] * abs(row["mean_p"] - row["observed"]) for row in table if row["n"]) / n


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", default="100:160", help="FIRST:END (END excluded)")
    parser.add_argument("--out", help="write the records here (JSON)")
    args = parser.parse_args(argv)
    first, _, end = args.seeds.partition(":")
    records = record(range(int(first), int(end)))
    if args.out:
        with open(args.out, "w") as f:
            json.dump({"config": CONFIG, "records": records}, f, indent=1)
    table = reliability(records)
    for row in table:
        print(row)
    print("ECE", round(expected_calibration_error(table), 4))
    return 0


if __name__ == "__main__":
    sys.exit(main())
