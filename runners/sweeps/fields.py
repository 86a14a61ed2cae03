"""Every episode config field, declared once: name, kind, what is allowed, help, where it
goes. The grid's validation (`runners.sweeps.grid_file.normalize_value`), the `raqmdp run` flags
(`--<name with dashes>`, plus older aliases), the table's config columns (in this order)
and `runners.sweeps.episodes.build_config` all read this table; `tests/runners/sweeps/test_fields.py` walks it.

kind: "str", "planner", "choice" (one of `CHOICES[name]`), "outputs" (a comma-separated
subset of `SUMO_OUTPUTS`), "args" (SUMO options, split like a shell), "int>=0", "int>=1",
"float", "float>=0", "float>0", "float01" (in [0, 1]), "float(0,1)" (open). \
Units are in the names (SI).
`NOT_IN_KEY` fields say where results go, not what they are: the episode key ignores them.
"""

from __future__ import annotations

from dataclasses import dataclass

from raqmdp.actions import ACTION_SPACES
from raqmdp.params import DOMINATED, MAX_DEPTH, MAX_QUERIES
from raqmdp.planning.allocation import ROOT_RULES, SPLITS
from raqmdp.planning.baselines import PHANTOM_MODELS
from raqmdp.planning.intention import INTENTION_MODES
from raqmdp.planning.profiles import DEFAULT_PROFILE, WEIGHT_KEYS, profile_names
from raqmdp.planning.registry import BUILT_IN
from raqmdp.planning.risk import RISK_MEASURES

from .plugins import WHAT as PLUGIN
from .sumo_args import ALLOWED as SUMO_ARGS_ALLOWED

COST_KEYS = tuple(f"cost_{k}" for k in WEIGHT_KEYS)  # cost_<CostWeights field>
BACKUPS = ("max", "mean")
# SUMO's own outputs an episode can write (new ones go last: the canonical order of a
# value, and so the episode keys of the older ones, stay as they were)
SUMO_OUTPUTS = ("fcd", "ssm", "tripinfo", "emission", "lanechange")
NOT_IN_KEY = ("sumo_output_dir",)
# Upper bounds of numbers, each with its reason:
ALPHA_MAX = 1e6  # alpha * Var(Q) must stay finite (Var(Q) ~ 1e6 at most)
# A sensor range or detection width of 10 km is longer than every road of a scenario (at
# that range detection is certain wherever the ego can be); beyond it the logistic
# p(R) and the at-range phantom overflow to inf and the row's metrics come out empty.
LENGTH_MAX_M = 1e4
SPEED_NOISE_MAX_MPS = 100.0  # a speed bias std beyond any road speed
DENSITY_MAX_PER_KM = 200.0  # a standstill jam holds about 140 vehicles per km and lane
WEIGHT_MAX = 1e6  # cost weights and UCT's C: the tree's costs must stay finite
KAPPA_MAX = 1e3  # lcb's standard deviations below the mean
# Seeds are stored and read back as 64-bit integers (pandas, numpy); SUMO's own seed is
# derived from SeedSequence(seed) (a 31-bit draw: the row's sumo_seed), never truncated.
SEED_MAX = 2**63 - 1


@dataclass(frozen=True)
class Field:
    name: str
    kind: str
    allowed: str
    help: str
    target: str  # where the value goes (documentation; build_config does it)
    aliases: tuple[str, ...] = ()  # older flag spellings that still work
    upper: float | None = None  # inclusive upper bound of a number (kind "float": of |x|)

    @property
    def flag(self) -> str:
        return "--" + self.name.replace("_", "-")


