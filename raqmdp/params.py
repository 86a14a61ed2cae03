"""Parameters of the models and of the planner, each in one frozen dataclass.

`IDMParams` is the paper's Table 1, `CostWeights` the cost function of section 4 (the
weights are not in the paper: see docs/cost.md for why these values), `PlannerConfig`
the tree-search settings of section 4. Everything else reads them from here; the numba
kernels receive them as the NamedTuples built by `kernel_params`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields
from typing import NamedTuple

RISK_MEASURES = ("mean-variance", "cvar", "lcb")  # PlannerConfig.risk (raqmdp.planning.risk)


def _check(condition: bool, owner: str, name: str, value, allowed: str) -> None:
    if not condition:
        raise ValueError(f"{owner}.{name} = {value!r}: must be {allowed}")


def _check_finite_positive(obj, *names: str) -> None:
    for name in names:
        value = getattr(obj, name)
        _check(
            isinstance(value, (int, float)) and math.isfinite(value) and value > 0,
            type(obj).__name__,
            name,
            value,
            "a finite number > 0",
        )


def _check_finite_nonnegative(obj, *names: str) -> None:
    for name in names:
        value = getattr(obj, name)
        _check(
            isinstance(value, (int, float)) and math.isfinite(value) and value >= 0,
            type(obj).__name__,
            name,
            value,
            "a finite number >= 0",
        )


@dataclass(frozen=True)
class IDMParams:
    """Intelligent driver model with the RSS safe distance (paper eq. 7-8, Table 1).

    a = a_max [1 - (v / v_desired)^4 - (s*(v, v_lead) / s)^2]
    s*(v, v_lead) = max{s_0, v rho + a_max rho^2 / 2 + (v + rho a_max)^2 / (2 b_safe)
                        - v_lead^2 / (2 b_max)}
    """

    s0_m: float = 2.0  # s_0, minimum distance in jammed traffic [m]
    rho_s: float = 0.25  # rho, response time [s]
    v_desired_mps: float = 29.17  # v_desired, desired velocity (105 km/h) [m/s]
    a_max_mps2: float = 2.0  # a_max, maximum acceleration [m/s^2]
    b_safe_mps2: float = 4.0  # b_safe, safe deceleration [m/s^2]
    b_max_mps2: float = 8.0  # b_max, maximum deceleration [m/s^2]

    def __post_init__(self) -> None:
        _check_finite_positive(
            self, "s0_m", "rho_s", "v_desired_mps", "a_max_mps2", "b_safe_mps2", "b_max_mps2"
        )
        _check(
            self.b_safe_mps2 <= self.b_max_mps2,
            "IDMParams",
            "b_safe_mps2",
            self.b_safe_mps2,
            f"<= b_max_mps2 ({self.b_max_mps2})",
        )


@dataclass(frozen=True)
class CostWeights:
    """Weights of the per-step cost (paper section 4: safety, comfort, performance).

    Per planner step of `step_s` seconds, with v the EV speed, a its effective acceleration
    (zero once stopped), j = (a - a_prev) / step_s its jerk, g the bumper gap to a vehicle
    in the EV's lane (ahead or behind) and s* the RSS safe distance toward it:

    speed     = speed * ((v_desired - v) / v_desired)^2           (performance)
    closeness = closeness * max(0, 1 - g / s*)^2                  (safety, per vehicle)
    crash     = crash + crash_per_mps * |v - v_other|             (safety, ends the search)
    brake     = hard_brake * max(0, -a - hard_brake_threshold)^2  (comfort)
    jerk      = jerk * j^2                                        (comfort)
    lane_change = lane_change, once per lane change started       (comfort)

    The defaults are the `calibrated` profile of raqmdp/data/cost_profiles.toml (the
    project's default; docs/cost.md has the values' reasons and the calibration rule).
    Only alpha times the cost scale matters: a full stop at -8 m/s^2 costs of order 100
    (36 per 0.5 s step), against a speed cost of order 1 per step, and a crash more than
    any avoidable trajectory over the horizon.
    """

    speed: float = 5.0
    closeness: float = 20.0
    crash: float = 1000.0
    crash_per_mps: float = 50.0
    hard_brake: float = 1.0
    hard_brake_threshold_mps2: float = 2.0
    jerk: float = 0.02
    lane_change: float = 1.0

    def __post_init__(self) -> None:
        _check_finite_nonnegative(self, *(f.name for f in fields(self)))


@dataclass(frozen=True)
class StopParams:
    """The comfortable stop behind a (nearly) stationary lead: part of the one lane-keeping
    acceleration model that the tree and the motion planner share (`raqmdp.tree.models`).

    The paper's IDM/RSS alone ends every stop at -b_max with about 0.5 m left; a driver
    (and the paper's MCTS-P1, which "has sufficient time in order to decelerate and stop
    behind the stationary object") stops smoothly. When the constant deceleration that
    stops the EV `gap_m` behind a lead slower than `stationary_lead_mps` is gentler than
    IDM's and at most b_safe, it is used instead, tapered to v / `taper_s` near
    standstill; when stopping there needs more than b_safe, the EV brakes at least that
    hard. Not in the paper: the project's choice (docs/planner.md).
    """

    gap_m: float = 4.0  # target gap of a comfortable stop (>= s_0) [m]
    stationary_lead_mps: float = 1.0  # leads slower than this get the comfortable stop [m/s]
    taper_s: float = 0.5  # near standstill, deceleration <= speed / taper_s [s]

    def __post_init__(self) -> None:
        _check_finite_positive(self, "gap_m", "taper_s")
        _check_finite_nonnegative(self, "stationary_lead_mps")


MAX_QUERIES = 10_000_000  # a tree takes about 160 bytes per query (raqmdp.tree.mcts.TreeBuffers)
MAX_DEPTH = 64
DOMINATED = ("allowed", "excluded")  # PlannerConfig.dominated
MAX_TERMINAL_STEPS = 600  # 5 minutes of rollout at 0.5 s


@dataclass(frozen=True)
class PlannerConfig:
    """Tree-search and risk settings (paper sections 3-4).

    depth: tree depth, planner steps (15 at 0.5 s = 7.5 s horizon).
    step_s: planner step (the behavior planner runs at 2 Hz).
    queries: tree queries per decision, split evenly over the belief samples (20K).
    uct_c: C, exploration constant of the UCT bound, in cost units.
    epsilon: epsilon of the epsilon-greedy rule at the root (1 = always least visited).
    alpha: risk-aversion coefficient of eq. 1 (Q mean - alpha * Q variance).
    discount: per-step discount of the cost (1 = plain sum over the horizon).
    rollout_a_min_mps2 / rollout_a_max_mps2: the rollout policy's IDM clip, [-8, 0].
    backup: "max" (Bellman backup: Q(s, a) = r + gamma max(rollout(s'), max_a' Q(s', a')),
        exact for this deterministic model) or "mean" (average return of the queries
        through the edge, the textbook MCTS). See docs/planner.md for why max is default.
    seed: seed of the planner's random stream (epsilon-greedy draws).
    risk: the decision's risk measure over the weighted per-sample Q (`raqmdp.planning.risk`):
        "mean-variance" (eq. 1, uses alpha), "cvar" (CVaR_risk_beta), "lcb"
        (Q mean - risk_kappa x Q standard deviation).
    risk_beta: beta of CVaR in [0, 1] (1: the mean; 0: the worst sample).
    risk_kappa: kappa of the lower confidence bound, >= 0.
    root_rule / split / rounds: how the queries are spent (`raqmdp.planning.allocation`): the
        paper's "epsilon-greedy" root and "even" split (defaults, one round), or "racing"
        at the root and/or an "adaptive" split over the samples, in `rounds` rounds, or
        "halving" (Sequential Halving at the root: its phases, not `rounds`; its settings
        `raqmdp.planning.allocation.HalvingSettings`, a planner argument).
    dominated: "allowed" (eq. 1's argmax over every action, the paper's) or "excluded"
        (over the actions no other action beats in every sample; `planner.combine`).
    terminal_steps: the terminal value at the horizon, in planner steps: a state at depth
        `depth` is worth the rollout policy continued for this many more steps (IDM
        clipped to [rollout_a_min, rollout_a_max], the same cost, the objects driving on);
        0 (default, the paper's): the horizon ends the sum (docs/planner.md).
    """

    depth: int = 15
    step_s: float = 0.5
    queries: int = 20_000
    uct_c: float = 10.0
    epsilon: float = 1.0
    alpha: float = 0.01
    discount: float = 1.0
    rollout_a_min_mps2: float = -8.0
    rollout_a_max_mps2: float = 0.0
    backup: str = "max"
    seed: int = 0
    risk: str = "mean-variance"
    risk_beta: float = 0.1
    risk_kappa: float = 1.0
    root_rule: str = "epsilon-greedy"
    split: str = "even"
    rounds: int = 8
    terminal_steps: int = 0
    dominated: str = "allowed"

    def __post_init__(self) -> None:
        name = "PlannerConfig"
        for key in ("depth", "queries", "seed"):
            value = getattr(self, key)
            _check(
                isinstance(value, int) and not isinstance(value, bool),
                name,
                key,
                value,
                "an integer",
            )
        _check(
            1 <= self.depth <= MAX_DEPTH,
            name,
            "depth",
            self.depth,
            f"an integer in [1, {MAX_DEPTH}]",
        )
        _check(
            1 <= self.queries <= MAX_QUERIES,
            name,
            "queries",
            self.queries,
            f"an integer in [1, {MAX_QUERIES}]",
        )
        _check(self.seed >= 0, name, "seed", self.seed, "an integer >= 0")
        _check_finite_positive(self, "step_s")
        _check_finite_nonnegative(self, "uct_c", "alpha")
        _check(
            isinstance(self.epsilon, (int, float)) and 0.0 <= self.epsilon <= 1.0,
            name,
            "epsilon",
            self.epsilon,
            "a number in [0, 1]",
        )
        _check(
            isinstance(self.discount, (int, float)) and 0.0 < self.discount <= 1.0,
            name,
            "discount",
            self.discount,
            "a number in (0, 1]",
        )
        _check(self.backup in ("max", "mean"), name, "backup", self.backup, '"max" or "mean"')
        _check(
            self.risk in RISK_MEASURES,
            name,
            "risk",
            self.risk,
            "one of " + ", ".join(RISK_MEASURES),
        )
        _check(
            isinstance(self.risk_beta, (int, float)) and 0.0 <= self.risk_beta <= 1.0,
            name,
            "risk_beta",
            self.risk_beta,
            "a number in [0, 1]",
        )
        _check_finite_nonnegative(self, "risk_kappa")
        _check(
            self.root_rule in ("epsilon-greedy", "racing", "halving"),
            name,
            "root_rule",
            self.root_rule,
            '"epsilon-greedy", "racing" or "halving"',
        )
        _check(
            self.split in ("even", "adaptive"), name, "split", self.split, '"even" or "adaptive"'
        )
        _check(
            isinstance(self.rounds, int)
            and not isinstance(self.rounds, bool)
            and 1 <= self.rounds <= 64,
            name,
            "rounds",
            self.rounds,
            "an integer in [1, 64]",
        )
        _check(
            self.dominated in DOMINATED,
            name,
            "dominated",
            self.dominated,
            " or ".join(f'"{d}"' for d in DOMINATED),
        )
        _check(
            isinstance(self.terminal_steps, int)
            and not isinstance(self.terminal_steps, bool)
            and 0 <= self.terminal_steps <= MAX_TERMINAL_STEPS,
            name,
            "terminal_steps",
            self.terminal_steps,
            f"an integer in [0, {MAX_TERMINAL_STEPS}]",
        )
        _check(
            self.rollout_a_min_mps2 <= self.rollout_a_max_mps2,
            name,
            "rollout_a_min_mps2",
            self.rollout_a_min_mps2,
            "<= rollout_a_max_mps2",
        )


class KernelParams(NamedTuple):
    """Flat float parameters for the numba kernels (built by `kernel_params`)."""

    s0: float
    rho: float
    v_des: float
    a_max: float
    b_safe: float
    b_max: float
    dt: float
    w_speed: float
    w_close: float
    w_crash: float
    w_crash_dv: float
    w_brake: float
    brake_thr: float
    w_jerk: float
    discount: float
    uct_c: float
    epsilon: float
    rollout_lo: float
    rollout_hi: float
    max_backup: float  # 1.0: Bellman (max) backup, 0.0: mean backup
    stop_gap: float
    stop_lead_v: float
    stop_taper: float
    w_lane_change: float
    lc_steps: float  # planner steps of a lane change (ActionSpace.lane_change_s / step_s)
    terminal_steps: float  # rollout steps past the horizon (PlannerConfig.terminal_steps)


def kernel_params(
    idm: IDMParams = IDMParams(),
    cost: CostWeights = CostWeights(),
    planner: PlannerConfig = PlannerConfig(),
    stop: StopParams = StopParams(),
    lane_change_s: float = 3.0,
) -> KernelParams:
    lc_steps = int(round(lane_change_s / planner.step_s))
    if lc_steps < 1:
        raise ValueError(
            f"lane_change_s = {lane_change_s!r}: must last at least one planner "
            f"step ({planner.step_s} s)"
        )
    if stop.gap_m < idm.s0_m:
        raise ValueError(
            f"StopParams.gap_m = {stop.gap_m!r}: must be >= IDMParams.s0_m ({idm.s0_m})"
        )
    return KernelParams(
        s0=float(idm.s0_m),
        rho=float(idm.rho_s),
        v_des=float(idm.v_desired_mps),
        a_max=float(idm.a_max_mps2),
        b_safe=float(idm.b_safe_mps2),
        b_max=float(idm.b_max_mps2),
        dt=float(planner.step_s),
        w_speed=float(cost.speed),
        w_close=float(cost.closeness),
        w_crash=float(cost.crash),
        w_crash_dv=float(cost.crash_per_mps),
        w_brake=float(cost.hard_brake),
        brake_thr=float(cost.hard_brake_threshold_mps2),
        w_jerk=float(cost.jerk),
        discount=float(planner.discount),
        uct_c=float(planner.uct_c),
        epsilon=float(planner.epsilon),
        rollout_lo=float(planner.rollout_a_min_mps2),
        rollout_hi=float(planner.rollout_a_max_mps2),
        max_backup=1.0 if planner.backup == "max" else 0.0,
        stop_gap=float(stop.gap_m),
        stop_lead_v=float(stop.stationary_lead_mps),
        stop_taper=float(stop.taper_s),
        w_lane_change=float(cost.lane_change),
        lc_steps=float(lc_steps),
        terminal_steps=float(planner.terminal_steps),
    )
