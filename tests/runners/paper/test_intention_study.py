"""The intention study's grid and tables (runners/paper/intention_study.py)."""

import numpy as np
import pandas as pd

from runners.paper import intention_study


def test_the_grid_is_the_studys_design():
    configs = intention_study.configs(2)
    assert len(configs) == 3 * 2 * 3 * 2
    assert {c["planner"] for c in configs} == {"ra-qmdp", "mcts-genie", "mcts-noisy"}
    assert {c["intention"] for c in configs} == {"none", "estimate"}
    assert intention_study.shares() == (0.0, 0.3, 0.7)
    assert all(c["scenario"] == "highway-ramp-yield" for c in configs)


def test_tables_come_from_the_rows(tmp_path):
    rng = np.random.default_rng(0)
    rows = []
    for planner, intention in intention_study.NAMES:
        for share in intention_study.shares():
            for seed in range(6):
                yields = seed < 6 * share
                rows.append(
                    {
                        "planner": planner,
                        "intention": intention,
                        "yield_share": share,
                        "seed": seed,
                        "status": "ok",
                        "crashed": seed == 0 and share == 0,
                        "v_mean_mps": 20.0 + share,
                        "headway_at_merge_s": 1.0 + share,
                        "gap_at_merge_m": 20.0,
                        "min_time_headway_s": 0.8,
                        "mv_yields": yields,
                        "mv_merged_behind": yields,
                        "p_yield_1s": rng.random(),
                        "p_yield_2s": rng.random(),
                        "p_yield_3s": rng.random(),
                        "episode_key": f"{planner}{intention}{share}{seed}",
                    }
                )
    df = pd.DataFrame(rows)
    df["variant"] = [intention_study.NAMES[(p, i)] for p, i in zip(df.planner, df.intention)]
    table = intention_study.write(df, tmp_path)
    row = table[(table.planner == "RA-QMDP, intention estimate") & (table.yield_share == 0.3)]
    assert row["v_mean_mps"].iloc[0] == 20.3 and row["mv_yielded"].iloc[0] == 2
    assert table.loc[table.yield_share == 0.0, "crashes"].sum() == 6
    text = (tmp_path / "intention.md").read_text()
    assert "## Findings" in text and "Expected calibration error" in text
    assert (tmp_path / "intention.png").exists()
