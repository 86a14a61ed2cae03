"""Golden search cases: the tree's root visits and Q for fixed beliefs, committed as data.

Cases: 3 beliefs (experiment 1 at R = 60 m, experiment 2 with sigma_N = 2 m/s, 8 vehicles
in and beside the lane) x EV speeds 15, 20, 25 m/s x epsilon 0, 0.5, 1 x backup max, mean
= 54 cases, 20K queries, depth 15, the default profile. A change to the search or the
road model that must not change results (a faster kernel, a lane model that reduces to
this one on one lane) is checked against tests/data/golden_search.json: visits exactly,
Q to 1e-9 relative (fastmath may move the last bits).

Regenerate only when the model changes on purpose, and say so in the commit:
    python tests/golden_search.py --write
"""

from __future__ import annotations

import json
import sys
from dataclasses import replace
from pathlib import Path

if __name__ == "__main__":  # run as a script from anywhere: import the checkout's runners
    sys.path.insert(0, str(Path(__file__).resolve().parent.parent))


from raqmdp import PlannerConfig, RAQMDPPlanner
from raqmdp.planning.belief import EgoState
from runners.checks.bench import exp1_belief, exp2_belief, traffic_belief

PATH = Path(__file__).parent / "data" / "golden_search.json"
SPEEDS = (15.0, 20.0, 25.0)
EPSILONS = (0.0, 0.5, 1.0)
BACKUPS = ("max", "mean")


def beliefs():
    return {"exp1": exp1_belief(), "exp2": exp2_belief(), "traffic8": traffic_belief(8)}


def run_case(belief, speed: float, epsilon: float, backup: str) -> dict:
    b = replace(belief, ego=EgoState(belief.ego.position_m, speed, 0.0))
    planner = RAQMDPPlanner(PlannerConfig(epsilon=epsilon, backup=backup, seed=7))
    d = planner.decide(b)
    return {
        "action": int(d.action_index),
        "visits": d.visits.tolist(),
        "q": [[float(x) for x in row] for row in d.q_samples],
    }


def cases():
    for name, belief in beliefs().items():
        for speed in SPEEDS:
            for epsilon in EPSILONS:
                for backup in BACKUPS:
                    key = f"{name}/v{speed:g}/eps{epsilon:g}/{backup}"
                    yield key, belief, speed, epsilon, backup


def main(argv: list[str]) -> int:
    if argv != ["--write"]:
        print(__doc__)
        return 2
    data = {key: run_case(b, v, e, bk) for key, b, v, e, bk in cases()}
    PATH.parent.mkdir(parents=True, exist_ok=True)
    PATH.write_text(json.dumps(data, indent=1, sort_keys=True) + "\n")
    print(f"wrote {len(data)} cases to {PATH}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