DECLARATIONS: tuple[Field, ...] = (
    Field(
        "scenario",
        "str",
        "a non-empty scenario name or folder path",
        "a folder under sumo_scenarios/ or a path to one",
        "Scenario (load_scenario)",
    ),
    Field(
        "planner",
        "planner",
        "one of " + ", ".join(BUILT_IN) + " or 'package.module:Name' (" + PLUGIN + ")",
        "the behavior planner (docs/planner_plugins.md); default ra-qmdp",
        "raqmdp.planning.registry.planner_spec",
    ),
    Field(
        "alpha",
        "float>=0",
        f"a number in [0, {ALPHA_MAX:g}]",
        "risk aversion alpha of eq. 1 (mean-variance; default 0.01)",
        "PlannerConfig.alpha",
        upper=ALPHA_MAX,
    ),
    Field(
        "epsilon",
        "float01",
        "a number in [0, 1]",
        "root epsilon-greedy: share of least-visited picks (default 1)",
        "PlannerConfig.epsilon",
    ),
    Field(
        "sensor_range_m",
        "float>0",
        f"a number > 0 and <= {LENGTH_MAX_M:g}",
        "sensor range R: 10% detection probability [m] (default: the scenario's)",
        "SensorParams.range_m",
        ("--sensor-range",),
        upper=LENGTH_MAX_M,
    ),
    Field(
        "queries",
        "int>=1",
        f"an integer in [1, {MAX_QUERIES}]",
        "tree queries per decision, split over the samples (default 20000)",
        "PlannerConfig.queries",
        upper=MAX_QUERIES,
    ),
    Field(
        "depth",
        "int>=1",
        f"an integer in [1, {MAX_DEPTH}]",
        "tree depth in 0.5 s steps (default 15)",
        "PlannerConfig.depth",
        upper=MAX_DEPTH,
    ),
    Field(
        "seed",
        "int>=0",
        f"an integer in [0, {SEED_MAX}]",
        "episode seed (every random stream; default 0)",
        "EpisodeConfig.seed",
        upper=SEED_MAX,
    ),
    Field(
        "detection_width_m",
        "float>0",
        f"a number > 0 and <= {LENGTH_MAX_M:g}",
        "width k of the logistic detection curve [m] (default: the scenario's)",
        "SensorParams.detection_width_m",
        ("--detection-width",),
        upper=LENGTH_MAX_M,
    ),
    Field(
        "speed_noise_mps",
        "float>=0",
        f"a number in [0, {SPEED_NOISE_MAX_MPS:g}]",
        "initial std of the merging vehicle's speed bias [m/s] (default: the scenario's)",
        "SensorParams.speed_bias_std_mps",
        ("--speed-noise",),
        upper=SPEED_NOISE_MAX_MPS,
    ),
    Field(
        "ego_start_offset_m",
        "float",
        f"a number in [-{LENGTH_MAX_M:g}, {LENGTH_MAX_M:g}] (shift of the EV's start)",
        "shift of the EV's start along its lane [m] (default 0)",
        "the route file's departPos (raqmdp.cosim.variants)",
        upper=LENGTH_MAX_M,
    ),
    Field(
        "traffic_density",
        "float>=0",
        f"a number in [0, {DENSITY_MAX_PER_KM:g}] (vehicles per km per lane)",
        "generated traffic: vehicles per km per lane on the scenario's [traffic] lanes "
        "(0: none; default: the scenario's; docs/scenarios.md)",
        "Scenario.traffic.density_per_km (with_overrides)",
        upper=DENSITY_MAX_PER_KM,
    ),
    Field(
        "cost_profile",
        "choice",
        "one of " + ", ".join(profile_names()),
        f"named cost weights and UCT constant (default {DEFAULT_PROFILE}; "
        "raqmdp/data/cost_profiles.toml)",
        "raqmdp.planning.profiles.cost_profile",
    ),
    *(
        Field(
            key,
            "float>=0",
            f"a number in [0, {WEIGHT_MAX:g}]",
            f"override the profile's {key.removeprefix('cost_')} weight (docs/cost.md)",
            f"CostWeights.{key.removeprefix('cost_')}",
            upper=WEIGHT_MAX,
        )
        for key in COST_KEYS
    ),
    Field(
        "uct_c",
        "float>=0",
        f"a number in [0, {WEIGHT_MAX:g}] (UCT exploration constant, cost units)",
        "UCT exploration constant C in cost units (default: the profile's)",
        "PlannerConfig.uct_c",
        upper=WEIGHT_MAX,
    ),
    Field(
        "backup",
        "choice",
        "one of " + ", ".join(BACKUPS),
        "tree backup: max (Bellman) or mean (default max)",
        "PlannerConfig.backup",
    ),
    Field(
        "phantom",
        "choice",
        "one of " + ", ".join(PHANTOM_MODELS),
        "where an undetected stationary object is assumed (default at-range)",
        "EpisodeConfig.phantom",
    ),
    Field(
        "risk",
        "choice",
        "one of " + ", ".join(RISK_MEASURES),
        "the decision's risk measure (default mean-variance, eq. 1)",
        "PlannerConfig.risk",
    ),
    Field(
        "risk_beta",
        "float01",
        "a number in [0, 1] (CVaR's tail share)",
        "CVaR's tail share beta (default 0.1)",
        "PlannerConfig.risk_beta",
    ),
    Field(
        "risk_kappa",
        "float>=0",
        f"a number in [0, {KAPPA_MAX:g}] (standard deviations below the mean)",
        "lcb: standard deviations below the mean (default 1)",
        "PlannerConfig.risk_kappa",
        upper=KAPPA_MAX,
    ),
    Field(
        "root_rule",
        "choice",
        "one of " + ", ".join(ROOT_RULES),
        "how the root spends the queries: the paper's epsilon-greedy, racing or "
        "Sequential Halving (halving) on the risk-averse score (raqmdp/planning/allocation.py, "
        "docs/allocation.md)",
        "PlannerConfig.root_rule",
    ),
    Field(
        "split",
        "choice",
        "one of " + ", ".join(SPLITS),
        "how the queries are split over the belief samples: even (the paper's) or adaptive",
        "PlannerConfig.split",
    ),
    Field(
        "rounds",
        "int>=1",
        "an integer in [1, 64]",
        "search rounds of racing / the adaptive split (default 8; halving has its own phases)",
        "PlannerConfig.rounds",
        upper=64,
    ),
    Field(
        "terminal_steps",
        "int>=0",
        "an integer in [0, 600] (planner steps past the horizon)",
        "terminal value at the horizon: the rollout policy continued this many 0.5 s steps "
        "past depth (0: none, the paper's; docs/planner.md)",
        "PlannerConfig.terminal_steps",
        upper=600,
    ),
    Field(
        "dominated",
        "choice",
        "one of " + ", ".join(DOMINATED),
        "eq. 1's argmax over every action (allowed, the paper's) or only over those no "
        "other action beats in every belief sample (excluded); default allowed",
        "PlannerConfig.dominated",
    ),
    Field(
        "actions",
        "choice",
        "one of " + ", ".join(ACTION_SPACES),
        "the planner's action space: lane-keep (the paper's five intervals), lane-change "
        "(+ LaneChange_L/R), lane-change-yield (+ Yield) (default: the scenario's; "
        "docs/lanes.md)",
        "EpisodeConfig.actions",
    ),
    Field(
        "intention",
        "choice",
        "one of " + ", ".join(INTENTION_MODES),
        "the merging vehicle's intention in the belief: none (it always goes) or "
        "estimate (p(yield) from perception; docs/intention.md; default none)",
        "IntentionConfig.mode",
    ),
    Field(
        "yield_share",
        "float01",
        "a number in [0, 1] (share of seeds the merger yields)",
        "share of seeds in which the merging vehicle yields, seed-matched across shares "
        "(default: the scenario's [intention] yield_share)",
        "IntentionConfig.yield_share",
    ),
    Field(
        "intention_prior",
        "float(0,1)",
        "a number in (0, 1)",
        "the intention estimate's prior p(yield) (default 0.5)",
        "IntentionConfig.prior",
    ),
    Field(
        "sumo_outputs",
        "outputs",
        "a comma-separated subset of " + ", ".join(SUMO_OUTPUTS),
        "SUMO's own outputs to write per episode: fcd (trajectories), ssm (the ego's "
        "time-to-collision; fills min_ttc_s), tripinfo (with the vehicles still "
        "driving at the end), emission (HBEFA per vehicle and step), lanechange",
        "SUMO options (runners.sweeps.sumo_outputs)",
    ),
    Field(
        "sumo_output_dir",
        "str",
        "a folder path",
        "where the SUMO outputs go, as <episode_key>.<output>.xml (default: beside the "
        "table, TABLE.sumo/, or the current folder)",
        "SUMO options (runners.sweeps.sumo_outputs)",
    ),
    Field(
        "sumo_args",
        "args",
        SUMO_ARGS_ALLOWED,
        "other SUMO options, appended last; refused before SUMO starts if they drive "
        "SUMO or place files, or if SUMO rejects them; an output whose file name holds "
        "{episode} is per episode: <sumo_output_dir>/<episode_key> (docs/sweeps.md)",
        "EpisodeConfig.sumo_args",
    ),
)
BY_NAME = {f.name: f for f in DECLARATIONS}
FIELDS: dict[str, tuple[str, str]] = {f.name: (f.kind, f.allowed) for f in DECLARATIONS}
UPPER: dict[str, float] = {f.name: f.upper for f in DECLARATIONS if f.upper is not None}
CHOICES = {
    "cost_profile": profile_names(),
    "backup": BACKUPS,
    "phantom": PHANTOM_MODELS,
    "risk": RISK_MEASURES,
    "root_rule": ROOT_RULES,
    "split": SPLITS,
    "actions": tuple(ACTION_SPACES),
    "dominated": DOMINATED,
    "intention": INTENTION_MODES,
}
