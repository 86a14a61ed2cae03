"""Parameters of the models and of the planner, each in one frozen dataclass.

`IDMParams` is the paper's Table 1, `CostWeights` the cost function of section 4 (the
weights are not in the paper: see docs/cost.md for why these values), `PlannerConfig`
the tree-search settings of section 4. Everything else reads them from here; the numba
kernels receive them as the NamedTuples built by `kernel_params`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

from .rules import Rule, check_fields, ruled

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


WEIGHT_MAX = 1e6  # cost weights and UCT's C: the tree's costs must stay finite
WEIGHT = Rule("float", 0, WEIGHT_MAX, help="a weight of the per-step cost (docs/cost.md)")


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

    speed: float = ruled(5.0, WEIGHT)
    closeness: float = ruled(20.0, WEIGHT)
    crash: float = ruled(1000.0, WEIGHT)
    crash_per_mps: float = ruled(50.0, WEIGHT)
    hard_brake: float = ruled(1.0, WEIGHT)
    hard_brake_threshold_mps2: float = ruled(2.0, Rule("float", 0, WEIGHT_MAX, unit="m/s^2"))
    jerk: float = ruled(0.02, WEIGHT)
    lane_change: float = ruled(1.0, WEIGHT)

    def __post_init__(self) -> None:
        check_fields(self)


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


MAX_QUERIES = 10_000_000  # a tree takes 192 bytes per node, one per query (tree_arrays.TreeBuffers)
MAX_DEPTH = 64
MAX_ROUNDS = 64  # racing / the adaptive split: beyond it a round has too few queries to rank
MAX_TERMINAL_STEPS = 600  # 5 minutes of rollout at 0.5 s
ALPHA_MAX = 1e6  # alpha * Var(Q) must stay finite (Var(Q) ~ 1e6 at most)
KAPPA_MAX = 1e3  # lcb's standard deviations below the mean
BACKUPS = ("max", "mean")  # PlannerConfig.backup
ROOT_RULES = ("epsilon-greedy", "racing", "halving")  # PlannerConfig.root_rule (allocation)
SPLITS = ("even", "adaptive")  # PlannerConfig.split (raqmdp.planning.allocation)
DOMINATED = ("allowed", "excluded")  # PlannerConfig.dominated


@dataclass(frozen=True)
class PlannerConfig:
    """Tree-search and risk settings (paper sections 3-4); each field's rule (bounds,
    allowed values, help) is declared with it, and `__post_init__` checks them.

    backup: "max" (Bellman backup: Q(s, a) = r + gamma max(rollout(s'), max_a' Q(s', a')),
        exact for this deterministic model) or "mean" (average return of the queries
        through the edge, the textbook MCTS). See docs/planner.md for why max is default.
    risk: the decision's risk measure over the weighted per-sample Q (`raqmdp.planning.risk`):
        "mean-variance" (eq. 1, uses alpha), "cvar" (CVaR_risk_beta), "lcb"
        (Q mean - risk_kappa x Q standard deviation).
    root_rule / split / rounds: how the queries are spent (`raqmdp.planning.allocation`): the
        paper's "epsilon-greedy" root and "even" split (defaults, one round), or "racing"
        at the root and/or an "adaptive" split over the samples, in `rounds` rounds, or
        "halving" (Sequential Halving at the root: its phases, not `rounds`; its settings
        `raqmdp.planning.allocation.HalvingSettings`, a planner argument).
    dominated: "allowed" (eq. 1's argmax over every action, the paper's) or "excluded"
        (over the actions no other action beats in every sample; `planner.combine`).
    terminal_steps: a state at depth `depth` is worth the rollout policy continued for
        this many more steps (IDM clipped to [rollout_a_min, rollout_a_max], the same cost,
        the objects driving on); 0 (the paper's): the horizon ends the sum (docs/planner.md).
    """

    depth: int = ruled(15, Rule("int", 1, MAX_DEPTH, unit="planner steps", help="tree depth"))
    step_s: float = ruled(
        0.5, Rule("float", 0, low_open=True, unit="s", help="planner step (2 Hz)")
    )
    queries: int = ruled(
        20_000,
        Rule("int", 1, MAX_QUERIES, help="tree queries per decision, split over the samples"),
    )
    uct_c: float = ruled(
        10.0, Rule("float", 0, WEIGHT_MAX, help="UCT exploration constant C in cost units")
    )
    epsilon: float = ruled(
        1.0,
        Rule("float", 0, 1, help="root epsilon-greedy: share of least-visited picks"),
    )
    alpha: float = ruled(
        0.01, Rule("float", 0, ALPHA_MAX, help="risk aversion alpha of eq. 1 (mean-variance)")
    )
    discount: float = ruled(
        1.0, Rule("float", 0, 1, low_open=True, help="per-step discount (1: plain sum)")
    )
    rollout_a_min_mps2: float = -8.0  # the rollout policy's IDM clip, [-8, 0] [m/s^2]
    rollout_a_max_mps2: float = 0.0
    backup: str = ruled(
        "max", Rule("choice", choices=BACKUPS, help="tree backup: max (Bellman) or mean")
    )
    seed: int = ruled(0, Rule("int", 0, help="seed of the planner's epsilon-greedy draws"))
    risk: str = ruled(
        "mean-variance",
        Rule("choice", choices=RISK_MEASURES, help="the decision's risk measure (eq. 1)"),
    )
    risk_beta: float = ruled(0.1, Rule("float", 0, 1, help="CVaR's tail share beta"))
    risk_kappa: float = ruled(
        1.0, Rule("float", 0, KAPPA_MAX, help="lcb: standard deviations below the mean")
    )
    root_rule: str = ruled(
        "epsilon-greedy",
        Rule(
            "choice",
            choices=ROOT_RULES,
            help="how the root spends the queries: the paper's epsilon-greedy, racing or "
            "Sequential Halving (halving) on the risk-averse score (docs/allocation.md)",
        ),
    )
    split: str = ruled(
        "even",
        Rule(
            "choice",
            choices=SPLITS,
            help="how the queries are split over the belief samples: even (the paper's) "
            "or adaptive",
        ),
    )
    rounds: int = ruled(
        8,
        Rule(
            "int",
            1,
            MAX_ROUNDS,
            help="search rounds of racing / the adaptive split (halving has its own phases)",
        ),
    )
    terminal_steps: int = ruled(
        0,
        Rule(
            "int",
            0,
            MAX_TERMINAL_STEPS,
            help="terminal value at the horizon: the rollout policy continued this many "
            "planner steps past depth (0: none, the paper's; docs/planner.md)",
        ),
    )
    dominated: str = ruled(
        "allowed",
        Rule(
            "choice",
            choices=DOMINATED,
            help="eq. 1's argmax over every action (allowed, the paper's) or only over those "
            "no other action beats in every belief sample (excluded)",
        ),
    )

    def __post_init__(self) -> None:
        check_fields(self)
        _check(
            self.rollout_a_min_mps2 <= self.rollout_a_max_mps2,
            "PlannerConfig",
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
