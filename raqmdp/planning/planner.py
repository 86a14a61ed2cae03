"""RA-QMDP: belief -> samples -> one MCTS per sample -> risk-averse choice (paper sec. 3).

Q_hat(b, a)   = sum_i W_i Q_MDP(x_i, a)                      (eq. 3)
var_hat(b, a) = sum_i W_i (Q_MDP(x_i, a) - Q_hat(b, a))^2    (eq. 4)
a*            = argmax_a Q_hat(b, a) - alpha var_hat(b, a)   (eq. 1)

Q_MDP(x_i, a) is the root Q of the tree searched from sample x_i; the query budget is split
evenly over the samples. The baselines of the paper are this planner given other beliefs
(`raqmdp.planning.baselines`), never other code.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..actions import LANE_KEEP_FIVE, Action, ActionSpace
from ..params import CostWeights, IDMParams, PlannerConfig, StopParams, kernel_params
from ..tree.costs import TERMS
from ..tree.mcts import Queries, Root, Scene, TreeBuffers, run_search
from ..tree.road import lane_rows
from ..tree.rollout import step_terms_k
from .allocation import (
    HALVING,
    HalvingSettings,
    candidates,
    forced_roots,
    halving_first,
    halving_keep,
    halving_rest,
    split_round,
)
from .belief import Belief, Sample
from .risk import risk_scores
from .unscented import SamplingConfig, belief_samples


@dataclass(frozen=True)
class Decision:
    """Everything a decision was made from (arrays are [A] per action, [S, A] per sample)."""

    action_index: int
    action: Action
    score: np.ndarray  # Q_hat - alpha var_hat
    q_mean: np.ndarray  # Q_hat, eq. 3 (reward = negative cost)
    q_var: np.ndarray  # var_hat, eq. 4
    q_samples: np.ndarray  # Q_MDP(x_i, a)
    visits: np.ndarray  # root visits N(x_i, a)
    weights: np.ndarray  # W_i of each sample [S]
    samples: tuple[Sample, ...]
    n_used: int  # n_s of eq. 2 after pruning
    queries_per_sample: tuple[int, ...]
    planning_ms: float
    n_lanes: int = 0  # lanes of the belief's road (0: not known, e.g. of_action)

    @classmethod
    def of_action(
        cls,
        actions: ActionSpace,
        index: int,
        planning_ms: float = 0.0,
        score: np.ndarray | None = None,
    ) -> "Decision":
        """A decision without a tree: action `index` of `actions` (for planners of one's own;
        per-action arrays are the optional `score`, or empty)."""
        n = len(actions)
        empty = np.full(n, np.nan) if score is None else np.asarray(score, dtype=np.float64)
        return cls(
            int(index),
            actions[index],
            empty,
            np.full(n, np.nan),
            np.full(n, np.nan),
            np.empty((0, n)),
            np.empty((0, n), dtype=np.int64),
            np.empty(0),
            (),
            0,
            (),
            float(planning_ms),
        )


def dominated_actions(q_samples: np.ndarray) -> np.ndarray:
    """bool [A]: actions that another action beats in every sample (>= in each, > in one).

    q_samples [S, A]; an action with a NaN Q (not tried) neither dominates nor is
    dominated. Mean-variance can choose such an action: when one sample's every action
    crashes, its variance shrinks as the other samples' Q fall toward the crash.
    """
    q = np.asarray(q_samples, dtype=np.float64)
    tried = np.isfinite(q).all(axis=0)
    out = np.zeros(q.shape[1], dtype=bool)
    for a in np.flatnonzero(tried):
        for b in np.flatnonzero(tried):
            if b != a and np.all(q[:, b] >= q[:, a]) and np.any(q[:, b] > q[:, a]):
                out[a] = True
                break
    return out


def combine(
    q_samples: np.ndarray,
    weights: np.ndarray,
    alpha: float,
    risk: str = "mean-variance",
    beta: float = 1.0,
    kappa: float = 0.0,
    allow_none: bool = False,
    dominated: str = "allowed",
):
    """Eq. 3, 4 and 1: (q_mean, q_var, score, best index) from per-sample Q values.

    risk, beta, kappa: the risk measure of the score (`raqmdp.planning.risk`); the default is the
    paper's eq. 1, Q_hat - alpha var_hat. dominated: "allowed" (the paper's argmax over
    every action) or "excluded" (the argmax over the actions `dominated_actions` does not
    flag; the scores are reported unchanged).
    """
    q_samples = np.asarray(q_samples, dtype=np.float64)
    weights = np.asarray(weights, dtype=np.float64)
    q_mean = weights @ q_samples
    q_var = weights @ (q_samples - q_mean) ** 2
    score = risk_scores(q_samples, weights, q_mean, q_var, risk, alpha, beta, kappa)
    valid = np.isfinite(score)
    if dominated == "excluded":
        valid &= ~dominated_actions(q_samples)
    if not valid.any():
        if allow_none:
            return q_mean, q_var, score, -1
        raise ValueError("no action has a finite score (every action unvisited)")
    best = int(np.argmax(np.where(valid, score, -np.inf)))
    return q_mean, q_var, score, best


def split_queries(total: int, n_samples: int) -> list[int]:
    base, extra = divmod(total, n_samples)
    return [base + (1 if i < extra else 0) for i in range(n_samples)]


def _root(ego) -> Root:
    """The kernels' root state of a sample's EV (`raqmdp.planning.belief.EgoState`)."""
    lane, target, remaining = ego.lateral
    return Root(
        float(ego.position_m),
        float(ego.speed_mps),
        float(ego.accel_mps2),
        int(lane),
        int(target),
        int(remaining),
    )


class RAQMDPPlanner:
    """The behavior planner: `decide(belief) -> Decision`.

    config: tree-search and risk settings (defaults: the paper's section 4).
    actions: the action space (default: the five LaneKeep intervals).
    idm, cost: model and cost parameters (Table 1; the project's cost weights).
    sampling: how the belief is sampled (W0, pruning).
    stop: the comfortable stop of the lane-keeping model (shared with the motion planner).
    halving: the settings of root_rule "halving" (default: the chosen ones,
    `raqmdp.planning.allocation.HALVING`).
    The planner owns its random stream, seeded by `config.seed`: the same belief sequence
    gives the same decisions.
    """

    def __init__(
        self,
        config: PlannerConfig = PlannerConfig(),
        actions: ActionSpace = LANE_KEEP_FIVE,
        idm: IDMParams = IDMParams(),
        cost: CostWeights = CostWeights(),
        sampling: SamplingConfig = SamplingConfig(),
        stop: StopParams = StopParams(),
        *,
        halving: HalvingSettings = HALVING,
    ):
        self.config = config
        self.halving = halving
        self.actions = actions
        self.idm = idm
        self.cost = cost
        self.sampling = sampling
        self.stop = stop
        self._params = kernel_params(idm, cost, config, stop, actions.lane_change_s)
        self._acts = actions.table()
        self._rng = np.random.Generator(np.random.PCG64(np.random.SeedSequence(config.seed)))
        self._buffers = TreeBuffers(config.queries, len(actions), config.depth)
        self._out_q = np.empty(len(actions))
        self._out_n = np.empty(len(actions), dtype=np.int64)
        self._round_buffers: list[TreeBuffers] = []  # one tree per sample (rounds)

    def _search(self, sample: Sample, n_queries: int, road: np.ndarray, n_lanes: int):
        uniforms = self._rng.random(n_queries)
        objs, lane_start = lane_rows(sample.objects, n_lanes)
        scene = Scene(objs, lane_start, road, self._acts, float(self.sampling.ego_length_m))
        queries = Queries(self.config.depth, n_queries, uniforms, None, 0)
        run_search(
            self._buffers, _root(sample.ego), scene, queries, self._params, self._out_q, self._out_n
        )
        return self._out_q.copy(), self._out_n.copy()

    def _rounds(self, samples, weights: np.ndarray, road: np.ndarray, n_lanes: int):
        """The search in rounds (`raqmdp.planning.allocation`): racing or halving at the root and/or
        the adaptive split. Returns (q_samples, visits, queries per sample, the actions
        kept in the last round)."""
        c = self.config
        s, n_act = len(samples), len(self.actions)
        while len(self._round_buffers) < s:
            self._round_buffers.append(TreeBuffers(c.queries, n_act, c.depth))
        state: dict[str, Any] = {
            "nodes": [0] * s,
            "q": np.full((s, n_act), np.nan),
            "visits": np.zeros((s, n_act), dtype=np.int64),
            "spent": [0] * s,
            "rows": [lane_rows(sample.objects, n_lanes) for sample in samples],
        }
        halving = c.root_rule == "halving"
        # halving's phase 1 gives every tree at least one query (c.queries >= s)
        plan = (
            [(n_act, max(s, halving_first(c.queries, n_act, self.halving)))]
            if halving
            else [(n_act, total) for total in split_queries(c.queries, self._n_rounds(s))]
        )
        keep = np.ones(n_act, dtype=bool)
        r = 0
        while r < len(plan):
            k, total = plan[r]
            q_samples, visits = state["q"], state["visits"]
            if r > 0 and c.root_rule != "epsilon-greedy":
                _, _, score, _ = combine(
                    q_samples,
                    weights,
                    c.alpha,
                    c.risk,
                    c.risk_beta,
                    c.risk_kappa,
                    allow_none=True,
                    dominated=c.dominated,
                )
                keep = (
                    halving_keep(score, keep, k, self.halving.ties)
                    if halving
                    else candidates(score, visits, c.uct_c)
                )
            # (the adaptive split gives each sample one query at least: a round of fewer
            # queries than samples, halving's at tiny budgets, is split evenly instead)
            budgets = (
                split_round(total, weights, q_samples, keep)
                if c.split == "adaptive" and r > 0 and total >= s
                else split_queries(total, s)
            )
            self._round(
                samples, budgets, keep if c.root_rule != "epsilon-greedy" else None, road, state
            )
            if halving and r == 0:
                tried = int(np.isfinite(state["q"]).all(axis=0).sum())
                plan += halving_rest(c.queries - total, tried, self.halving)
            r += 1
        return state["q"], state["visits"], tuple(state["spent"]), keep

    def _n_rounds(self, s: int) -> int:
        """`rounds`, fewer when the budget cannot give each of the s trees a query in
        every round (racing's first round must try every tree, or no action has a
        finite score)."""
        return max(1, min(self.config.rounds, self.config.queries // s))

    def _round(self, samples, budgets, keep, road, state) -> None:
        """One round: each sample's tree continued by its budget, the root actions forced
        over `keep` (least visited first) unless keep is None (the kernel's own rule)."""
        c = self.config
        for i, (sample, n_queries) in enumerate(zip(samples, budgets)):
            if n_queries < 1:
                continue
            forced = None if keep is None else forced_roots(state["visits"][i], keep, n_queries)
            rows = state["rows"][i]
            scene = Scene(rows[0], rows[1], road, self._acts, float(self.sampling.ego_length_m))
            draws = self._rng.random(n_queries)
            queries = Queries(c.depth, n_queries, draws, forced, state["nodes"][i])
            state["nodes"][i] = run_search(
                self._round_buffers[i],
                _root(sample.ego),
                scene,
                queries,
                self._params,
                self._out_q,
                self._out_n,
            )
            state["q"][i], state["visits"][i] = self._out_q, self._out_n
            state["spent"][i] += n_queries

    def first_step_costs(self, decision: Decision) -> np.ndarray:
        """float64 [S, A, len(raqmdp.tree.costs.TERMS)]: each cost term of the first step of
        each action in each sample of `decision` (NaN where the action was not offered or
        not tried). What a trace shows to explain a choice; not part of the decision."""
        out = np.full((len(decision.samples), len(self.actions), len(TERMS)), np.nan)
        for i, sample in enumerate(decision.samples):
            # the road's lanes, as the tree had them: a lane change's target lane must be
            # one of them (a count from the sample's own lanes missed an empty lane left
            # of the EV, and the kernel read past lane_start)
            n_lanes = decision.n_lanes or 1 + int(
                max(
                    [sample.ego.lane + 1, *(sample.ego.lateral[:2])]
                    + [int(obj_lane) for obj_lane in sample.objects[:, 4]]
                )
            )
            objs, lane_start = lane_rows(sample.objects, n_lanes)
            lane, target, remaining = sample.ego.lateral
            for a in range(len(self.actions)):
                if not np.isfinite(decision.q_samples[i, a]):
                    continue
                lo, hi, offset, kind = self._acts[a]
                out[i, a] = step_terms_k(
                    float(sample.ego.position_m),
                    float(sample.ego.speed_mps),
                    float(sample.ego.accel_mps2),
                    lane,
                    target,
                    remaining,
                    0.0,
                    lo,
                    hi,
                    int(kind),
                    int(offset),
                    objs,
                    lane_start,
                    float(self.sampling.ego_length_m),
                    self._params,
                )
        return out

    def decide(self, belief: Belief) -> Decision:
        start = time.perf_counter()
        sample_set = belief_samples(belief, self.sampling)
        samples = sample_set.samples
        budgets = split_queries(self.config.queries, len(samples))
        if min(budgets) < 1:
            raise ValueError(
                f"queries = {self.config.queries} is fewer than the {len(samples)} belief samples"
            )
        n_act = len(self.actions)
        weights = np.array([s.weight for s in samples])
        road, n_lanes = belief.road.array(), belief.road.n_lanes
        if not 0 <= belief.ego.lane < n_lanes:
            raise ValueError(
                f"the EV's lane {belief.ego.lane} is not a lane of the belief's "
                f"road (0..{n_lanes - 1})"
            )
        if self.config.root_rule == "epsilon-greedy" and self.config.split == "even":
            q_samples = np.empty((len(samples), n_act))
            visits = np.empty((len(samples), n_act), dtype=np.int64)
            for i, (sample, n_queries) in enumerate(zip(samples, budgets)):
                q_samples[i], visits[i] = self._search(sample, n_queries, road, n_lanes)
        survivors = None
        if self.config.root_rule != "epsilon-greedy" or self.config.split != "even":
            q_samples, visits, budgets, keep = self._rounds(samples, weights, road, n_lanes)
            if self.config.root_rule == "halving" and self.halving.final == "survivors":
                survivors = keep
        # An action a tree never tried (fewer queries than actions) has no Q: unusable.
        c = self.config
        q_mean, q_var, score, best = combine(
            q_samples, weights, c.alpha, c.risk, c.risk_beta, c.risk_kappa, dominated=c.dominated
        )
        if survivors is not None and np.isfinite(score[survivors]).any():
            best = int(np.argmax(np.where(survivors & np.isfinite(score), score, -np.inf)))
        elapsed_ms = (time.perf_counter() - start) * 1e3
        return Decision(
            best,
            self.actions[best],
            score,
            q_mean,
            q_var,
            q_samples,
            visits,
            weights,
            samples,
            sample_set.n_used,
            tuple(budgets),
            elapsed_ms,
            n_lanes,
        )
