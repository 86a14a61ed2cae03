"""Each claim of the paper's section 4, checked against our tables (experiment 1's
claims 1-8 and the trade-off's 9-10, experiment 2's), as results/README.md's lines;
`runners.paper.results_readme` writes the README around them.

Verdicts are computed from the CSV tables by the rules written next to each claim; the
explanations are fixed text that says what the testbed does differently. Nothing here is
tuned to make a claim pass.
"""

from __future__ import annotations

import math
from pathlib import Path

import pandas as pd

from raqmdp.tree.models import safe_distance

from .exp1 import TABLE_RANGE_M

V_DESIRED = 29.17


def read_if_exists(path: Path) -> pd.DataFrame | None:
    return pd.read_csv(path) if path.exists() else None


def _verdict(ok: bool | None) -> str:
    return {True: "**reproduced**", False: "**not reproduced**", None: "not run"}[ok]


def _share_verdict(hits: int, total: int) -> str:
    """All ranges: reproduced; at least half: partly; else not."""
    if total and hits == total:
        return "**reproduced**"
    if total and 2 * hits >= total:
        return f"**partly** ({hits} of {total})"
    return "**not reproduced**"


def _f(x, digits=2) -> str:
    return (
        "-" if x is None or (isinstance(x, float) and not math.isfinite(x)) else f"{x:.{digits}f}"
    )


def exp1_claims(out: Path) -> list[str]:
    rng = read_if_exists(out / "exp1_range_summary.csv")
    t1 = read_if_exists(out / "exp1_table1.csv")
    if rng is None or t1 is None:
        return ["Experiment 1 was not run (`raqmdp reproduce --only exp1`)."]
    return [line for _, _, line in exp1_verdicts(rng, t1) if line]


def _t1(t1: pd.DataFrame, alpha: float, epsilon: float, column: str) -> float:
    """Table 1's value for RA-QMDP(alpha, epsilon), NaN if that row was not run."""
    hit = t1[(t1["alpha"] == alpha) & (t1["epsilon"] == epsilon)]
    return float(hit[column].iloc[0]) if len(hit) else math.nan


def exp1_verdicts(
    rng: pd.DataFrame, t1: pd.DataFrame, range_m: float = TABLE_RANGE_M
) -> list[tuple[str, str, str]]:
    """(claim, verdict, README line) for each claim of section 4.1.

    rng: one row per (planner, sensor_range_m) with v_mean_mps, max_abs_jerk_mps3 and
    crash_share (exp1_range_summary.csv); t1: one row per RA-QMDP (alpha, epsilon) at
    R = range_m with v_mean_mps, s_star_v_mean_m, max_abs_jerk_mps3 (exp1_table1.csv).
    The sensitivity study calls this on every configuration: one set of rules.
    """
    return _range_verdicts(rng) + _table1_verdicts(t1, range_m)


