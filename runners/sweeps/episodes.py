"""One episode from a flat config dict to one episode-table row (docs/sweeps.md).

Config keys are the table's column names (`runners.sweeps.grid_file.FIELDS`): scenario, planner,
alpha, epsilon, sensor_range_m, queries, depth, seed, detection_width_m, speed_noise_mps,
ego_start_offset_m, traffic_density, and the planner's open choices: \
cost_profile (a named profile of
raqmdp/data/cost_profiles.toml), cost_<weight> (one weight of it overridden), uct_c
(default: the profile's), backup, phantom. A key left out takes the planner's, profile's
or scenario's default, and the row says which value was used.
A column that does not apply to the scenario or planner is empty, never made up.
"""

from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path

import numpy as np

from raqmdp import __version__
from raqmdp.params import PlannerConfig
from raqmdp.planning.intention import INTENTION_COLUMNS
from raqmdp.planning.profiles import DEFAULT_PROFILE, cost_profile
from raqmdp.planning.registry import planner_spec

from .fields import BY_NAME, DECLARATIONS
from .grid_file import CONFIG_COLUMNS, episode_key, validate_config
from .table_columns import METRIC_COLUMNS


def _config(first: str, last: str) -> tuple[str, ...]:
    """The declared fields from `first` to `last`, in declaration order (fields.py)."""
    names = list(CONFIG_COLUMNS)
    return tuple(names[names.index(first) : names.index(last) + 1])


# The table's columns: the config fields (declared in runners/sweeps/fields.py, taken in
# runs of their declaration order) where they have always been, between the metrics, so
# that rows written before are read as they were.
COLUMNS = (
    *_config("scenario", "seed"),
    "status",
    *METRIC_COLUMNS,  # the metrics every table has (runners.sweeps.table_columns)
    "raqmdp_version",
    "git_sha",
    "sumo_version",
    # beyond the base columns (runners.sweeps.table.BASE_COLUMNS)
    "max_abs_jerk_20hz_mps3",
    "speed_std_mps",
    "first_detection_gap_m",
    "speed_at_detection_mps",
    "final_gap_m",
    "sim_time_s",
    "end_reason",
    *_config("detection_width_m", "ego_start_offset_m"),
    "error",
    *_config("cost_profile", "actions"),
    *_config("sumo_outputs", "sumo_args"),
    "sumo_seed",
    "min_ttc_s",
    "sumo_output_files",
    # lanes (issue 12; docs/metrics.md)
    *_config("traffic_density", "traffic_density"),
    "v_mean_stretch_mps",
    "min_ttc_lane_s",
    "lane_changes",
    "unsafe_lane_changes",
    "aborted_lane_changes",
    "time_lane0_s",
    "time_lane1_s",
    "time_lane2_s",
    "max_follower_brake_mps2",
    *_config("intention", "intention_prior"),
    *INTENTION_COLUMNS,
)
if sorted(set(CONFIG_COLUMNS) - set(COLUMNS)) or len(set(COLUMNS)) != len(COLUMNS):
    raise AssertionError("every declared field is one column of COLUMNS (runners/sweeps/fields.py)")
TIMING_COLUMNS = ("decision_ms_median", "decision_ms_max")


DEFAULTS = {"scenario": "stationary-object", "planner": "ra-qmdp", "seed": 0}


def checked_config(config: dict) -> dict:
    """The config with every value checked by its field's declaration and the required
    fields' defaults filled in (ValueError naming the key)."""
    from .grid_file import GridError

    unknown = set(config) - set(CONFIG_COLUMNS)
    if unknown:
        raise ValueError(
            f"unknown config key(s) {sorted(unknown)}: allowed are {', '.join(CONFIG_COLUMNS)}"
        )
    try:
        return validate_config({**DEFAULTS, **config}, "config")
    except GridError as exc:
        raise ValueError(str(exc)) from None


