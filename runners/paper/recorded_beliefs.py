"""The recorded beliefs of the allocation study: RA-QMDP's beliefs from real episodes
of both experiments' scenarios and of the lane scenarios (`EPISODES`), as JSON records
in tests/data/recorded_beliefs.json (`record`, run by `python -m
runners.paper.allocation_study --record`; `load_beliefs` reads them back), and their two
halves (`halves`: settings are tuned on one, judged on the other).
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from raqmdp import Belief, EgoState, ObjectEstimate, RAQMDPPlanner
from raqmdp.actions import ACTION_SPACES
from raqmdp.planning.registry import PlannerContext
from raqmdp.tree.road import Road

BELIEFS_PATH = Path(__file__).resolve().parents[2] / "tests" / "data" / "recorded_beliefs.json"
# The two halves of the beliefs: within each recorded episode, blocks of HALF_BLOCK
# consecutive decisions alternate between them (neighbouring decisions are near copies),
# the first block's half drawn from a generator seeded HALF_SEED, per episode in order.
# Settings are chosen on the "tuning" half only; the figures are the "held-out" half's.
HALF_BLOCK = 5
HALF_SEED = 22
EPISODES = (  # (scenario, extra config, record every n-th decision): RA-QMDP's own episodes
    ("stationary-object", {"sensor_range_m": 40.0}, 1),
    ("stationary-object", {"sensor_range_m": 60.0}, 1),
    ("stationary-object", {"sensor_range_m": 80.0}, 1),
    ("stationary-object", {"sensor_range_m": 120.0}, 1),
    ("highway-ramp", {"seed": 0}, 1),
    ("highway-ramp", {"seed": 1}, 1),
    ("highway-ramp", {"seed": 2}, 1),
    ("highway-ramp", {"seed": 3}, 1),
    # the lane scenarios (issue 12): 7 or 8 actions, several lanes, more samples
    ("stationary-object-lanes", {"traffic_density": 10.0}, 1),
    ("stationary-object-lanes", {"traffic_density": 10.0, "sensor_range_m": 100.0}, 1),
    ("highway-ramp-lanes", {"seed": 0}, 1),
    ("dense-highway", {"traffic_density": 10.0}, 10),
)


def belief_to_dict(belief: Belief, source: str, actions: str = "lane-keep") -> dict:
    cov = belief.covariance
    ego = belief.ego
    road = belief.road
    return {
        "source": source,
        "actions": actions,
        "ego": [ego.position_m, ego.speed_mps, ego.accel_mps2],
        "ego_lane": [ego.lane, ego.target_lane, ego.lane_change_steps],
        "road": {
            "lanes": [[_json_x(a), _json_x(b)] for a, b in road.lanes],
            "merge_x_m": road.merge_x_m,
            "merge_lane": road.merge_lane,
        },
        "objects": [
            {
                "id": o.id,
                "position_m": o.position_m,
                "speed_mps": o.speed_mps,
                "length_m": o.length_m,
                "lane_from_m": o.lane_from_m,
                "existence_prob": o.existence_prob,
                "group": o.group,
                "lane": o.lane,
            }
            for o in belief.objects
        ],
        "covariance": None if cov is None else np.asarray(cov).tolist(),
    }


def _json_x(x: float):
    return x if math.isfinite(x) else ("inf" if x > 0 else "-inf")


def belief_from_dict(d: dict) -> tuple[Belief, str]:
    """(the belief, the name of its action space) of a record; older records (one lane,
    LaneKeep) lack the lane fields."""
    objects = tuple(ObjectEstimate(**o) for o in d["objects"])
    cov = None if d["covariance"] is None else np.array(d["covariance"], dtype=np.float64)
    lane, target, steps = d.get("ego_lane", [0, None, 0])
    road = d.get("road")
    road = (
        Road()
        if road is None
        else Road(
            tuple((float(a), float(b)) for a, b in road["lanes"]),
            road["merge_x_m"],
            road["merge_lane"],
        )
    )
    ego = EgoState(*d["ego"], lane=lane, target_lane=target, lane_change_steps=steps)
    return Belief(ego, objects, cov, road=road), d.get("actions", "lane-keep")


_RECORDED: list[dict] = []


class Recorder:
    """RA-QMDP that records every belief it decides on (used by --record)."""

    belief = "ra-qmdp"
    risk_averse = True

    def __init__(self, context: PlannerContext):
        self.planner = RAQMDPPlanner(
            context.config,
            context.actions,
            context.idm,
            context.cost,
            context.sampling,
            context.stop,
        )
        self.actions = next(
            name for name, space in ACTION_SPACES.items() if space == context.actions
        )
        self.seen = 0

    def decide(self, belief: Belief):
        if self.seen % _SOURCE[1] == 0:
            _RECORDED.append(
                belief_to_dict(belief, f"{_SOURCE[0]} t={len(_RECORDED)}", self.actions)
            )
        self.seen += 1
        return self.planner.decide(belief)


_SOURCE: list = ["", 1]  # the episode being recorded, its stride


def record(path: Path = BELIEFS_PATH) -> int:
    from ..sweeps.episodes import run_episode

    _RECORDED.clear()
    for scenario, extra, stride in EPISODES:
        _SOURCE[:] = [f"{scenario} {extra}", stride]
        run_episode({"scenario": scenario, "planner": f"{__name__}:Recorder", "seed": 0, **extra})
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(_RECORDED, indent=0) + "\n")
    return len(_RECORDED)


def load_beliefs(path: Path = BELIEFS_PATH) -> list[tuple[str, Belief, str]]:
    """(source, belief, action space name) of every recorded belief."""
    return [(d["source"], *belief_from_dict(d)) for d in json.loads(path.read_text())]


def halves(beliefs: list[tuple[str, Belief, str]]) -> list[str]:
    """ "tuning" or "held-out" per belief (HALF_BLOCK, HALF_SEED above)."""
    rng = np.random.default_rng(HALF_SEED)
    first: dict[str, int] = {}
    seen: dict[str, int] = {}
    out = []
    for source, _, _ in beliefs:
        episode = source.split(" t=")[0]
        if episode not in first:
            first[episode] = int(rng.integers(2))
        pos = seen.get(episode, 0)
        seen[episode] = pos + 1
        out.append(("tuning", "held-out")[(pos // HALF_BLOCK + first[episode]) % 2])
    return out
