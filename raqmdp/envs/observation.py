"""The environments' observation: the EV's state and the K nearest tracks, as arrays.

    "ego":    float32 [5]: position_m (road coordinate of the front bumper) [m], speed_mps
              [m/s], accel_mps2 (last step's effective acceleration) [m/s^2], lane (0 =
              rightmost), target_lane (= lane when no change is under way).
    "tracks": float32 [K, 6], nearest first by |dx_m|, one row per track:
              existence (1: a track, 0: an empty row, all zeros), lane (the main-road lane
              it is on or merges into), dx_m (its front bumper minus the EV's) [m],
              speed_mps [m/s], speed_std_mps (sigma_N, 0 when measured exactly) [m/s],
              length_m [m].

What the planners get: the sensor model's tracks (`raqmdp.perception`), or SUMO's truth
with speed_std 0 when the environment is made with truth=True. Pure NumPy: no SUMO here.
"""

from __future__ import annotations

import math

import numpy as np

EGO_FIELDS = ("position_m", "speed_mps", "accel_mps2", "lane", "target_lane")
BOUND = 1e6  # every value lies in [-BOUND, BOUND] (SI units; roads are shorter)
TRACK_FIELDS = ("existence", "lane", "dx_m", "speed_mps", "speed_std_mps", "length_m")


def encode(ego, rows, n_tracks: int) -> dict[str, np.ndarray]:
    """The observation dict. ego: a `raqmdp.planning.belief.EgoState`; rows: (lane, position_m,
    speed_mps, speed_var_mps2, length_m) per track or vehicle."""
    ego_array = np.array(
        [ego.position_m, ego.speed_mps, ego.accel_mps2, ego.lane, ego.lateral[1]], dtype=np.float32
    )
    table = np.zeros((n_tracks, len(TRACK_FIELDS)), dtype=np.float32)
    ordered = sorted(rows, key=lambda r: (abs(r[1] - ego.position_m), r[1]))
    for i, (lane, position, speed, var, length) in enumerate(ordered[:n_tracks]):
        table[i] = (1.0, lane, position - ego.position_m, speed, math.sqrt(max(var, 0.0)), length)
    return {"ego": np.clip(ego_array, -BOUND, BOUND), "tracks": np.clip(table, -BOUND, BOUND)}


def track_rows(tracks) -> list[tuple]:
    """The rows of `encode` from the sensor model's tracks."""
    return [(t.lane, t.position_m, t.speed_mps, t.speed_var_mps2, t.length_m) for t in tracks]


def truth_rows(world) -> list[tuple]:
    """The rows of `encode` from SUMO's truth (every vehicle in the snapshot)."""
    return [(v.road_lane, v.position_m, v.speed_mps, 0.0, v.length_m) for v in world.others]