def build_config(config: dict, given: dict | None = None):
    """Validate a config dict and build the EpisodeConfig (ValueError names the key).

    Every value is checked by the one declaration of its field (`runners.sweeps.fields`,
    `runners.sweeps.grid_file.validate_config`); each goes where its declaration's target says:
    PlannerConfig.<x>, SensorParams.<x> (a scenario override), CostWeights.<x> (over the
    profile's), or the episode's own fields.
    """
    from raqmdp.cosim.episode import EpisodeConfig
    from raqmdp.cosim.merger_intention import IntentionConfig
    from raqmdp.cosim.scenario import load_scenario, with_overrides

    given = checked_config(config) if given is None else given
    groups: dict[str, dict] = {
        "PlannerConfig": {},
        "SensorParams": {},
        "CostWeights": {},
        "IntentionConfig": {},
    }
    for name, value in given.items():
        owner, _, attr = BY_NAME[name].target.partition(".")
        if owner in groups:
            groups[owner][attr] = value
    scenario = load_scenario(given["scenario"])
    if groups["SensorParams"]:
        scenario = with_overrides(scenario, sensor=groups["SensorParams"])
    if "traffic_density" in given:
        scenario = with_overrides(scenario, traffic_density=given["traffic_density"])
    if given.get("ego_start_offset_m"):
        from raqmdp.cosim.variants import with_ego_start_offset

        scenario = with_ego_start_offset(scenario, given["ego_start_offset_m"])
    profile_name = given.get("cost_profile", DEFAULT_PROFILE)
    profile = cost_profile(profile_name)
    cost = replace(profile.weights, **groups["CostWeights"])  # CostWeights validates
    planner_fields = {"uct_c": profile.uct_c, **groups["PlannerConfig"]}
    planner_config = replace(PlannerConfig(), **planner_fields)  # PlannerConfig validates
    return EpisodeConfig(
        scenario,
        given["planner"],
        planner_config,
        given["seed"],
        cost=cost,
        phantom=given.get("phantom", "at-range"),
        cost_profile=profile_name,
        actions=given.get("actions", ""),
        intention=IntentionConfig(**groups["IntentionConfig"]),
    )


def sumo_output_dir(table: str | Path | None) -> Path:
    """Where an episode's SUMO outputs go by default: TABLE.sumo/ beside the table."""
    if table is None:
        return Path(".")
    p = Path(table)
    return p.with_name((p.name[:-4] if p.name.endswith(".csv") else p.name) + ".sumo")


# Where a setting acts (else its column is empty, never made up): the tree planners'
# search settings, the risk-averse planners' decision rule (the baselines are neutral).
TREE_FIELDS = (
    *_config("epsilon", "epsilon"),
    *_config("queries", "depth"),
    *_config("cost_profile", "backup"),
    *_config("root_rule", "terminal_steps"),
    "actions",
)
RISK_AVERSE_FIELDS = ("risk", "dominated")


def config_columns(episode) -> dict:
    """The config part of the row, with the values actually used: each field read where
    its declaration's target says (`runners.sweeps.fields`), empty where it does not act."""
    scenario = episode.scenario
    spec = planner_spec(episode.planner)
    tree = spec.make is not None
    sensor = scenario.sensor
    pc = episode.planner_config
    ra = spec.risk_averse
    owners = {"PlannerConfig": pc, "CostWeights": episode.cost, "EpisodeConfig": episode}
    row = {}
    for f in DECLARATIONS:
        owner, _, attr = f.target.partition(".")
        if owner in owners and f.rule is not None:
            row[f.name] = getattr(owners[owner], attr)
    kind_columns = scenario.kind_rules.config_columns(sensor, episode.phantom, tree)
    row.update(
        scenario=scenario.name,
        planner=episode.planner,
        sensor_range_m=sensor["range_m"] if math.isfinite(sensor["range_m"]) else None,
        traffic_density=scenario.traffic.density_per_km if scenario.traffic else None,
        cost_profile=episode.cost_profile,
        actions=episode.actions or getattr(scenario, "actions", "") or "lane-keep",
        **kind_columns,
        **intention_config_columns(episode, tree),
    )
    acts = {
        **dict.fromkeys(TREE_FIELDS, tree),
        **dict.fromkeys(RISK_AVERSE_FIELDS, ra),
        "alpha": ra and pc.risk == "mean-variance",
        "risk_beta": ra and pc.risk == "cvar",
        "risk_kappa": ra and pc.risk == "lcb",
        "rounds": tree
        and pc.root_rule != "halving"
        and (pc.root_rule, pc.split) != ("epsilon-greedy", "even"),
    }
    return {k: v if acts.get(k, True) else None for k, v in row.items()}


