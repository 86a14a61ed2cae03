"""Spending the queries where the risk is: root racing and an adaptive split (issue 14).

The paper splits the queries evenly over the belief samples and explores the root with
epsilon-greedy. Two options of the planner (`PlannerConfig.root_rule`, `.split`) search
instead in `rounds` rounds, each sample's tree continued from round to round:

- root_rule "racing": after each round, the decision's score (eq. 1, or the `risk`
  measure) of each action from the trees so far, and a width w_a = C / sqrt(1 + n_a),
  n_a the action's fewest root visits over the samples, C the UCT constant (cost units).
  The candidates are the actions whose interval [s_a - w_a, s_a + w_a] reaches the best
  lower bound max_b (s_b - w_b) (successive elimination, Even-Dar, Mannor and Mansour,
  "Action elimination and stopping conditions for the multi-armed bandit", JMLR 2006, on
  the risk-averse score). The next round's root actions are forced, least visited
  candidate first, in every sample's tree: effort goes to the actions whose score is
  still uncertain. Round 1 visits every action (epsilon = 1).
- split "adaptive": each round's queries go to the samples in proportion to
  W_i (d_i + d_mean / 4), d_i the spread of sample i's Q over the candidate actions
  (where its disagreement decides the choice), with at least one query each. The
  weights W_i of eq. 3-4 never change, only the effort; with enough queries every tree
  reaches its exact Q (max backup: the best sequence), so eq. 3-4 tend to the even
  split's.
"""

from __future__ import annotations

import numpy as np

ROOT_RULES = ("epsilon-greedy", "racing")
SPLITS = ("even", "adaptive")


def candidates(score: np.ndarray, visits: np.ndarray, c: float) -> np.ndarray:
    """bool [A]: actions still in the race. score [A] (NaN: untried), visits [S, A]."""
    n = visits.min(axis=0)
    width = c / np.sqrt(1.0 + n)
    untried = ~np.isfinite(score)
    if untried.all():
        return np.ones_like(untried)
    lower = np.where(untried, -np.inf, score - width)
    upper = np.where(untried, np.inf, score + width)
    return upper >= lower.max()


def forced_roots(visits: np.ndarray, keep: np.ndarray, n_queries: int) -> np.ndarray:
    """int64 [n_queries]: the root actions of one tree's round, the least visited kept
    action first (ties: lowest index), as epsilon = 1 does over the kept actions.

    The picks of that greedy rule, in order, are the n smallest (count + j, action) pairs,
    j = 0, 1, ... (an action picked j times before has count + j), so they come from one
    sort instead of a loop.
    """
    kept = np.flatnonzero(keep)
    if n_queries <= 0 or kept.size == 0:
        return np.full(max(n_queries, 0), -1, dtype=np.int64)
    steps = np.arange(n_queries, dtype=np.int64)
    level = (visits[kept].astype(np.int64)[:, None] + steps[None, :]).ravel()
    action = np.repeat(kept.astype(np.int64), n_queries)
    order = np.lexsort((action, level))[:n_queries]
    return action[order]


def split_round(total: int, weights: np.ndarray, q_samples: np.ndarray,
                keep: np.ndarray) -> list[int]:
    """The round's queries per sample, adaptive split (at least 1 each)."""
    s = len(weights)
    if total < s:
        return [1] * s
    cols = q_samples[:, keep]
    spread = np.nan_to_num(np.nanmax(cols, axis=1) - np.nanmin(cols, axis=1), nan=0.0) \
        if cols.size else np.zeros(s)
    share = weights * (spread + spread.mean() / 4.0)
    if not np.isfinite(share).all() or share.sum() <= 0.0:
        share = np.ones(s)
    rest = total - s
    raw = rest * share / share.sum()
    out = np.floor(raw).astype(int)
    for i in np.argsort(-(raw - out))[: rest - int(out.sum())]:
        out[i] += 1
    return [int(x) + 1 for x in out]
