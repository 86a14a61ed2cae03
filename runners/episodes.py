"""One episode from a flat config dict to one episode-table row (DESIGN section 6).

Config keys are the table's column names (`runners.grid.FIELDS`): scenario, planner,
alpha, epsilon, sensor_range_m, queries, depth, seed, detection_width_m, speed_noise_mps,
ego_start_offset_m, and the planner's open choices: cost_profile (a named profile of
raqmdp/data/cost_profiles.toml), cost_<weight> (one weight of it overridden), uct_c
(default: the profile's), backup, phantom. A key left out takes the planner's, profile's
or scenario's default, and the row says which value was used.
A column that does not apply to the scenario or planner is empty, never made up.
"""

from __future__ import annotations

import math
from dataclasses import replace
from typing import Any

import numpy as np

from raqmdp import __version__
from raqmdp.baselines import PLANNERS
from raqmdp.params import PlannerConfig

from raqmdp.profiles import DEFAULT_PROFILE, cost_profile

from .grid import CONFIG_COLUMNS, COST_KEYS

COLUMNS = (
    "scenario", "planner", "alpha", "epsilon", "sensor_range_m", "queries", "depth", "seed",
    "status", "crashed", "v_mean_mps", "s_star_v_mean_m", "max_abs_jerk_mps3", "min_gap_m",
    "min_time_headway_s", "gap_at_merge_m", "headway_at_merge_s", "ev_speed_at_merge_mps",
    "mv_speed_at_merge_mps", "decisions", "decision_ms_median", "decision_ms_max",
    "raqmdp_version", "git_sha", "sumo_version",
    # beyond DESIGN 6
    "max_abs_jerk_20hz_mps3", "speed_std_mps", "first_detection_gap_m", "speed_at_detection_mps",
    "final_gap_m", "sim_time_s", "end_reason", "detection_width_m", "speed_noise_mps",
    "ego_start_offset_m", "error", "cost_profile", *COST_KEYS, "uct_c", "backup", "phantom",
)
TIMING_COLUMNS = ("decision_ms_median", "decision_ms_max")
CONFIG_KEYS = CONFIG_COLUMNS  # the grid's fields: one list of config keys


def _number(config: dict, key: str, *, integer: bool = False) -> Any:
    value = config.get(key)
    if value is None or value == "":
        return None
    if integer:
        if isinstance(value, bool) or not isinstance(value, (int, np.integer)) \
                and not (isinstance(value, float) and value.is_integer()):
            raise ValueError(f"{key} = {value!r}: must be an integer")
        return int(value)
    if isinstance(value, bool) or not isinstance(value, (int, float, np.number)):
        raise ValueError(f"{key} = {value!r}: must be a number")
    return float(value)


def build_config(config: dict):
    """Validate a config dict and build the EpisodeConfig (ValueError names the key)."""
    from raqmdp.cosim.episode import EpisodeConfig
    from raqmdp.cosim.scenario import load_scenario, with_overrides

    unknown = set(config) - set(CONFIG_KEYS)
    if unknown:
        raise ValueError(f"unknown config key(s) {sorted(unknown)}: allowed are "
                         f"{', '.join(CONFIG_KEYS)}")
    planner = config.get("planner", "ra-qmdp")
    if planner not in PLANNERS:
        raise ValueError(f"planner = {planner!r}: must be one of {', '.join(PLANNERS)}")
    scenario = load_scenario(config.get("scenario", "stationary-object"))
    sensor: dict[str, float] = {}
    rng = _number(config, "sensor_range_m")
    if rng is not None:
        if not (rng > 0) or math.isnan(rng):
            raise ValueError(f"sensor_range_m = {rng!r}: must be a number > 0")
        sensor["range_m"] = rng
    width = _number(config, "detection_width_m")
    if width is not None:
        sensor["detection_width_m"] = width
    noise = _number(config, "speed_noise_mps")
    if noise is not None:
        sensor["speed_bias_std_mps"] = noise
    if sensor:
        scenario = with_overrides(scenario, sensor=sensor)
    offset = _number(config, "ego_start_offset_m")
    if offset:
        from raqmdp.cosim.variants import with_ego_start_offset
        scenario = with_ego_start_offset(scenario, offset)
    fields = {}
    for key, integer in (("alpha", False), ("epsilon", False), ("queries", True),
                         ("depth", True)):
        value = _number(config, key, integer=integer)
        if value is not None:
            fields[key] = value
    profile_name = config.get("cost_profile") or DEFAULT_PROFILE
    profile = cost_profile(profile_name)  # ValueError names the allowed profiles
    weights = {}
    for key in COST_KEYS:
        value = _number(config, key)
        if value is not None:
            weights[key.removeprefix("cost_")] = value
    cost = replace(profile.weights, **weights)  # CostWeights validates
    uct_c = _number(config, "uct_c")
    fields["uct_c"] = profile.uct_c if uct_c is None else uct_c
    for key in ("backup",):
        if config.get(key) not in (None, ""):
            fields[key] = config[key]
    planner_config = replace(PlannerConfig(), **fields)  # PlannerConfig validates
    seed = _number(config, "seed", integer=True)
    seed = 0 if seed is None else seed
    if seed < 0:
        raise ValueError(f"seed = {seed}: must be an integer >= 0")
    phantom = config.get("phantom") or "at-range"
    return EpisodeConfig(scenario, planner, planner_config, seed, cost=cost, phantom=phantom,
                         cost_profile=profile_name)


