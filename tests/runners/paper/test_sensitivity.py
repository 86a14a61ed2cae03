"""The sensitivity study of experiment 1: its grid validates, its analysis applies the
README's rules and the trade-off criteria to each configuration."""

import pandas as pd
import pytest

from runners.paper import sensitivity
from runners.sweeps.grid_file import episode_key, validate_config


def test_every_config_of_the_study_validates_and_has_its_own_key():
    configs = sensitivity.configs(sensitivity.SEEDS)
    keys = {episode_key(validate_config(c, "sensitivity")) for c in configs}
    assert len(keys) == len(configs)
    # configurations x (6 planners with a phantom x 4 R x 5 seeds) + P0 once per profile
    # and backup (it has no phantom).
    assert len(sensitivity.CONFIGURATIONS) >= 8
    per = len(sensitivity.RANGES_M) * sensitivity.SEEDS
    p0_once = len(sensitivity.PROFILES) * len(sensitivity.BACKUPS)
    assert len(configs) == len(sensitivity.CONFIGURATIONS) * 6 * per + p0_once * per


def _rows(conf, planner, alpha, epsilon, speeds, crashes=()):
    out = []
    for r, v in zip(sensitivity.RANGES_M, speeds):
        out.append(
            {
                "scenario": "stationary-object",
                "planner": planner,
                "alpha": alpha,
                "epsilon": epsilon,
                "sensor_range_m": r,
                "seed": 0,
                "status": "ok",
                "crashed": r in crashes,
                "v_mean_mps": v,
                "max_abs_jerk_mps3": 5.0,
                "max_abs_jerk_20hz_mps3": 6.0,
                "min_gap_m": 4.0,
                "s_star_v_mean_m": 0.0,
                "first_detection_gap_m": r,
                "cost_profile": conf["cost_profile"],
                "backup": conf["backup"],
                "phantom": None if planner == "mcts-p0" else conf["phantom"],
            }
        )
    return out


def _table(speeds_by_label, p0_crashes=(40.0,)):
    conf = sensitivity.CONFIGURATIONS[0]
    rows = []
    for name, planner, alpha, epsilon in sensitivity.VARIANTS:
        rows += _rows(
            conf,
            planner,
            alpha,
            epsilon,
            speeds_by_label[name],
            p0_crashes if planner == "mcts-p0" else (),
        )
    df = pd.DataFrame(rows)
    return sensitivity.analyse(df)[0].iloc[0]


BASE = {
    "P0": [29.17] * 4,
    "P1": [9.0, 12.0, 14.0, 20.0],
    "RA(0,1)": [18.0, 22.0, 24.0, 29.0],
    "RA(0.01,1)": [15.0, 19.0, 23.0, 27.0],
    "RA(0.1,1)": [5.0, 8.0, 14.0, 27.0],
    "RA(0.01,0)": [15.0, 19.0, 23.0, 27.0],
    "RA(0.01,0.5)": [15.0, 19.0, 23.0, 27.0],
}


def test_the_tradeoff_is_shown_when_every_criterion_holds():
    row = _table(BASE)
    assert row["a_alpha_crosses_r"]  # s*(19) = 52 m <= 60 < s*(22) = 63 m
    assert (row["b_order_hits"], row["b_order_ranges"]) == (3, 3)  # P0 crashes at 40 m
    assert row["c_p1_ra_crashes"] == 0 and row["d_p1_monotone"] and row["all_shown"]
    assert row["alpha_crosses_r"] == "reproduced"
    assert row["v60 RA(0.01,1)"] == pytest.approx(19.0)


def test_each_criterion_can_fail():
    row = _table({**BASE, "RA(0,1)": [18.0, 19.5, 24.0, 29.0]})  # s*(19.5) < 60
    assert not row["a_alpha_crosses_r"] and not row["all_shown"]
    row = _table({**BASE, "P1": [9.0, 18.8, 14.0, 20.0]})  # within 0.5 of RA at 60; dips
    assert row["b_order_hits"] == 2 and not row["d_p1_monotone"]
    row = _table({**BASE, "P1": [9.0, 12.0, 14.0, 29.17], "RA(0.01,1)": [15, 19, 23, 29.17]})
    assert row["b_order_hits"] == 2 and row["b_order_hits_where_needed"] == 2
    assert row["b_order_ranges_where_needed"] == 2 and row["all_shown_where_needed"]


def test_risk_study_configs_validate_and_label_back():
    from runners.paper import risk_study

    configs = risk_study.configs(2, [0, 1])
    assert len({episode_key(validate_config(c, "risk")) for c in configs}) == len(configs)
    rows = pd.DataFrame(configs)
    labels = {risk_study.label_of(r) for _, r in rows.iterrows()}
    assert labels == {name for name, _ in risk_study.VARIANTS}