def intention_config_columns(episode, tree: bool) -> dict:
    """intention, yield_share and intention_prior where they apply: a scenario with a
    merging vehicle (the estimate runs and is recorded), yield_share one with [intention]."""
    from raqmdp.cosim.merger_intention import read_intention

    scenario = episode.scenario
    if scenario.object_with_role("merging-vehicle") is None or scenario.merge is None:
        return {"intention": None, "yield_share": None, "intention_prior": None}
    spec = read_intention(scenario)
    share = episode.intention.yield_share
    return {
        "intention": episode.intention.mode if tree else None,
        "yield_share": None if spec is None else (spec.yield_share if share is None else share),
        "intention_prior": episode.intention.prior,
    }


def row_from_result(episode, result, git_sha: str = "") -> dict:
    row = dict.fromkeys(COLUMNS)
    row.update(config_columns(episode))
    m = result.metrics
    row.update({k: m.get(k) for k in COLUMNS if k in m})
    ms = np.asarray(result.decisions_ms, dtype=float)
    row.update(
        {
            "status": result.status,
            "decisions": int(ms.size),
            "decision_ms_median": round(float(np.median(ms)), 3) if ms.size else None,
            "decision_ms_max": round(float(ms.max()), 3) if ms.size else None,
            "raqmdp_version": __version__,
            "git_sha": git_sha,
            "sumo_version": result.sumo_version,
            "end_reason": result.end_reason,
        }
    )
    for key, value in row.items():  # config columns exact (repr round-trips), metrics rounded
        if isinstance(value, float):
            exact = key in CONFIG_COLUMNS
            row[key] = (value if exact else round(value, 6)) if math.isfinite(value) else None
    return row


def prepare_episode(config: dict, *, keep_trace: bool = False, backend=None):
    """(the checked config, its EpisodeConfig, the SUMO output paths) of a config dict:
    what `run_episode` runs, and what a Gymnasium environment can run (`raqmdp.envs`:
    `ScenarioEnv(episode=...)`). ValueError names a bad key."""
    import shlex

    from . import sumo_outputs

    given = checked_config(config)
    episode = build_config(config, given)
    if keep_trace:
        episode = replace(episode, keep_trace=True)
    paths: dict = {}
    extra = shlex.split(given.get("sumo_args", ""))
    patterned = any(sumo_outputs.EPISODE_FIELD in word for word in extra)
    if given.get("sumo_outputs") or patterned:
        from .scenarios import identify

        key = episode_key(config, identify(given["scenario"]).hash)
        directory = Path(given.get("sumo_output_dir", ".")).resolve()  # SUMO: cwd-free
        directory.mkdir(parents=True, exist_ok=True)
        paths = sumo_outputs.output_paths(directory, key, given.get("sumo_outputs", ""))
        extra, named = sumo_outputs.expand_pattern(extra, directory / key)
        paths.update(named)
    args = sumo_outputs.sumo_options(paths, episode.scenario.ego_id) + extra
    if args:
        episode = replace(episode, sumo_args=tuple(args))
    if backend is not None:
        episode = replace(episode, backend=backend)
    return given, episode, paths


def row_of(
    config: dict, given: dict, episode, result, paths: dict | None = None, git_sha: str = ""
) -> dict:
    """The table row of an episode run from `prepare_episode(config)`'s parts."""
    from . import sumo_outputs

    paths = paths or {}
    row = row_from_result(episode, result, git_sha)
    row["sumo_seed"] = result.sumo_seed
    if "ssm" in paths:
        row["min_ttc_s"] = sumo_outputs.min_ttc_s(paths["ssm"], episode.scenario.ego_id)
    row["sumo_output_files"] = " ".join(str(p) for p in paths.values()) or None
    for name in ("sumo_outputs", "sumo_output_dir", "sumo_args"):
        row[name] = given.get(name)
    offset = config.get("ego_start_offset_m")
    row["ego_start_offset_m"] = None if offset in (None, "") else float(offset)
    return row


def run_episode(config: dict, *, keep_trace: bool = False, git_sha: str = "", backend=None):
    """Run one episode; returns the row (and the trace when keep_trace).

    git_sha is left empty by default: the sweep driver fills provenance in once.
    backend: a `raqmdp.cosim.sumo_command.SumoBackend` (default libsumo); not a config key:
    the episode and its row are the same through every backend.
    """
    from raqmdp.cosim.episode import run_episode as run

    given, episode, paths = prepare_episode(config, keep_trace=keep_trace, backend=backend)
    result = run(episode)
    row = row_of(config, given, episode, result, paths, git_sha)
    return (row, result.trace) if keep_trace else row
