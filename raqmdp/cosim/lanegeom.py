"""Lane-shape arithmetic of the road frame (raqmdp.cosim.roadframe): the vectorised
projection's segment arrays, and a vehicle's lane position projected onto the segment
that holds it (`_pos_on`; `_pos_fast` is the same from constants computed once per lane,
bit for bit: the snapshot calls it for every vehicle of every step)."""

from __future__ import annotations

import math
from bisect import bisect_right

import numpy as np

from .net import Lane


def _segments(lanes: list[tuple[Lane, float, float]]) -> tuple[np.ndarray, ...]:
    """The shape segments of route lanes as arrays, for a vectorised projection: start
    (ax, ay), unit direction (ux, uy), length seg, s at the start (s0 = offset + scale x
    lane position) and s per metre along the segment."""
    parts = []
    for lane, offset, scale in lanes:
        pts, cum = lane.shape, lane.cum_m
        d = np.diff(pts, axis=0)
        seg = np.hypot(d[:, 0], d[:, 1])
        keep = seg > 0.0
        seg_k = np.where(keep, seg, 1.0)
        parts.append(
            np.column_stack(
                (
                    pts[:-1, 0],
                    pts[:-1, 1],
                    d[:, 0] / seg_k,
                    d[:, 1] / seg_k,
                    seg,
                    offset + scale * cum[:-1],
                    scale * (np.diff(cum) / seg_k),
                )
            )[keep]
        )
    table = np.concatenate(parts) if parts else np.zeros((0, 7))
    return tuple(np.ascontiguousarray(table[:, k]) for k in range(7))


def _pos_on(lane: Lane, lane_pos_m: float, x_m: float, y_m: float) -> float:
    """Lane position of the point's projection onto the segment that holds lane_pos_m
    (SUMO's position is on the shape; the projection keeps x exact on a road along x)."""
    if not (math.isfinite(x_m) and math.isfinite(y_m)):
        return lane_pos_m
    i = lane.segment_at(lane_pos_m)
    (ax, ay), (bx, by) = lane.shape[i], lane.shape[i + 1]
    dx, dy = bx - ax, by - ay
    seg = math.hypot(dx, dy)
    if seg <= 0.0:
        return lane_pos_m
    along = (x_m - ax) * (dx / seg) + (y_m - ay) * (dy / seg)
    span = lane.cum_m[i + 1] - lane.cum_m[i]
    return lane.cum_m[i] + along * (span / seg)


def _pos_table(lane: Lane) -> tuple[list, list]:
    """`_pos_on`'s per-segment constants of a lane as Python floats, computed once: the
    shape's cumulative lengths and per segment (ax, ay, dx / seg, dy / seg, cum, span /
    seg), None for a segment of length 0. The same operations on the same doubles."""
    segments: list[tuple[float, float, float, float, float, float] | None] = []
    for i in range(len(lane.shape) - 1):
        (ax, ay), (bx, by) = lane.shape[i], lane.shape[i + 1]
        dx, dy = bx - ax, by - ay
        seg = math.hypot(dx, dy)
        if seg <= 0.0:
            segments.append(None)
            continue
        span = lane.cum_m[i + 1] - lane.cum_m[i]
        segments.append(
            (
                float(ax),
                float(ay),
                float(dx / seg),
                float(dy / seg),
                float(lane.cum_m[i]),
                float(span / seg),
            )
        )
    return [float(c) for c in lane.cum_m], segments


def _pos_fast(table: tuple[list, list], lane_pos_m: float, x_m: float, y_m: float) -> float:
    """`_pos_on` from the lane's `_pos_table`, bit for bit (bisect for searchsorted)."""
    if not (math.isfinite(x_m) and math.isfinite(y_m)):
        return lane_pos_m
    cum, segments = table
    i = min(max(bisect_right(cum, lane_pos_m) - 1, 0), len(segments) - 1)
    segment = segments[i]
    if segment is None:
        return lane_pos_m
    ax, ay, ux, uy, start, per_m = segment
    return start + ((x_m - ax) * ux + (y_m - ay) * uy) * per_m
