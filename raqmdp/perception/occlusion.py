"""Line of sight in the sensor's world frame: which vehicles the EV's sensor can see.

World frame: SUMO's 2D x, y [m] and headings as `vehicle.getAngle` gives them (degrees
clockwise from north: 0 = +y, 90 = +x). A vehicle's outline is the rectangle of its length
and width whose front edge is centred on SUMO's position (the front bumper's centre); the
body extends `length_m` backwards along the heading. Occluders (walls, trees, buildings,
embankments: raqmdp.cosim.occluders) are line segments; everything is 2D, so every
occluder is taken to be taller than the sensor.

The visible share of a target (`visible_shares`): from the sensor point S (a mount point
on the EV, `sensor_point`), each edge of the target's outline that faces S (S and the
outline lie on opposite sides of the edge's line) is cut into `samples_per_edge` equal
pieces; a piece is visible if the straight segment from S to its midpoint crosses no edge
of another vehicle's outline (neither the EV's own nor the target's own) and no occluder
segment. Each piece weighs the angle it subtends at S, so

    share = (angle subtended by the visible pieces) / (angle subtended by all facing pieces),

the unobstructed fraction of the target's angular width as the sensor sees it (a convex
outline's facing pieces subtend exactly its silhouette). A sensor inside the target's
outline has no facing edge: share 1. The sampling resolves the share to one piece: a
blocker edge that falls inside a piece decides the whole piece by its midpoint.

Partial visibility rule: a vehicle is visible in a frame iff share >= `min_visible_share`
(`SensorParams`, default DEFAULT_MIN_VISIBLE_SHARE = 0.4). Why 0.4: a detector needs a
sizeable part of the silhouette, and 40% is the upper edge of the lowest visibility class
(0-40%, "mostly occluded") of the nuScenes annotations, the class detectors miss most;
a vehicle more than 60% hidden is treated as unseen, one at least 40% visible as seen (a
choice, not a measurement; docs/sensor_model.md).

Lanes (`lane_hidden_from_m`): the first road coordinate s along a lane's centre line at
which the straight line from S to the centre line is blocked, for the belief's prior
object where the sensor cannot see (raqmdp.planning.baselines). The blockers given there must be
what the sensor knows (the map's occluders and the outlines of vehicles it sees), never
a hidden vehicle's truth.

Kernels through raqmdp.tree.jit.kernel; fastmath assumes no NaN or inf, so the wrappers reject
non-finite input and the kernels use BIG for "never".
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..tree.jit import BIG, kernel
from ..world import WorldSnapshot

DEFAULT_MIN_VISIBLE_SHARE = 0.4  # see the module docstring
DEFAULT_SAMPLES_PER_EDGE = 8  # pieces per facing edge: 0.23 m on a car's 1.8 m rear
NO_EGO = -1  # ego index meaning "no vehicle is the EV"


@kernel
def _outlines_kernel(x_m, y_m, angle_deg, length_m, width_m, out):
    """Corners [n, 4, 2]: front left, front right, rear right, rear left."""
    for i in range(x_m.shape[0]):
        a = angle_deg[i] * (math.pi / 180.0)
        hx, hy = math.sin(a), math.cos(a)  # heading, clockwise from north
        lx, ly = -hy, hx  # the vehicle's left: heading turned 90 degrees anticlockwise
        half = 0.5 * width_m[i]
        rx, ry = x_m[i] - length_m[i] * hx, y_m[i] - length_m[i] * hy
        out[i, 0, 0], out[i, 0, 1] = x_m[i] + half * lx, y_m[i] + half * ly
        out[i, 1, 0], out[i, 1, 1] = x_m[i] - half * lx, y_m[i] - half * ly
        out[i, 2, 0], out[i, 2, 1] = rx - half * lx, ry - half * ly
        out[i, 3, 0], out[i, 3, 1] = rx + half * lx, ry + half * ly


def _finite(name: str, array: np.ndarray) -> np.ndarray:
    if not np.isfinite(array).all():  # the method: np.all's Python wrapper costs more
        raise ValueError(
            f"{name}: every value must be finite (a vehicle without "
            f"world-frame geometry cannot be placed)"
        )
    return array


def vehicle_outlines(x_m, y_m, angle_deg, length_m, width_m) -> np.ndarray:
    """Outlines of n vehicles from SUMO's front-bumper centre, heading, length and width.

    Each argument: array [n] (or scalars broadcast to it). Returns float64 [n, 4, 2], the
    corners front left, front right, rear right, rear left (a closed loop).
    """
    arrays = np.broadcast_arrays(
        *(
            np.atleast_1d(np.asarray(a, dtype=np.float64))
            for a in (x_m, y_m, angle_deg, length_m, width_m)
        )
    )
    names = ("x_m", "y_m", "angle_deg", "length_m", "width_m")
    x, y, angle, length, width = (
        np.ascontiguousarray(_finite(n, a)) for n, a in zip(names, arrays)
    )
    if np.any(length <= 0) or np.any(width <= 0):
        raise ValueError("length_m and width_m must be > 0")
    out = np.empty((x.shape[0], 4, 2))
    _outlines_kernel(x, y, angle, length, width, out)
    return out


def outline_segments(outlines: np.ndarray) -> np.ndarray:
    """The edges of outlines [n, 4, 2] as segments [4 n, 4] (x0, y0, x1, y1)."""
    corners = np.asarray(outlines, dtype=np.float64).reshape(-1, 4, 2)
    ends = np.roll(corners, -1, axis=1)
    return np.concatenate([corners, ends], axis=2).reshape(-1, 4)


def sensor_point(
    x_m: float, y_m: float, angle_deg: float, mount_x_m: float = 0.0, mount_y_m: float = 0.0
) -> tuple[float, float]:
    """World (x, y) of a mount point mount_x_m forward and mount_y_m left of the EV's
    front-bumper centre (x_m, y_m) at SUMO heading angle_deg."""
    a = math.radians(angle_deg)
    hx, hy = math.sin(a), math.cos(a)
    return x_m + mount_x_m * hx - mount_y_m * hy, y_m + mount_x_m * hy + mount_y_m * hx


@kernel
def _crosses(sx, sy, qx, qy, ax, ay, bx, by):
    """Whether the segment S-Q crosses the segment A-B strictly between S and Q."""
    dx, dy = qx - sx, qy - sy
    ex, ey = bx - ax, by - ay
    den = dx * ey - dy * ex
    if den == 0.0:
        return False  # parallel (a collinear graze blocks nothing)
    wx, wy = ax - sx, ay - sy
    t = (wx * ey - wy * ex) / den
    u = (wx * dy - wy * dx) / den
    return 0.0 < t < 1.0 and 0.0 <= u <= 1.0


@kernel
def _circles(corners, segments, centre, radius):
    """Bounding circles: vehicles first [n], then occluder segments [m]."""
    n = corners.shape[0]
    for i in range(n):
        cx = 0.25 * (corners[i, 0, 0] + corners[i, 1, 0] + corners[i, 2, 0] + corners[i, 3, 0])
        cy = 0.25 * (corners[i, 0, 1] + corners[i, 1, 1] + corners[i, 2, 1] + corners[i, 3, 1])
        r = 0.0
        for c in range(4):
            r = max(r, math.hypot(corners[i, c, 0] - cx, corners[i, c, 1] - cy))
        centre[i, 0], centre[i, 1], radius[i] = cx, cy, r
    for j in range(segments.shape[0]):
        centre[n + j, 0] = 0.5 * (segments[j, 0] + segments[j, 2])
        centre[n + j, 1] = 0.5 * (segments[j, 1] + segments[j, 3])
        radius[n + j] = 0.5 * math.hypot(
            segments[j, 2] - segments[j, 0], segments[j, 3] - segments[j, 1]
        )


@kernel
def _may_block(sx, sy, centre, radius, target, blocker):
    """False only if no point of the blocker's circle can lie on a line of sight from S
    to a point of the target's circle: wholly farther, or outside the target's cone."""
    tx, ty = centre[target, 0] - sx, centre[target, 1] - sy
    bx, by = centre[blocker, 0] - sx, centre[blocker, 1] - sy
    dt, db = math.hypot(tx, ty), math.hypot(bx, by)
    rt, rb = radius[target], radius[blocker]
    if db - rb > dt + rt:
        return False
    if dt <= rt or db <= rb:
        return True  # S inside a circle: every direction is possible
    cos_between = (tx * bx + ty * by) / (dt * db)
    between = math.acos(min(1.0, max(-1.0, cos_between)))
    return between <= math.asin(rt / dt) + math.asin(rb / db) + 1e-9


@kernel
def _blocked(sx, sy, qx, qy, corners, segments, candidates, n_candidates):
    n = corners.shape[0]
    for k in range(n_candidates):
        b = candidates[k]
        if b < n:
            for e in range(4):
                f = (e + 1) % 4
                if _crosses(
                    sx,
                    sy,
                    qx,
                    qy,
                    corners[b, e, 0],
                    corners[b, e, 1],
                    corners[b, f, 0],
                    corners[b, f, 1],
                ):
                    return True
        else:
            j = b - n
            if _crosses(
                sx, sy, qx, qy, segments[j, 0], segments[j, 1], segments[j, 2], segments[j, 3]
            ):
                return True
    return False


@kernel
def _target_share(sx, sy, corners, segments, t, candidates, n_candidates, samples):
    """Visible share of target t (module docstring) against the candidate blockers."""
    cx = 0.25 * (corners[t, 0, 0] + corners[t, 1, 0] + corners[t, 2, 0] + corners[t, 3, 0])
    cy = 0.25 * (corners[t, 0, 1] + corners[t, 1, 1] + corners[t, 2, 1] + corners[t, 3, 1])
    total, seen = 0.0, 0.0
    for e in range(4):
        f = (e + 1) % 4
        ax, ay = corners[t, e, 0], corners[t, e, 1]
        ex, ey = corners[t, f, 0] - ax, corners[t, f, 1] - ay
        side_s = ex * (sy - ay) - ey * (sx - ax)
        side_c = ex * (cy - ay) - ey * (cx - ax)
        if not side_s * side_c < 0.0:
            continue  # S on the outline's side of this edge's line: it faces away
        for k in range(samples):
            p0x, p0y = ax + ex * (k / samples) - sx, ay + ey * (k / samples) - sy
            p1x, p1y = ax + ex * ((k + 1) / samples) - sx, ay + ey * ((k + 1) / samples) - sy
            weight = abs(math.atan2(p0x * p1y - p0y * p1x, p0x * p1x + p0y * p1y))
            total += weight
            qx, qy = sx + 0.5 * (p0x + p1x), sy + 0.5 * (p0y + p1y)
            if not _blocked(sx, sy, qx, qy, corners, segments, candidates, n_candidates):
                seen += weight
    return 1.0 if total <= 0.0 else seen / total


@kernel
def _shares_kernel(sx, sy, corners, ego, segments, samples, out):
    n, m = corners.shape[0], segments.shape[0]
    centre = np.empty((n + m, 2))
    radius = np.empty(n + m)
    _circles(corners, segments, centre, radius)
    candidates = np.empty(n + m, dtype=np.int64)
    for t in range(n):
        if t == ego:
            out[t] = 1.0
            continue
        count = 0
        for b in range(n + m):
            if b != t and b != ego and _may_block(sx, sy, centre, radius, t, b):
                candidates[count] = b
                count += 1
        out[t] = _target_share(sx, sy, corners, segments, t, candidates, count, samples)


def _segments_array(segments) -> np.ndarray:
    if segments is None:
        return np.empty((0, 4))
    out = np.ascontiguousarray(np.asarray(segments, dtype=np.float64).reshape(-1, 4))
    return _finite("segments", out)


def visible_shares(
    sensor_xy,
    outlines,
    segments=None,
    ego_index: int = NO_EGO,
    samples_per_edge: int = DEFAULT_SAMPLES_PER_EDGE,
) -> np.ndarray:
    """Visible share of every vehicle's outline from the sensor point (module docstring).

    sensor_xy: (x, y) [m]. outlines: [n, 4, 2] (`vehicle_outlines`). segments: occluders
    [m, 4] (x0, y0, x1, y1) or None. ego_index: the EV's row in outlines (it blocks
    nothing; its own share is 1), or NO_EGO. Returns float64 [n] in [0, 1].
    """
    corners = _finite(
        "outlines", np.ascontiguousarray(np.asarray(outlines, dtype=np.float64).reshape(-1, 4, 2))
    )
    sx, sy = (float(v) for v in sensor_xy)
    if not (math.isfinite(sx) and math.isfinite(sy)):
        raise ValueError("sensor_xy must be finite")
    if not -1 <= ego_index < corners.shape[0]:
        raise ValueError(f"ego_index = {ego_index}: must be NO_EGO or a row of outlines")
    if samples_per_edge < 1:
        raise ValueError(f"samples_per_edge = {samples_per_edge}: must be >= 1")
    out = np.empty(corners.shape[0])
    _shares_kernel(
        sx, sy, corners, int(ego_index), _segments_array(segments), int(samples_per_edge), out
    )
    return out


@kernel
def _first_hidden_kernel(sx, sy, segments, lane_xy, lane_s, valid, out):
    for lane in range(lane_xy.shape[0]):
        first = BIG
        for p in range(lane_xy.shape[1]):
            if valid[lane, p] == 0 or lane_s[lane, p] >= first:
                continue
            qx, qy = lane_xy[lane, p, 0], lane_xy[lane, p, 1]
            for j in range(segments.shape[0]):
                if _crosses(
                    sx, sy, qx, qy, segments[j, 0], segments[j, 1], segments[j, 2], segments[j, 3]
                ):
                    first = lane_s[lane, p]
                    break
        out[lane] = first


def lane_hidden_from_m(sensor_xy, segments, lane_xy, lane_s) -> np.ndarray:
    """Per lane, the smallest road coordinate s of a centre-line point that the sensor
    cannot see (the line from S to it crosses a segment); inf if it sees them all.

    sensor_xy: (x, y) [m]. segments: blockers [m, 4]: the map's occluders and the edges of
    the outlines the sensor sees (`outline_segments`), not the EV's own. lane_xy: centre
    line points ahead of the EV [L, P, 2] (world x, y); lane_s: their road coordinate s
    [L, P]. A point whose s or x, y is NaN is padding (lanes with fewer points).
    Returns float64 [L].
    """
    xy = np.ascontiguousarray(np.asarray(lane_xy, dtype=np.float64))
    s = np.ascontiguousarray(np.asarray(lane_s, dtype=np.float64))
    if xy.ndim != 3 or xy.shape[2] != 2 or s.shape != xy.shape[:2]:
        raise ValueError(f"lane_xy {xy.shape} and lane_s {s.shape}: must be [L, P, 2] and [L, P]")
    valid = (np.isfinite(s) & np.isfinite(xy).all(axis=2)).astype(np.int8)
    xy = np.where(valid[..., None] == 1, xy, 0.0)
    s = np.where(valid == 1, s, 0.0)
    sx, sy = (float(v) for v in sensor_xy)
    out = np.empty(xy.shape[0])
    _first_hidden_kernel(sx, sy, _segments_array(segments), xy, s, valid, out)
    return np.where(out >= BIG, math.inf, out)


@dataclass(frozen=True)
class Sight:
    """One frame's line of sight: sensor point, outlines and shares (world frame).

    sensor_xy: (x, y) [m]. ids: the other vehicles [n], as in the snapshot.
    outlines: [n + 1, 4, 2], the EV's first. shares: visible share of each other [n].
    """

    sensor_xy: tuple[float, float]
    ids: tuple[str, ...]
    outlines: np.ndarray
    shares: np.ndarray


def snapshot_sight(
    world: WorldSnapshot,
    occluders: np.ndarray | None = None,
    mount_x_m: float = 0.0,
    mount_y_m: float = 0.0,
    samples_per_edge: int = DEFAULT_SAMPLES_PER_EDGE,
) -> Sight:
    """The line of sight of a snapshot from the EV's mount point: every vehicle's outline
    blocks (the EV's own excepted), and the occluder segments [m, 4]. Raises ValueError
    naming a vehicle without world-frame geometry (x_m, y_m, angle_deg, width_m)."""
    vehicles = (world.ego,) + tuple(world.others)
    rows = np.array([(v.x_m, v.y_m, v.angle_deg, v.length_m, v.width_m) for v in vehicles]).T
    if np.isfinite(rows).all() and rows[3:].min() > 0.0:  # every check of vehicle_outlines
        outlines = np.empty((len(vehicles), 4, 2))
        _outlines_kernel(*np.ascontiguousarray(rows), outlines)  # its kernel, its arrays
    else:
        for v in vehicles:
            if not all(math.isfinite(a) for a in (v.x_m, v.y_m, v.angle_deg, v.width_m)):
                raise ValueError(
                    f"line of sight: vehicle {v.id!r} has no world-frame "
                    f"geometry (x_m, y_m, angle_deg, width_m must be finite)"
                )
        outlines = vehicle_outlines(*rows)  # raises what is wrong
    ego = world.ego
    sensor_xy = sensor_point(ego.x_m, ego.y_m, ego.angle_deg, mount_x_m, mount_y_m)
    shares = visible_shares(
        sensor_xy, outlines, occluders, ego_index=0, samples_per_edge=samples_per_edge
    )
    return Sight(sensor_xy, tuple(v.id for v in world.others), outlines, shares[1:])


def known_blockers(
    sight: Sight, occluders: np.ndarray | None, min_visible_share: float
) -> np.ndarray:
    """What the sensor knows blocks its view [k, 4]: the occluder segments and the edges
    of the outlines it sees (share >= min_visible_share); never a hidden vehicle's."""
    seen = sight.outlines[1:][sight.shares >= min_visible_share]
    return np.vstack([_segments_array(occluders), outline_segments(seen)])
