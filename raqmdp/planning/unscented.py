"""Sampling the belief: unscented transform (paper eq. 2), pruning, discrete realizations.

`sigma_points` is eq. 2 exactly. `belief_samples` is what the planner uses: the sigma
points of the continuous variables, with the points too close to x0 or physically
infeasible removed (paper section 3: the final n_s can be smaller than the dimension),
crossed with every non-zero-probability realization of the discrete variables (object
present or absent; categorical groups of alternatives, e.g. the merger's intention in
`raqmdp.planning.intention`), weights multiplied. An uncertain object may have a variance: in a
realization without it, the sigma points along its variables are the same sample and are
merged (weights summed).
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass

import numpy as np

from ..tree.jit import BIG
from .belief import Belief, Sample


def matrix_sqrt(cov: np.ndarray) -> np.ndarray:
    """Symmetric square root S of a positive semi-definite matrix (S @ S = cov).

    Columns of S are the sigma-point directions; a zero-variance variable gives a zero
    column, which pruning then removes.
    """
    cov = np.asarray(cov, dtype=np.float64)
    vals, vecs = np.linalg.eigh((cov + cov.T) / 2.0)
    scale = max(1.0, float(np.max(np.abs(vals)))) if vals.size else 1.0
    if vals.size and vals.min() < -1e-9 * scale:
        raise ValueError(f"covariance is not positive semi-definite (eigenvalue {vals.min():.3g})")
    return (vecs * np.sqrt(np.clip(vals, 0.0, None))) @ vecs.T


def sigma_points(mean, cov, w0: float):
    """Sigma points and weights of eq. 2: 2n+1 points for an n-dimensional belief.

    x_0 = mu, x_i = mu + (sqrt(n / (1 - W0) Sigma))_i, x_{i+n} = mu - (...)_i, with
    W_i = (1 - W0) / (2n) for i >= 1 and W_0 given (it may be negative; W0 < 1).
    Returns (points [2n+1, n], weights [2n+1]).
    """
    mean = np.atleast_1d(np.asarray(mean, dtype=np.float64))
    n = mean.shape[0]
    cov = np.asarray(cov, dtype=np.float64).reshape(n, n)
    if not w0 < 1.0:
        raise ValueError(f"W0 = {w0!r} must be < 1")
    if n == 0:
        return mean.reshape(1, 0), np.ones(1)
    root = matrix_sqrt(n / (1.0 - w0) * cov)
    points = np.empty((2 * n + 1, n))
    points[0] = mean
    points[1 : n + 1] = mean + root.T
    points[n + 1 :] = mean - root.T
    weights = np.full(2 * n + 1, (1.0 - w0) / (2 * n))
    weights[0] = w0
    return points, weights


@dataclass(frozen=True)
class SamplingConfig:
    """How the belief is sampled.

    w0: W_0, weight of the mean sigma point (the paper's experiment 2 uses 0.5).
    min_offset: a sigma direction whose point lies closer than this to x_0 (Euclidean,
        in the belief's units: m and m/s) is dropped and n shrinks by one.
    max_speed_mps: speeds above this, or below 0, are physically infeasible.
    ego_length_m: the EV's length, to reject points where an object overlaps the EV.
    max_directions: at most this many sigma directions are kept, those whose points lie
        farthest from x_0 (ties: the first), so a belief of many noisy tracks gives at
        most 2 max_directions + 1 points per discrete realization; the other directions
        are taken at their mean. 0: no limit. The experiments' beliefs have at most one
        direction, so the limit of 6 only acts in traffic (docs/lanes.md).
    """

    w0: float = 0.5
    min_offset: float = 0.1
    max_speed_mps: float = 70.0
    ego_length_m: float = 5.0
    max_directions: int = 6

    def __post_init__(self) -> None:
        if not isinstance(self.max_directions, int) or self.max_directions < 0:
            raise ValueError(
                f"SamplingConfig.max_directions = {self.max_directions!r}: must be an integer >= 0"
            )
        if not (math.isfinite(self.w0) and self.w0 < 1.0):
            raise ValueError(f"SamplingConfig.w0 = {self.w0!r}: must be a finite number < 1")
        if not (math.isfinite(self.min_offset) and self.min_offset >= 0):
            raise ValueError("SamplingConfig.min_offset must be a finite number >= 0")


def reduced_sigma_points(
    mean: np.ndarray, cov: np.ndarray, w0: float, min_offset: float, max_directions: int = 0
):
    """Sigma points after dropping directions too close to x_0 (and beyond the
    max_directions farthest ones, if > 0), with n recomputed.

    Returns (points, weights, n_used, n_dropped).
    """
    n = mean.shape[0]
    if n == 0:
        return mean.reshape(1, 0), np.ones(1), 0, 0
    root = matrix_sqrt(n / (1.0 - w0) * cov)
    norms = np.linalg.norm(root, axis=0)
    keep = [i for i in range(n) if norms[i] >= max(min_offset, 1e-12)]
    if max_directions and len(keep) > max_directions:
        keep = sorted(sorted(keep, key=lambda i: -norms[i])[:max_directions])
    if not keep:
        return mean.reshape(1, n), np.ones(1), 0, n
    n_used = len(keep)
    # Directions are columns of sqrt(n/(1-W0) Sigma); rescale them to the reduced n.
    directions = root[:, keep] * math.sqrt(n_used / n)
    points = np.vstack([mean, mean + directions.T, mean - directions.T])
    weights = np.full(2 * n_used + 1, (1.0 - w0) / (2 * n_used))
    weights[0] = w0
    return points, weights, n_used, n - n_used


def _feasible(
    point: np.ndarray, belief: Belief, present: tuple[bool, ...], config: SamplingConfig
) -> bool:
    """No negative or too high speed, no object overlapping the EV in a lane it occupies,
    no two objects overlapping in one lane."""
    ego_x = belief.ego.position_m
    ego_lanes = set(belief.ego.lateral[:2])
    in_lane: dict[int, list] = {}
    for j, obj in enumerate(belief.objects):
        if not present[j]:
            continue
        x, v = point[2 * j], point[2 * j + 1]
        if not (0.0 <= v <= config.max_speed_mps):
            return False
        if x >= obj.lane_from_m:  # on its lane now
            if obj.lane in ego_lanes and -config.ego_length_m < x - ego_x < obj.length_m:
                return False
            in_lane.setdefault(obj.lane, []).append((x - obj.length_m, x))
    for spans in in_lane.values():
        spans.sort()
        for (rear_a, front_a), (rear_b, _) in zip(spans, spans[1:]):
            if rear_b < front_a:
                return False
    return True


@dataclass(frozen=True)
class SampleSet:
    samples: tuple[Sample, ...]
    n_dimensions: int  # dimension of the continuous belief
    n_used: int  # n_s after dropping close directions (eq. 2's n)
    n_infeasible: int  # sigma points removed as physically infeasible


def _realizations(belief: Belief) -> list[tuple[tuple[bool, ...], float]]:
    """Every non-zero-probability realization of the discrete variables: (present, prob).

    An uncertain object on its own is a binary variable (present or not); objects that
    share a group are one categorical variable (exactly one of them, or none).
    """
    variables: dict[str, list[int]] = {}
    for j, obj in enumerate(belief.objects):
        if obj.existence_prob < 1.0:
            variables.setdefault(obj.group or f"\0{j}", []).append(j)
    options = []  # per variable: (index present or -1 for none, probability)
    for members in variables.values():
        probs = [belief.objects[j].existence_prob for j in members]
        opts = [(j, p) for j, p in zip(members, probs)]
        opts.append((-1, max(0.0, 1.0 - sum(probs))))
        options.append(opts)
    out = []
    uncertain = {j for members in variables.values() for j in members}
    for choice in itertools.product(*options):
        prob = math.prod(p for _, p in choice)
        if prob <= 0.0:
            continue
        here = {j for j, _ in choice if j >= 0}
        present = tuple(j not in uncertain or j in here for j in range(len(belief.objects)))
        out.append((present, prob))
    return out


def _merge_same(kept: list, present: tuple[bool, ...]) -> list:
    """Points that differ only in the variables of objects absent from this realization
    are one sample: the first of them, with their weights summed. (Only an uncertain
    object with a variance, e.g. the merger's intention alternatives, makes such points.)"""
    if all(present):
        return kept  # nothing absent: every point differs somewhere that counts
    columns = [c for j, here in enumerate(present) if here for c in (2 * j, 2 * j + 1)]
    out: list = []
    for i, pt, w in kept:
        for k, (i0, pt0, w0) in enumerate(out):
            if np.allclose(pt[columns], pt0[columns], rtol=0.0, atol=1e-9):
                out[k] = (i0, pt0, w0 + w)
                break
        else:
            out.append((i, pt, w))
    return out


def belief_samples(belief: Belief, config: SamplingConfig = SamplingConfig()) -> SampleSet:
    """Samples of the belief: pruned sigma points x discrete realizations.

    Weights are renormalised to sum to 1 after infeasible points are removed; each
    discrete realization's probability multiplies the continuous weights.
    """
    mean = belief.mean_vector()
    cov = belief.covariance_matrix()
    points, weights, n_used, _ = reduced_sigma_points(
        mean, cov, config.w0, config.min_offset, config.max_directions
    )

    realizations = _realizations(belief)

    samples = []
    n_infeasible = 0
    for present, prob in realizations:
        kept = [
            (i, pt, w)
            for i, (pt, w) in enumerate(zip(points, weights))
            if _feasible(pt, belief, present, config)
        ]
        n_infeasible += len(points) - len(kept)
        total = sum(w for _, _, w in kept)
        if not kept or total <= 0.0:
            kept, total = [(0, points[0], 1.0)], 1.0  # fall back to the mean point
        kept = _merge_same(kept, present)
        for i, pt, w in kept:
            rows = [
                [pt[2 * j], pt[2 * j + 1], obj.length_m, obj.lane_from_m, obj.lane]
                for j, obj in enumerate(belief.objects)
                if present[j]
            ]
            objects = np.array(rows, dtype=np.float64).reshape(-1, 5)
            objects[:, 3] = np.clip(objects[:, 3], -BIG, BIG)
            absent = [o.id for o, here in zip(belief.objects, present) if not here]
            label = f"sigma{i}" + (f" without {','.join(absent)}" if absent else "")
            samples.append(Sample(belief.ego, objects, prob * w / total, label))
    return SampleSet(tuple(samples), int(mean.shape[0]), n_used, n_infeasible)
