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
- root_rule "halving": Sequential Halving at the root (Karnin, Koren and Somekh, "Almost
  optimal exploration in multi-armed bandits", ICML 2013; the root of the Gumbel MuZero
  policy of DeepMind's mctx). The queries go in phases; in each phase every kept action
  gets an equal share of the root visits in every sample's tree (forced, least visited
  first), then only the better half by the decision's score (eq. 1 or `risk`, from every
  sample's tree so far) is kept: m, ceil(m / 2), ..., down to `HalvingSettings.floor`
  actions, ceil(log2 m) phases for a floor of 2. Phase 1 (every action) gets the share
  `first` of the budget (0: Karnin's equal phases), the later phases the rest evenly; the
  rounding leftovers go to the last phase (mctx halves by floor(k / 2) and repeats the
  last size: `halve = "floor"`). m counts the actions the action space has;
  after phase 1 the halving runs on the actions every tree tried (an action the road does
  not offer at the root has no Q: its forced queries went to the least visited offered
  action). The settings are chosen on half of the recorded beliefs
  (`runners/paper/halving_calibration.py`, docs/allocation.md).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..params import ROOT_RULES, SPLITS  # noqa: F401  declared with PlannerConfig's rules

HALVING_FINAL = ("all", "survivors")
HALVING_TIES = ("keep", "index")
HALVING_HALVE = ("ceil", "floor")


@dataclass(frozen=True)
class HalvingSettings:
    """The settings of root_rule "halving" (`raqmdp.planning.allocation`).

    first: the share of the budget of phase 1, over every action, in [0, 1); 0: Karnin's
        equal phases (1 / the number of phases).
    floor: halving stops at this many actions (>= 1): the last phase's.
    final: the decision's argmax over "all" actions (eq. 1 as always) or only over the
        last phase's "survivors".
    ties: at the cut, actions whose score equals the last kept one's are all kept
        ("keep") or the lowest index goes first ("index").
    halve: each phase keeps ceil(k / 2) actions ("ceil", Karnin's) or floor(k / 2)
        ("floor", mctx's `get_sequence_of_considered_visits`: its phases stay
        ceil(log2 m), the last size repeated, so the last phase is longer).
    """

    first: float = 0.0
    floor: int = 2
    final: str = "all"
    ties: str = "keep"
    halve: str = "ceil"

    def __post_init__(self) -> None:
        if not (isinstance(self.first, (int, float)) and 0.0 <= self.first < 1.0):
            raise ValueError(f"HalvingSettings.first = {self.first!r}: a number in [0, 1)")
        if not (isinstance(self.floor, int) and self.floor >= 1):
            raise ValueError(f"HalvingSettings.floor = {self.floor!r}: an integer >= 1")
        if self.final not in HALVING_FINAL:
            raise ValueError(
                f"HalvingSettings.final = {self.final!r}: one of " + ", ".join(HALVING_FINAL)
            )
        if self.halve not in HALVING_HALVE:
            raise ValueError(
                f"HalvingSettings.halve = {self.halve!r}: one of " + ", ".join(HALVING_HALVE)
            )
        if self.ties not in HALVING_TIES:
            raise ValueError(
                f"HalvingSettings.ties = {self.ties!r}: one of " + ", ".join(HALVING_TIES)
            )


HALVING = HalvingSettings(first=0.75, floor=3)  # chosen on the tuning half (docs/allocation.md)


def even_parts(total: int, n: int) -> list[int]:
    """total split into n parts as evenly as possible, the larger ones first."""
    base, extra = divmod(total, n)
    return [base + (1 if i < extra else 0) for i in range(n)]


def halving_sizes(m: int, floor: int = 2, halve: str = "ceil") -> list[int]:
    """The kept actions of each phase: m, ceil(m / 2), ... down to `floor` (>= 1 phase);
    halve "floor": m, floor(m / 2), ..., then `floor` repeated up to ceil(log2 m) phases
    (mctx's schedule)."""
    floor = max(floor, 1)
    sizes = [max(m, 1)]
    while sizes[-1] > floor:
        k = sizes[-1]
        sizes.append(max(floor, k // 2 if halve == "floor" else -(-k // 2)))
    if halve == "floor" and m > 1:
        sizes += [sizes[-1]] * (math.ceil(math.log2(m)) - len(sizes))
    return sizes


def halving_first(total: int, m: int, settings: HalvingSettings = HALVING) -> int:
    """The queries of phase 1 (every action) of a budget of `total` over m actions."""
    n_phases = len(halving_sizes(m, settings.floor, settings.halve))
    if n_phases == 1:
        return total
    if settings.first > 0.0:
        return min(total, max(1, int(round(total * settings.first))))
    return even_parts(total, n_phases)[0]


def halving_rest(left: int, m: int, settings: HalvingSettings = HALVING) -> list[tuple[int, int]]:
    """(kept actions, queries) of the phases after phase 1, m the actions tried in it:
    the halving from m on, the `left` queries split evenly over its phases, the rounding
    leftovers last. No halving left (m <= floor): one phase that continues the m."""
    sizes = halving_sizes(m, settings.floor, settings.halve)[1:] or [max(m, 1)]
    if left <= 0:
        return []
    parts = even_parts(left, len(sizes))[::-1]  # the larger parts last
    return list(zip(sizes, parts))


def halving_keep(score: np.ndarray, keep: np.ndarray, k: int, ties: str = "keep") -> np.ndarray:
    """bool [A]: the k best kept actions by score (NaN: untried, never kept unless no
    kept action has a score); ties at the cut: all kept ("keep") or lowest index first."""
    alive = keep & np.isfinite(score)
    if not alive.any():
        return keep.copy()
    idx = np.flatnonzero(alive)
    order = idx[np.lexsort((idx, -score[idx]))]  # best first, lowest index on ties
    out = np.zeros_like(keep)
    out[order[:k]] = True
    if ties == "keep" and len(order) > k:
        cut = score[order[k - 1]]
        out[idx[score[idx] >= cut]] = True
    return out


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


def split_round(
    total: int, weights: np.ndarray, q_samples: np.ndarray, keep: np.ndarray
) -> list[int]:
    """The round's queries per sample, adaptive split (at least 1 each)."""
    s = len(weights)
    if total < s:
        return [1] * s
    cols = q_samples[:, keep]
    spread = (
        np.nan_to_num(np.nanmax(cols, axis=1) - np.nanmin(cols, axis=1), nan=0.0)
        if cols.size
        else np.zeros(s)
    )
    share = weights * (spread + spread.mean() / 4.0)
    if not np.isfinite(share).all() or share.sum() <= 0.0:
        share = np.ones(s)
    rest = total - s
    raw = rest * share / share.sum()
    out = np.floor(raw).astype(int)
    for i in np.argsort(-(raw - out))[: rest - int(out.sum())]:
        out[i] += 1
    return [int(x) + 1 for x in out]
