"""The planners of the paper as beliefs handed to one RA-QMDP planner.

| planner    | belief                                                                 |
|------------|------------------------------------------------------------------------|
| ra-qmdp    | tracks with their variances; in each lane of `phantom_lanes` with no   |
|            | tracked vehicle ahead, a stationary object (the phantom) is present at |
|            | the sensor range R with probability p(R) = 0.1                         |
| mcts-p0    | tracks' means; the phantom is present with probability 0               |
| mcts-p1    | tracks' means; the phantom is present with probability 1               |
| mcts-genie | the true state of every vehicle in the planner's lanes (noise-free)    |
| mcts-noisy | tracks' means only (one sample), no phantom                            |
| idm        | no tree search: the motion planner's IDM with the widest interval      |

The baselines are risk-neutral MCTS: they take the action of the largest Q mean (alpha = 0;
with one sample, as in the paper, alpha could not act anyway, and with the `spread`
phantom MCTS-P1 has three samples, whose Q variance must not steer a baseline). Epsilon
and the query budget are the same for all. The belief is built from what perception reports,
except for mcts-genie, which is defined by seeing the truth: what lies beyond the sensor's
range enters the other beliefs only as the phantom, a prior (docs/lanes.md), never from
the scenario's truth. A lane with a tracked vehicle ahead of the EV gets no phantom: the
EV meets that vehicle first (the simplification is documented there). Where the sensor's
line of sight to a lane is blocked nearer than R (`BeliefContext.hidden_from_m`), that
lane's phantom stands at the first hidden point instead (docs/sensor_model.md).

Lanes: a belief holds the vehicles of `BeliefContext.lanes` (the lanes the planner can
occupy: its own for LaneKeep only, every lane of the road with lane changes); a vehicle of
another lane cannot touch the EV in the planner's model.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Iterable, Protocol

import numpy as np

from ..tree.road import SINGLE_LANE, Road
from ..world import IN_LANE, WorldSnapshot
from .belief import Belief, EgoState, ObjectEstimate

BELIEFS = ("ra-qmdp", "mcts-p0", "mcts-p1", "mcts-genie", "mcts-noisy")
"""The beliefs of the module table, named after the paper's planner that plans on each.
The planners themselves (and `idm`, which plans on none) are `raqmdp.planning.registry.REGISTRY`."""
PHANTOM_MODELS = ("at-range", "spread")
"""Where the undetected stationary object (the phantom) is placed (docs/planner.md):

- at-range: the paper's, one object whose rear is exactly R ahead of the EV's front;
- spread: the same probability split evenly over three alternatives (one categorical
  variable) whose rears are R, R + w and R + 2w ahead, w = 2 k ln 9 the width of the
  detection curve's 90%-to-10% band (13.2 m at k = 3 m): beyond R the per-frame detection
  probability has fallen below 10%, so the sensor cannot tell these distances apart.
