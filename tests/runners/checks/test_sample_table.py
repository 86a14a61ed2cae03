"""runners/checks/sample_table.py on a hand-made trace: the per-sample table and the split
of RA-QMDP's departure from the mean sample's choice."""

import numpy as np
import pandas as pd
import pytest

from runners.checks.sample_table import decompose, main, summary, tables

ACTIONS = ["LaneKeep[-2,-1]", "LaneKeep[1,2]"]
Q = np.array(
    [
        [-10.0, -11.0],  # sigma0, W 0.5: the mean sample brakes
        [-8.0, -8.0],  # sigma1, W 0.25
        [-12.0, -2.0],
    ]
)  # sigma2, W 0.25: the slow sample passes
W = np.array([0.5, 0.25, 0.25])
ALPHA = 0.01


def write_trace(tmp_path):
    q_mean = W @ Q  # -10.0, -8.0
    q_var = W @ (Q - q_mean) ** 2  # 2.0, 13.5
    score = q_mean - ALPHA * q_var
    rows = []
    for a, label in enumerate(ACTIONS):
        for i in range(3):
            rows.append(
                dict(
                    time_s=0.05,
                    decision=0,
                    action=label,
                    q_mean=q_mean[a],
                    q_var=q_var[a],
                    score=score[a],
                    chosen=a == 1,
                    sample=f"sigma{i}",
                    weight=W[i],
                    q=Q[i, a],
                    visits=10,
                )
            )
    pd.DataFrame(rows).to_csv(tmp_path / "T.decisions.csv", index=False)
    pd.DataFrame(
        [
            dict(
                time_s=0.1,
                ev_position_m=200.0,
                decision_ms=3.0,
                mv_speed_estimate_mps=20.0,
                mv_speed_std_mps=2.0,
            )
        ]
    ).to_csv(tmp_path / "T.csv", index=False)
    return str(tmp_path / "T.csv")


def test_the_table_and_the_split_add_up(tmp_path):
    d = tables(write_trace(tmp_path))[0]
    assert d["alpha"] == pytest.approx(ALPHA)
    assert (d["chosen"], d["mean_only"]) == (1, 0)
    np.testing.assert_allclose(d["speeds"], [20.0, 20.0 + 2**0.5 * 2, 20.0 - 2**0.5 * 2])
    parts = decompose(d)
    # W dQ: 0.5 (-1) = -0.5, 0.25 (0) = 0, 0.25 (+10) = +2.5; -alpha dvar = -0.01 (11.5)
    assert parts["W*dQ[sigma0]"] == pytest.approx(-0.5)
    assert parts["W*dQ[sigma1]"] == pytest.approx(0.0)
    assert parts["W*dQ[sigma2]"] == pytest.approx(2.5)
    assert parts["-alpha*dvar"] == pytest.approx(-0.115)
    total = sum(v for k, v in parts.items() if k != "slower")
    assert total == pytest.approx(d["score"][1] - d["score"][0])
    assert parts["slower"] is False


def test_summary_and_the_command_line(tmp_path, capsys):
    trace = write_trace(tmp_path)
    df = summary([trace], before_m=300.0)
    assert len(df) == 1 and df["moved_by"].iloc[0] == "W*dQ[sigma2]"
    assert summary([trace], before_m=150.0).empty  # the EV is at 200 m
    assert main([str(tmp_path / "T.decisions.csv")]) == 0
    out = capsys.readouterr().out
    assert "<- differs" in out and "sigma2" in out