def config_columns(episode) -> dict:
    """The config part of the row, with the values actually used."""
    scenario = episode.scenario
    tree = episode.planner != "idm"
    sensor = scenario.sensor
    stationary = scenario.kind == "stationary-object"
    pc = episode.planner_config
    return {
        "scenario": scenario.name,
        "planner": episode.planner,
        "alpha": pc.alpha if episode.planner == "ra-qmdp" else None,  # baselines: risk-neutral
        "epsilon": pc.epsilon if tree else None,
        "sensor_range_m": sensor["range_m"] if math.isfinite(sensor["range_m"]) else None,
        "queries": pc.queries if tree else None,
        "depth": pc.depth if tree else None,
        "seed": episode.seed,
        "detection_width_m": sensor["detection_width_m"] if stationary else None,
        "speed_noise_mps": sensor["speed_bias_std_mps"] if not stationary else None,
        "cost_profile": episode.cost_profile if tree else None,
        **{key: (getattr(episode.cost, key.removeprefix("cost_")) if tree else None)
           for key in COST_KEYS},
        "uct_c": pc.uct_c if tree else None,
        "backup": pc.backup if tree else None,
        "phantom": episode.phantom if tree and stationary else None,
    }


def row_from_result(episode, result, git_sha: str = "") -> dict:
    row = dict.fromkeys(COLUMNS)
    row.update(config_columns(episode))
    m = result.metrics
    row.update({k: m.get(k) for k in COLUMNS if k in m})
    ms = np.asarray(result.decisions_ms, dtype=float)
    row.update({
        "status": result.status,
        "decisions": int(ms.size),
        "decision_ms_median": round(float(np.median(ms)), 3) if ms.size else None,
        "decision_ms_max": round(float(ms.max()), 3) if ms.size else None,
        "raqmdp_version": __version__,
        "git_sha": git_sha,
        "sumo_version": result.sumo_version,
        "end_reason": result.end_reason,
    })
    for key, value in row.items():  # config columns exact (repr round-trips), metrics rounded
        if isinstance(value, float):
            exact = key in CONFIG_KEYS
            row[key] = (value if exact else round(value, 6)) if math.isfinite(value) else None
    return row


def run_episode(config: dict, *, keep_trace: bool = False, git_sha: str = "",
                backend=None):
    """Run one episode; returns the row (and the trace when keep_trace).

    git_sha is left empty by default: the sweep driver fills provenance in once.
    backend: a `raqmdp.cosim.session.SumoBackend` (default libsumo); not a config key:
    the episode and its row are the same through every backend.
    """
    from raqmdp.cosim.episode import run_episode as run

    episode = build_config(config)
    if keep_trace:
        episode = replace(episode, keep_trace=True)
    if backend is not None:
        episode = replace(episode, backend=backend)
    result = run(episode)
    row = row_from_result(episode, result, git_sha)
    row["ego_start_offset_m"] = _number(config, "ego_start_offset_m")
    return (row, result.trace) if keep_trace else row