"""


class TrackLike(Protocol):
    id: str
    position_m: float
    speed_mps: float
    speed_var_mps2: float
    length_m: float
    lane_from_m: float


@dataclass(frozen=True)
class BeliefContext:
    """What a belief builder may know besides the tracks.

    sensor_range_m: R. detection_at_range: p(R), the detection probability at R (0.1).
    phantom_lanes: lanes in which a stationary object may stand just beyond R (the
        phantom), unless a tracked vehicle is ahead of the EV in that lane.
    lanes: lanes whose vehicles the belief holds (None: every lane).
    nearest_per_lane: of each lane's vehicles, the belief holds the this many nearest ahead
        of the EV and as many behind (0: all). A vehicle behind a nearer one in its lane
        meets the EV only after that one in the constant-velocity model, unless it is
        faster than it and drives through it: the approximation this bounds the tree's
        work with (docs/lanes.md). The experiments' lanes have one vehicle each.
    road: the lanes the planner may use (map knowledge, `raqmdp.tree.road.Road`).
    phantom_length_m: the length assumed for it.
    phantom: where it is placed, one of PHANTOM_MODELS.
    detection_width_m: k of the detection curve (the spread model's spacing).
    hidden_from_m: per lane of `road` (index = lane), the first road coordinate s ahead of
        the EV at which the sensor's line of sight to the lane's centre line is blocked
        (raqmdp.perception.occlusion.lane_hidden_from_m; inf: seen up to the range), or
        None. Where it is nearer than R, that lane's phantom stands there instead of at R
        (its rear at s; at the EV's front if s is behind it), with the same probability:
        a prior over what the blocked view may hide, never the truth. A lane with a
        tracked vehicle ahead gets that prior too, at its first hidden point (what the
        vehicle itself may hide: a stopped car behind a truck).
    """

    sensor_range_m: float = math.inf
    detection_at_range: float = 0.1
    phantom_lanes: tuple[int, ...] = (0,)
    lanes: tuple[int, ...] | None = None
    nearest_per_lane: int = 2
    road: Road = SINGLE_LANE
    phantom_length_m: float = 5.0
    phantom: str = "at-range"
    detection_width_m: float = 3.0
    hidden_from_m: tuple[float, ...] | None = None

    def __post_init__(self) -> None:
        if self.phantom not in PHANTOM_MODELS:
            raise ValueError(
                f"phantom = {self.phantom!r}: must be one of {', '.join(PHANTOM_MODELS)}"
            )
        hidden = self.hidden_from_m
        if hidden is not None and (
            len(hidden) != self.road.n_lanes or any(math.isnan(s) for s in hidden)
        ):
            raise ValueError(
                f"hidden_from_m = {hidden!r}: must hold one number (inf "
                f"allowed) per lane of the road ({self.road.n_lanes})"
            )

    def hidden_gap_m(self, lane: int, ego_position_m: float, beyond_m: float = -math.inf) -> float:
        """Gap from the EV's front to the lane's first hidden point, moved to beyond_m if
        it lies before that (the front of the tracked vehicle that hides it), if it lies
        within R [m]; inf: none."""
        if self.hidden_from_m is None or math.isinf(self.hidden_from_m[lane]):
            return math.inf
        gap = max(max(self.hidden_from_m[lane], beyond_m) - ego_position_m, 0.0)
        return gap if gap <= self.sensor_range_m else math.inf

    def phantom_gap_m(self, lane: int, ego_position_m: float) -> float:
        """Gap from the EV's front to the rear of lane's phantom: R, or the lane's first
        hidden point if that is nearer (never below 0) [m]; inf: no phantom."""
        gap = self.sensor_range_m
        if self.hidden_from_m is not None:
            gap = min(gap, max(self.hidden_from_m[lane] - ego_position_m, 0.0))
        return gap


def phantom_probability(planner: str, context: BeliefContext) -> float:
    if planner == "ra-qmdp":
        return context.detection_at_range
    if planner == "mcts-p1":
        return 1.0
    return 0.0


def phantom_placements(
    context: BeliefContext, p: float, gap_m: float | None = None
) -> list[tuple[str, float, float]]:
    """(name, gap from the EV front to its rear [m], probability) of each alternative;
    the first stands at gap_m (default: the sensor range R)."""
    r = context.sensor_range_m if gap_m is None else gap_m
    if context.phantom == "at-range":
        return [("phantom", r, p)]
    w = 2.0 * context.detection_width_m * math.log(9.0)
    return [(f"phantom@R+{i}w", r + i * w, p / 3.0) for i in range(3)]


def track_lane(track) -> tuple[int, float]:
    """(lane, from where it is on it) of a track; a track without a lane (a 1-D caller's)
    is on lane 0 from its lane_from_m."""
    road_from = getattr(track, "road_from_m", None)
    return int(getattr(track, "lane", 0)), float(
        track.lane_from_m if road_from is None else road_from
    )


def _nearest_front_m(ego: EgoState, tracks, lane: int) -> float:
    """Front of the nearest tracked vehicle ahead of the EV on `lane` (now)."""
    fronts = [
        t.position_m
        for t in tracks
        if track_lane(t)[0] == lane
        and t.position_m > ego.position_m
        and t.position_m >= track_lane(t)[1]
    ]
    return min(fronts, default=-math.inf)


def phantom_lanes_free(ego: EgoState, tracks: list, lanes: Iterable[int]) -> list[int]:
    """The lanes of `lanes` with no tracked vehicle ahead of the EV (on the lane now)."""
    taken = set()
    for t in tracks:
        lane, lane_from = track_lane(t)
        if t.position_m > ego.position_m and t.position_m >= lane_from:
            taken.add(lane)
    return [lane for lane in lanes if lane not in taken]


def nearest_in_lane(items: list, ego_x: float, n: int, lane_of) -> list:
    """items (tracks or truths) with, per lane, only the n nearest ahead of ego_x and the n
    nearest behind it; the order of `items` kept. n = 0 keeps all."""
    if n <= 0:
        return list(items)
    ranked: dict[tuple[int, bool], list] = {}
    for k, item in enumerate(items):
        ahead = item.position_m > ego_x
        ranked.setdefault((lane_of(item), ahead), []).append((abs(item.position_m - ego_x), k))
    keep = {k for group in ranked.values() for _, k in sorted(group)[:n]}
    return [item for k, item in enumerate(items) if k in keep]


def build_belief(
    planner: str,
    ego: EgoState,
    tracks: Iterable[TrackLike],
    context: BeliefContext,
    truth: WorldSnapshot | None = None,
    objects_of_interest: Iterable[str] = (),
) -> Belief:
    """The belief that `planner` plans with (see the module table)."""
    if planner not in BELIEFS:
        raise ValueError(f"belief {planner!r}: must be one of {', '.join(BELIEFS)}")
    wanted = None if context.lanes is None else set(context.lanes)
    tracks = [t for t in tracks if wanted is None or track_lane(t)[0] in wanted]
    tracks = nearest_in_lane(
        tracks, ego.position_m, context.nearest_per_lane, lambda t: track_lane(t)[0]
    )
    if planner == "mcts-genie":
        if truth is None:
            raise ValueError("mcts-genie needs the true world state")
        objects = _truth_objects(ego, tracks, context, truth, wanted, set(objects_of_interest))
        variances = [0.0, 0.0] * len(objects)
    else:
        objects, variances = _track_objects(planner, tracks)
        phantoms = _phantom_objects(planner, ego, tracks, context)
        objects += phantoms
        variances += [0.0, 0.0] * len(phantoms)
    cov = np.diag(variances) if variances else None
    return Belief(ego, tuple(objects), cov, road=context.road)


def _truth_objects(
    ego: EgoState,
    tracks: list,
    context: BeliefContext,
    truth: WorldSnapshot,
    wanted: set[int] | None,
    interest: set[str],
) -> list[ObjectEstimate]:
    """mcts-genie's objects: the true vehicles of the belief's lanes (every lane: the
    objects of interest and the tracked ones), the nearest per lane, in id order."""
    track_ids = {t.id for t in tracks}
    seen = [
        v
        for v in truth.others
        if (v.road_lane in wanted if wanted is not None else v.id in interest or v.id in track_ids)
    ]
    seen_ids = set(
        id(v)
        for v in nearest_in_lane(
            seen, ego.position_m, context.nearest_per_lane, lambda v: v.road_lane
        )
    )
    return [
        ObjectEstimate(v.id, v.position_m, v.speed_mps, v.length_m, v.road_from_m, lane=v.road_lane)
        for v in sorted(truth.others, key=lambda v: v.id)
        if id(v) in seen_ids
    ]


def _track_objects(planner: str, tracks: list) -> tuple[list[ObjectEstimate], list[float]]:
    """The tracks as objects, and their (position, speed) variances: the tracker's for
    ra-qmdp, none for the baselines (their means only)."""
    objects: list[ObjectEstimate] = []
    variances: list[float] = []
    for t in tracks:
        lane, lane_from = track_lane(t)
        objects.append(
            ObjectEstimate(t.id, t.position_m, t.speed_mps, t.length_m, lane_from, lane=lane)
        )
        if planner == "ra-qmdp":
            variances += [float(getattr(t, "position_var_m2", 0.0)), float(t.speed_var_mps2)]
        else:
            variances += [0.0, 0.0]
    return objects, variances


def _phantom_objects(
    planner: str, ego: EgoState, tracks: list, context: BeliefContext
) -> list[ObjectEstimate]:
    """The phantoms of `planner`'s belief, lane by lane of `context.phantom_lanes` (none
    when its phantom probability is 0)."""
    p = phantom_probability(planner, context)
    if not p > 0:  # not `p <= 0`: a NaN p(R) places no phantom either
        return []
    objects: list[ObjectEstimate] = []
    free = set(phantom_lanes_free(ego, tracks, context.phantom_lanes))
    for lane in context.phantom_lanes:
        if lane in free:
            lane_gap = context.phantom_gap_m(lane, ego.position_m)
        else:  # a tracked vehicle ahead: a prior only where the view past it is
            # blocked, and not inside it (beyond its front)
            lane_gap = context.hidden_gap_m(
                lane, ego.position_m, _nearest_front_m(ego, tracks, lane)
            )
        if math.isinf(lane_gap):
            continue
        stem = "phantom" if lane == ego.lane else f"phantom@lane{lane}"
        for name, gap, prob in phantom_placements(context, p, lane_gap):
            front = ego.position_m + gap + context.phantom_length_m
            objects.append(
                ObjectEstimate(
                    name.replace("phantom", stem, 1),
                    front,
                    0.0,
                    context.phantom_length_m,
                    IN_LANE,
                    existence_prob=prob,
                    group=stem if prob < 1.0 else "",
                    lane=lane,
                )
            )
    return objects