def _range_verdicts(rng: pd.DataFrame) -> list[tuple[str, str, str]]:
    """Claims 1-5 of section 4.1: the planners across the sensor ranges."""
    out = []
    piv_v = rng.pivot(index="sensor_range_m", columns="planner", values="v_mean_mps")
    piv_j = rng.pivot(index="sensor_range_m", columns="planner", values="max_abs_jerk_mps3")
    piv_c = rng.pivot(index="sensor_range_m", columns="planner", values="crash_share")

    p0_v = piv_v["mcts-p0"]
    ok = bool((abs(p0_v - V_DESIRED) < 0.3).all())
    out.append(
        (
            "p0_v_desired",
            _verdict(ok),
            f"1. *MCTS-P0 drives at v_desired.* {_verdict(ok)}: P0's mean speed over the "
            f"approach is {_f(p0_v.min())}-{_f(p0_v.max())} m/s across R "
            f"(v_desired = {V_DESIRED}).",
        )
    )
    worst = piv_j.idxmax(axis=1) == "mcts-p0"
    v = _share_verdict(int(worst.sum()), len(worst))
    out.append(
        (
            "p0_worst_jerk",
            v,
            f"2. *MCTS-P0 has the worst jerk.* {v}: P0 has the "
            f"largest mean max |jerk| at {int(worst.sum())} of {len(worst)} sensor ranges "
            f"(P0 {_f(piv_j['mcts-p0'].mean())}, P1 {_f(piv_j['mcts-p1'].mean())}, "
            f"RA-QMDP {_f(piv_j['ra-qmdp'].mean())} m/s^3 averaged over R).",
        )
    )
    short = piv_c.loc[piv_c.index < 53, "mcts-p0"]
    long_ = piv_c.loc[piv_c.index > 53, "mcts-p0"]
    ok = bool(len(short) and (short > 0.5).all() and (long_ <= 0.5).all())
    out.append(
        (
            "p0_crash_below_53",
            _verdict(ok),
            f"3. *MCTS-P0 crashes for R < 53 m* (rule: crash share > 0.5 below 53 m, <= 0.5 "
            f"above it; 53 m itself is the boundary). {_verdict(ok)}: P0's crash share is "
            + ", ".join(f"{_f(v, 1)} at {r:g} m" for r, v in piv_c["mcts-p0"].items())
            + ". The footnote's 53 m is the stopping distance from v_desired at b_max "
            "(29.17^2 / 16 = 53.2 m); here the threshold is blurred by where the "
            "detection curve first fires (exp1_detection_width.md) and by the motion "
            "planner's jerk-limited onset of braking.",
        )
    )
    lower = int((piv_v["mcts-p1"] < piv_v["ra-qmdp"] - 0.5).sum())
    least = int((piv_j.idxmin(axis=1) == "mcts-p1").sum())
    v_lower, v_least = _share_verdict(lower, len(piv_v)), _share_verdict(least, len(piv_j))
    out.append(("p1_lower", v_lower, ""))
    out.append(
        (
            "p1_least_jerk",
            v_least,
            f"4. *MCTS-P1 settles much lower (rule: > 0.5 m/s below RA-QMDP), with the least "
            f"jerk.* lower: {v_lower}; least jerk: {v_least}: P1's "
            f"mean speed {_f(piv_v['mcts-p1'].min())}-{_f(piv_v['mcts-p1'].max())} m/s vs "
            f"RA-QMDP {_f(piv_v['ra-qmdp'].min())}-{_f(piv_v['ra-qmdp'].max())} m/s; P1 is "
            f"lower by more than 0.5 m/s at {lower} of {len(piv_v)} ranges and has the least "
            f"jerk at {least}; RA-QMDP's speed is within 0.5 m/s of P1's at "
            f"{int(((piv_v['ra-qmdp'] - piv_v['mcts-p1']).abs() <= 0.5).sum())} ranges.",
        )
    )
    between = (piv_v["ra-qmdp"] <= piv_v["mcts-p0"] + 1e-9) & (
        piv_v["ra-qmdp"] >= piv_v["mcts-p1"] - 1e-9
    )
    v = _share_verdict(int(between.sum()), len(between))
    out.append(
        (
            "ra_between",
            v,
            f"5. *RA-QMDP lies between (Fig. 1).* {v}: its "
            f"speed lies between P1's and P0's at {int(between.sum())} of {len(between)} "
            "ranges (exp1_fig1_velocity_jerk.png).",
        )
    )
    return out


