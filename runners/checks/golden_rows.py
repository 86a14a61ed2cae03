"""Do episodes give the same rows as when the golden rows were written? (issue 23: the
episode loop as one stepping core, driven by `run_episode` and by `raqmdp.envs`.)

    python -m runners.checks.golden_rows            # re-run CASES, compare with the file
    python -m runners.checks.golden_rows --write    # (re)write tests/data/golden_rows.json

Each case is a `runners.sweeps.episodes.run_episode` config; every column is compared
exactly except the timing ones and the provenance (`IGNORED`). Prints the differing
columns per case and "k/n rows identical"; exit status 1 if any differs.
tests/cosim/test_golden_rows.py runs the same comparison.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

GOLDEN = Path(__file__).resolve().parents[2] / "tests" / "data" / "golden_rows.json"
IGNORED = ("decision_ms_median", "decision_ms_max", "raqmdp_version", "git_sha")
SMALL = {"queries": 300, "depth": 8}  # a short search: the loop is checked, not the tree
CASES: tuple[dict, ...] = tuple(
    {
        "scenario": scenario,
        "planner": planner,
        "seed": seed,
        **(SMALL if planner.startswith(("ra-", "mcts")) else {}),
    }
    for scenario, seed in (
        ("stationary-object", 1),
        ("highway-ramp", 2),
        ("stationary-object-lanes", 1),
        ("hazard-cut-out", 1),
    )
    for planner in ("ra-qmdp", "mcts-p0", "mcts-noisy", "sumo", "idm")
)


def _plain(value):
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def row_of(config: dict) -> dict:
    from ..sweeps.episodes import run_episode

    row = run_episode(dict(config))
    return {k: _plain(v) for k, v in row.items() if k not in IGNORED}


def differences(want: dict, got: dict) -> list[str]:
    keys = sorted(set(want) | set(got))
    return [f"{k}: {want.get(k)!r} -> {got.get(k)!r}" for k in keys if want.get(k) != got.get(k)]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m runners.checks.golden_rows")
    parser.add_argument("--write", action="store_true", help="write the golden rows")
    args = parser.parse_args(argv)
    rows = [{"config": c, "row": row_of(c)} for c in CASES]
    if args.write:
        GOLDEN.write_text(json.dumps(rows, indent=1, sort_keys=True) + "\n")
        print(f"wrote {len(rows)} rows to {GOLDEN}")
        return 0
    golden = {
        json.dumps(r["config"], sort_keys=True): r["row"] for r in json.loads(GOLDEN.read_text())
    }
    same = 0
    for r in rows:
        diff = differences(golden[json.dumps(r["config"], sort_keys=True)], r["row"])
        same += not diff
        for line in diff:
            print(f"{r['config']}: {line}")
    print(f"{same}/{len(rows)} rows identical")
    return 0 if same == len(rows) else 1


if __name__ == "__main__":
    sys.exit(main())
