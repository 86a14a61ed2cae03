"""Every episode config field, declared once: name, rule, help, where it goes.

A field that sets a dataclass field (PlannerConfig, CostWeights, SensorParams,
EpisodeConfig, IntentionConfig) reads that field's rule (`raqmdp.rules`: kind, bounds,
allowed values, unit, help) and default from the dataclass; only the fields with no
dataclass behind them (scenario, planner, ego_start_offset_m, traffic_density,
cost_profile and the SUMO options) are declared here. The grid's validation
(`runners.sweeps.grid_file.normalize_value`), the `raqmdp run` flags (`--<name with
dashes>`, plus older aliases, their choices and help), the table's config columns (in
this order) and `runners.sweeps.episodes.build_config` all read this table;
`tests/runners/sweeps/test_fields.py` and `test_field_rules.py` walk it.

kind: "str", "planner", "outputs" (a comma-separated subset of `SUMO_OUTPUTS`), "args"
(SUMO options, split like a shell), or a rule's "int", "float", "choice". Units are in the
names (SI). `NOT_IN_KEY` fields say where results go, not what they are: the episode key
ignores them.
"""

from __future__ import annotations

from dataclasses import MISSING, dataclass
from typing import Any

from raqmdp.cosim.episode_config import EpisodeConfig
from raqmdp.cosim.merger_intention import IntentionConfig
from raqmdp.cosim.scenario import DENSITY_RULE
from raqmdp.params import CostWeights, PlannerConfig
from raqmdp.perception.sensor_params import LENGTH_MAX_M, SensorParams
from raqmdp.planning.profiles import DEFAULT_PROFILE, WEIGHT_KEYS, profile_names
from raqmdp.planning.registry import BUILT_IN
from raqmdp.rules import Rule, default_of, rule_of

from .plugins import WHAT as PLUGIN
from .sumo_args import ALLOWED as SUMO_ARGS_ALLOWED

COST_KEYS = tuple(f"cost_{k}" for k in WEIGHT_KEYS)  # cost_<CostWeights field>
# SUMO's own outputs an episode can write (new ones go last: the canonical order of a
# value, and so the episode keys of the older ones, stay as they were)
SUMO_OUTPUTS = ("fcd", "ssm", "tripinfo", "emission", "lanechange")
NOT_IN_KEY = ("sumo_output_dir",)
SCENARIOS = "the scenario's"  # the default of a field a scenario gives
PROFILES = "the cost profile's"  # the default of a field a cost profile gives


@dataclass(frozen=True)
class Field:
    name: str
    kind: str
    allowed: str
    help: str  # what it is, its unit and its default
    target: str  # where the value goes (documentation; build_config does it)
    aliases: tuple[str, ...] = ()  # older flag spellings that still work
    rule: Rule | None = None  # the bounds or values of an "int", "float" or "choice" field

    @property
    def flag(self) -> str:
        return "--" + self.name.replace("_", "-")

    @property
    def choices(self) -> tuple[str, ...]:
        return self.rule.choices if self.rule is not None else ()


def _shown(default: Any) -> str:
    return (
        SCENARIOS
        if default is MISSING
        else f"{default:g}"
        if isinstance(default, float)
        else str(default)
    )


def _help(rule: Rule, default: str, text: str = "") -> str:
    unit = f" [{rule.unit}]" if rule.unit else ""
    return f"{text or rule.help}{unit} (default: {default})"


def ruled_field(name: str, rule: Rule, target: str, default: str, **kw: Any) -> Field:
    """A field with a rule of its own (no dataclass behind it)."""
    return Field(name, rule.kind, rule.allowed, _help(rule, default), target, rule=rule, **kw)


def from_dataclass(
    owner: type,
    attr: str,
    name: str = "",
    aliases: tuple[str, ...] = (),
    default: str = "",
    text: str = "",
) -> Field:
    """A field that sets `owner.attr`: its rule and default are the dataclass field's
    (`default` names another source: the scenario's, the profile's)."""
    rule = rule_of(owner, attr)
    shown = default or _shown(default_of(owner, attr))
    return Field(
        name or attr,
        rule.kind,
        rule.allowed,
        _help(rule, shown, text),
        f"{owner.__name__}.{attr}",
        aliases,
        rule,
    )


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
        "the behavior planner (docs/planner_plugins.md) "
        f"(default: {default_of(EpisodeConfig, 'planner')})",
        "raqmdp.planning.registry.planner_spec",
    ),
    from_dataclass(PlannerConfig, "alpha"),
    from_dataclass(PlannerConfig, "epsilon"),
    from_dataclass(SensorParams, "range_m", "sensor_range_m", ("--sensor-range",), SCENARIOS),
    from_dataclass(PlannerConfig, "queries"),
    from_dataclass(PlannerConfig, "depth"),
    from_dataclass(EpisodeConfig, "seed"),
    from_dataclass(
        SensorParams, "detection_width_m", aliases=("--detection-width",), default=SCENARIOS
    ),
    from_dataclass(
        SensorParams, "speed_bias_std_mps", "speed_noise_mps", ("--speed-noise",), SCENARIOS
    ),
    ruled_field(
        "ego_start_offset_m",
        Rule(
            "float",
            -LENGTH_MAX_M,
            LENGTH_MAX_M,
            unit="m",
            help="shift of the EV's start along its lane",
        ),
        "the route file's departPos (raqmdp.cosim.variants)",
        "0",
    ),
    ruled_field(
        "traffic_density",
        DENSITY_RULE,
        "Scenario.traffic.density_per_km (with_overrides)",
        SCENARIOS,
    ),
    ruled_field(
        "cost_profile",
        Rule(
            "choice",
            choices=profile_names(),
            help="named cost weights and UCT constant (raqmdp/data/cost_profiles.toml)",
        ),
        "raqmdp.planning.profiles.cost_profile",
        DEFAULT_PROFILE,
    ),
    *(
        from_dataclass(
            CostWeights,
            key,
            f"cost_{key}",
            default=PROFILES,
            text=f"override the profile's {key} weight (docs/cost.md)",
        )
        for key in WEIGHT_KEYS
    ),
    from_dataclass(PlannerConfig, "uct_c", default=PROFILES),
    from_dataclass(PlannerConfig, "backup"),
    from_dataclass(EpisodeConfig, "phantom"),
    from_dataclass(PlannerConfig, "risk"),
    from_dataclass(PlannerConfig, "risk_beta"),
    from_dataclass(PlannerConfig, "risk_kappa"),
    from_dataclass(PlannerConfig, "root_rule"),
    from_dataclass(PlannerConfig, "split"),
    from_dataclass(PlannerConfig, "rounds"),
    from_dataclass(PlannerConfig, "terminal_steps"),
    from_dataclass(PlannerConfig, "dominated"),
    from_dataclass(EpisodeConfig, "actions", default=SCENARIOS),
    from_dataclass(IntentionConfig, "mode", "intention"),
    from_dataclass(
        IntentionConfig, "yield_share", default="the scenario's [intention] yield_share"
    ),
    from_dataclass(IntentionConfig, "prior", "intention_prior"),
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