def _table1_verdicts(t1: pd.DataFrame, range_m: float) -> list[tuple[str, str, str]]:
    """Claims 6-8 of section 4.1: RA-QMDP's alpha and epsilon at R = range_m (Table 1)."""
    out = []
    s0 = _t1(t1, 0.0, 1.0, "s_star_v_mean_m")
    s1 = _t1(t1, 0.01, 1.0, "s_star_v_mean_m")
    ok = None if math.isnan(s0) or math.isnan(s1) else bool(s0 > range_m and s1 < range_m)
    out.append(
        (
            "alpha_crosses_r",
            _verdict(ok),
            f"6. *alpha = 0 is risky (s*(v_mean) > R), alpha = 0.01 keeps s* below R = "
            f"{range_m:g} m.* {_verdict(ok)}: s*(v_mean, 0) = {_f(s0)} m at alpha 0 "
            f"(v_mean {_f(_t1(t1, 0.0, 1.0, 'v_mean_mps'))}), {_f(s1)} m at alpha 0.01 "
            f"(v_mean {_f(_t1(t1, 0.01, 1.0, 'v_mean_mps'))}), "
            f"{_f(_t1(t1, 0.1, 1.0, 's_star_v_mean_m'))} m at alpha 0.1.",
        )
    )
    v0, v1 = _t1(t1, 0.0, 1.0, "v_mean_mps"), _t1(t1, 0.01, 1.0, "v_mean_mps")
    slower = None if math.isnan(v0) or math.isnan(v1) else bool(v1 < v0)
    out.append(
        (
            "alpha_slower",
            _verdict(slower),
            f"7. *alpha = 0.01 drives slower than alpha = 0.* {_verdict(slower)}: "
            f"{_f(v1)} vs {_f(v0)} m/s (paper 19.17 vs 23.17).",
        )
    )
    eps = [e for e in (0.0, 0.2, 0.5, 1.0) if not math.isnan(_t1(t1, 0.01, e, "max_abs_jerk_mps3"))]
    j_eps = {e: _t1(t1, 0.01, e, "max_abs_jerk_mps3") for e in eps}
    v_eps = {e: _t1(t1, 0.01, e, "v_mean_mps") for e in eps}
    ok = bool(j_eps[0.0] > j_eps[1.0]) if 0.0 in j_eps and 1.0 in j_eps else None
    seen = "seen" if v_eps and min(v_eps, key=v_eps.get) == 0.5 else "not seen"
    out.append(
        (
            "epsilon_unstable",
            _verdict(ok),
            f"8. *epsilon near 0 is unstable (larger jerk).* {_verdict(ok)}: mean max |jerk| "
            + ", ".join(f"{_f(j)} at epsilon {e:g}" for e, j in j_eps.items())
            + "; mean speed "
            + ", ".join(f"{_f(v)} at {e:g}" for e, v in v_eps.items())
            + f". The paper's lowest speed at epsilon 0.5 (13.67 m/s) is {seen} here.",
        )
    )
    return out


def exp2_claims(out: Path, info: dict) -> list[str]:
    t2 = read_if_exists(out / "exp2_table2.csv")
    mc = read_if_exists(out / "exp2_mc_summary.csv")
    paired = read_if_exists(out / "exp2_paired.csv")
    if t2 is None or mc is None or paired is None:
        return ["Experiment 2 was not run (`raqmdp reproduce --only exp2`)."]
    seed = info.get("exp2", {}).get("paper_seed")
    t2 = t2.set_index("metric")
    g, n, r = ("ours MCTS-Genie", "ours MCTS-Noisy", "ours RA-QMDP(0.01, 1)")
    hw = {k: float(t2.loc["headway_at_merge_s", k]) for k in (g, n, r)}
    lines = []
    lines.append(
        f"1. *In the realization with low first measurements (seed {seed}), MCTS-Noisy "
        f"merges with a smaller headway than MCTS-Genie.* {_verdict(hw[n] < hw[g])}: "
        f"{_f(hw[n])} s vs {_f(hw[g])} s (paper 0.54 vs 1.27)."
    )
    lines.append(
        f"2. *...and RA-QMDP with a larger one than MCTS-Noisy.* "
        f"{_verdict(hw[r] > hw[n])}: "
        f"{_f(hw[r])} s (paper 1.41)."
    )
    jerk = {k: float(t2.loc["max_abs_jerk_mps3", k]) for k in (g, n, r)}
    lines.append(
        f"3. *MCTS-Noisy brakes hardest (jerk -6.8 m/s^3).* "
        f"{_verdict(jerk[n] >= max(jerk.values()) - 1e-9)}: max |jerk| Genie "
        f"{_f(jerk[g])}, Noisy {_f(jerk[n])}, RA-QMDP {_f(jerk[r])} m/s^3."
    )
    mvs = [float(t2.loc["mv_speed_at_merge_mps", k]) for k in (g, n, r)]
    lines.append(
        f"4. *The MV's speed at the merge point does not depend on the EV's planner.* "
        f"{_verdict(max(mvs) - min(mvs) < 0.05)}: {', '.join(_f(v) for v in mvs)} m/s "
        "(paper 25.46 for all)."
    )
    mc = mc.set_index("planner")
    p = paired.set_index(["comparison", "metric"])
    key = ("RA-QMDP - MCTS-Noisy", "headway_at_merge_s")
    d = p.loc[key]
    crashes = {k: int(mc.loc[k, "crashes"]) for k in mc.index}
    fewer = crashes["ra-qmdp"] < crashes["mcts-noisy"]
    no_more = crashes["ra-qmdp"] <= crashes["mcts-noisy"]
    if no_more and d["lo"] > 0:
        verdict = (
            "**reproduced**"
            if fewer
            else "**reproduced for the headway** (no more crashes, but equal crash counts "
            "cannot show fewer)"
        )
    elif no_more and d["hi"] >= 0:
        verdict = "**partly: not worse, not shown better**"
    else:
        verdict = "**not reproduced**"
    lines.append(
        f"5. *Central claim, over {int(mc.loc['ra-qmdp', 'episodes'])} seed-matched noise "
        f"seeds: RA-QMDP merges more safely than MCTS-Noisy (fewer crashes, no smaller "
        f"headway).* {verdict}: crashes Genie {crashes.get('mcts-genie')}, Noisy "
        f"{crashes.get('mcts-noisy')}, RA-QMDP {crashes.get('ra-qmdp')}; headway at merge "
        f"(mean [95% CI]) Genie {_f(mc.loc['mcts-genie', 'headway_at_merge_s'])}, Noisy "
        f"{_f(mc.loc['mcts-noisy', 'headway_at_merge_s'])}, RA-QMDP "
        f"{_f(mc.loc['ra-qmdp', 'headway_at_merge_s'])} s; paired RA-QMDP - Noisy "
        f"{_f(d['mean_diff'])} s [{_f(d['lo'])}, {_f(d['hi'])}] over {int(d['pairs'])} pairs; "
        f"headway below 1 s: Genie {int(mc.loc['mcts-genie', 'headway_below_1s'])}, Noisy "
        f"{int(mc.loc['mcts-noisy', 'headway_below_1s'])}, RA-QMDP "
        f"{int(mc.loc['ra-qmdp', 'headway_below_1s'])} episodes."
    )
    return lines


def tradeoff_lines(out: Path) -> list[str]:
    """The calibrated P1 behaviour and the trade-off order over the main range sweep."""
    rng = read_if_exists(out / "exp1_range_summary.csv")
    if rng is None:
        return []
    piv_v = rng.pivot(index="sensor_range_m", columns="planner", values="v_mean_mps")
    piv_c = rng.pivot(index="sensor_range_m", columns="planner", values="crashes")
    p1 = piv_v["mcts-p1"].sort_index()
    drops = [
        (r, p1.iloc[i] - p1.iloc[i + 1])
        for i, r in enumerate(p1.index[1:])
        if p1.iloc[i] - p1.iloc[i + 1] > 0.5
    ]
    unsafe = [r for r, v in p1.items() if safe_distance(v, 0.0) > r]
    crashes = int(piv_c["mcts-p1"].sum() + piv_c["ra-qmdp"].sum())
    ok = not drops and not unsafe and int(piv_c["mcts-p1"].sum()) == 0
    lines = [
        f"9. *(calibrated) MCTS-P1 is conservative and stops comfortably: no crash, "
        f"s*(v_P1) <= R, speed non-decreasing in R within 0.5 m/s.* {_verdict(ok)}: "
        f"P1 {', '.join(f'{v:.1f}' for v in p1)} m/s at "
        f"{', '.join(f'{r:g}' for r in p1.index)} m; drops beyond 0.5 m/s: "
        + (", ".join(f"{d:.2f} at {r:g} m" for r, d in drops) or "none")
        + f"; ranges with s*(v_P1) > R: {', '.join(f'{r:g}' for r in unsafe) or 'none'}."
    ]
    safe = piv_c.index[piv_c["mcts-p0"] == 0]
    v0, v_ra, v1 = piv_v["mcts-p0"], piv_v["ra-qmdp"], piv_v["mcts-p1"]
    order = [r for r in safe if v0[r] > v_ra[r] + 0.5 and v_ra[r] > v1[r] + 0.5]
    missed = [r for r in safe if r not in order]
    lines.append(
        f"10. *(issue 10's trade-off) v(P0) > v(RA-QMDP(0.01, 1)) > v(P1), each by more "
        f"than 0.5 m/s, at every R where P0 does not crash; P1 and RA-QMDP never "
        f"crash.* {_share_verdict(len(order), len(safe))} ({crashes} crashes of P1 "
        f"and RA-QMDP): the order holds at {len(order)} of {len(safe)} such ranges"
        + (f"; not at {', '.join(f'{r:g}' for r in missed)} m" if missed else "")
        + "."
    )
    return lines
