"""Each belief sample's Q per action at each decision of a trace, and why RA-QMDP chose.

    raqmdp run highway-ramp --planner ra-qmdp --seed 1000 --trace T.csv
    python -m runners.checks.sample_table T.csv [--decisions 0-10]
    python -m runners.checks.sample_table --summary [--before-m 300] T1.csv T2.csv ...

Reads T.decisions.csv (one row per decision x action x sample, written by `--trace`) and,
when it is there, T.csv (the merger's speed estimate and std at each decision), and prints
per decision: every sample's weight, the merger's speed in it (estimate + 0, +sqrt(2) sd,
-sqrt(2) sd for experiment 2's sigma0, sigma1, sigma2: W0 = 0.5, n = 1) and its Q per
action; then Q_hat (eq. 3), var_hat (eq. 4), alpha var_hat, the score (eq. 1), RA-QMDP's
choice and the mean-only choice (the argmax of sigma0's Q: what a planner of the mean
sample alone, MCTS-Noisy, would pick on this state, up to its larger query budget).

`--summary` counts, over the traces, the decisions where the two choices differ and splits
the score difference (RA's choice minus the mean-only one) into each sample's weighted Q
difference and the variance term: which sample moved the choice, and whether alpha did.
alpha is read back from the trace (score = Q_hat - alpha var_hat).
"""

from __future__ import annotations

import argparse
import math
import re
import sys
from pathlib import Path

import numpy as np
import pandas as pd

SPREAD = math.sqrt(2.0)  # sigma points at +-sqrt(n / (1 - W0)) sd, n = 1, W0 = 0.5


def trace_stem(trace: str) -> Path:
    """T of T.csv, T.decisions.csv or T.vehicles.csv (the files of one `--trace T.csv`)."""
    path = Path(trace)
    stem = path.with_suffix("") if path.suffix == ".csv" else path
    for part in (".decisions", ".vehicles"):
        if stem.name.endswith(part):
            stem = stem.with_name(stem.name.removesuffix(part))
    return stem


def load(trace: str) -> tuple[pd.DataFrame, pd.DataFrame | None]:
    stem = trace_stem(trace)
    decisions = pd.read_csv(f"{stem}.decisions.csv")
    main = Path(f"{stem}.csv")
    states = pd.read_csv(main) if main.exists() else None
    if states is not None and "decision_ms" in states:
        states = states[states["decision_ms"].notna()].reset_index(drop=True)
    return decisions, states


def speed_rank(label: str) -> tuple[float, float]:
    """Order of an action by how fast it lets the EV go: (upper bound, lower bound); a
    Yield (a virtual lead) counts as slower than every LaneKeep of the same bounds."""
    m = re.search(r"\[(-?[\d.]+),(-?[\d.]+)\]", label)
    lo, hi = (float(m.group(1)), float(m.group(2))) if m else (0.0, 0.0)
    return (hi - (0.5 if label.startswith("Yield") else 0.0), lo)


def decision_table(group: pd.DataFrame, state: pd.Series | None) -> dict:
    """One decision: per-sample Q [S, A], weights, speeds, Q_hat, var, alpha, choices."""
    actions = list(dict.fromkeys(group["action"]))
    samples = list(dict.fromkeys(group["sample"]))
    q = (
        group.pivot_table(index="sample", columns="action", values="q", sort=False, dropna=False)
        .reindex(index=samples, columns=actions)
        .to_numpy()
    )
    weights = group.drop_duplicates("sample").set_index("sample")["weight"].reindex(samples)
    per_action = group.drop_duplicates("action").set_index("action").reindex(actions)
    q_mean, q_var, score = (per_action[c].to_numpy() for c in ("q_mean", "q_var", "score"))
    ok = np.isfinite(q_var) & (q_var > 1e-9)
    alpha = float(np.median((q_mean[ok] - score[ok]) / q_var[ok])) if ok.any() else 0.0
    chosen = int(np.flatnonzero(per_action["chosen"].to_numpy())[0])
    mean_only = int(np.nanargmax(np.where(np.isfinite(q[0]), q[0], -np.inf)))
    speeds = [np.nan] * len(samples)
    ev_x = (
        float(state["ev_position_m"]) if state is not None and "ev_position_m" in state else np.nan
    )
    if state is not None and "mv_speed_estimate_mps" in state and len(samples) == 3:
        est, sd = state["mv_speed_estimate_mps"], state["mv_speed_std_mps"]
        speeds = [est, est + SPREAD * sd, est - SPREAD * sd]
    return dict(
        actions=actions,
        samples=samples,
        q=q,
        weights=weights.to_numpy(),
        speeds=speeds,
        q_mean=q_mean,
        q_var=q_var,
        score=score,
        alpha=alpha,
        chosen=chosen,
        mean_only=mean_only,
        time_s=float(group["time_s"].iloc[0]),
        ev_x=ev_x,
    )


def tables(trace: str) -> list[dict]:
    decisions, states = load(trace)
    out = []
    for k, (_, group) in enumerate(decisions.groupby("decision", sort=True)):
        state = states.iloc[k] if states is not None and k < len(states) else None
        out.append(decision_table(group, state))
    return out


def print_table(d: dict, index: int, file=None) -> None:
    file = file or sys.stdout
    width = max(len(a) for a in d["actions"]) + 1
    head = f"{'sample':<8}{'W':>6}{'MV m/s':>8} " + "".join(f"{a:>{width}}" for a in d["actions"])
    flag = "" if d["chosen"] == d["mean_only"] else "   <- differs"
    print(
        f"decision {index} at t = {d['time_s']:.2f} s (alpha {d['alpha']:g}): RA-QMDP "
        f"{d['actions'][d['chosen']]}, mean-only {d['actions'][d['mean_only']]}{flag}",
        file=file,
    )
    print(head, file=file)
    for name, w, v, row in zip(d["samples"], d["weights"], d["speeds"], d["q"]):
        print(f"{name:<8}{w:>6.3f}{v:>8.2f} " + "".join(f"{x:>{width}.2f}" for x in row), file=file)
    for label, row in (
        ("Q_hat", d["q_mean"]),
        ("var", d["q_var"]),
        ("a*var", d["alpha"] * d["q_var"]),
        ("score", d["score"]),
    ):
        print(f"{label:<22} " + "".join(f"{x:>{width}.2f}" for x in row), file=file)
    print(file=file)


def decompose(d: dict) -> dict:
    """Score(RA's choice) - score(mean-only choice), split into each sample's W_i dQ_i and
    -alpha d var (they add up to the score difference)."""
    c, m = d["chosen"], d["mean_only"]
    parts = {
        f"W*dQ[{s}]": float(w * (row[c] - row[m]))
        for s, w, row in zip(d["samples"], d["weights"], d["q"])
    }
    parts["-alpha*dvar"] = float(-d["alpha"] * (d["q_var"][c] - d["q_var"][m]))
    parts["slower"] = speed_rank(d["actions"][c]) < speed_rank(d["actions"][m])
    return parts


def summary(traces: list[str], before_m: float = math.inf, file=None) -> pd.DataFrame:
    """The decisions (with the EV before `before_m`) where RA-QMDP's choice differs from
    the mean sample's argmax, each split by `decompose`; printed per direction."""
    file = file or sys.stdout
    rows, n_all = [], 0
    for trace in traces:
        for k, d in enumerate(tables(trace)):
            if not d["ev_x"] < before_m:
                continue
            n_all += 1
            if d["chosen"] != d["mean_only"]:
                rows.append(
                    dict(
                        trace=Path(trace).name,
                        decision=k,
                        time_s=d["time_s"],
                        ra=d["actions"][d["chosen"]],
                        mean_only=d["actions"][d["mean_only"]],
                        **decompose(d),
                    )
                )
    df = pd.DataFrame(rows)
    where = "" if math.isinf(before_m) else f" with the EV before {before_m:g} m"
    print(
        f"{len(traces)} traces, {n_all} decisions{where}, {len(df)} where RA-QMDP's "
        "choice differs from the mean sample's argmax",
        file=file,
    )
    if df.empty:
        return df
    parts = [c for c in df.columns if c.startswith("W*dQ") or c == "-alpha*dvar"]
    df["moved_by"] = df[parts].idxmax(axis=1)  # the largest part in RA's favour
    for slower, sub in df.groupby("slower"):
        print(
            f"\nRA-QMDP chose a {'slower' if slower else 'faster'} action: {len(sub)} "
            "decisions; median [min, max] of each part of the score difference "
            "(RA's choice - the mean-only one), and how often it is the largest:",
            file=file,
        )
        for c in parts:
            print(
                f"  {c:<16} {sub[c].median():+8.3f} [{sub[c].min():+.3f}, "
                f"{sub[c].max():+.3f}]  largest in {(sub['moved_by'] == c).sum()}",
                file=file,
            )
    return df


def _range(text: str | None, n: int) -> range:
    if not text:
        return range(n)
    lo, _, hi = text.partition("-")
    return range(int(lo), min(n, int(hi or lo) + 1))


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("traces", nargs="+", help="T.csv (or T.decisions.csv) of raqmdp run --trace")
    ap.add_argument("--decisions", help="a range such as 0-10 (default: all)")
    ap.add_argument(
        "--summary",
        action="store_true",
        help="count and split the decisions where RA-QMDP and the mean differ",
    )
    ap.add_argument(
        "--before-m",
        type=float,
        default=math.inf,
        help="--summary: only decisions with the EV before this position [m] "
        "(highway-ramp's merge point is 300)",
    )
    args = ap.parse_args(argv)
    args.traces = [str(t) for t in dict.fromkeys(trace_stem(t) for t in args.traces)]
    if args.summary:
        summary(args.traces, args.before_m)
        return 0
    for trace in args.traces:
        ds = tables(trace)
        for k in _range(args.decisions, len(ds)):
            print_table(ds[k], k)
    return 0


if __name__ == "__main__":
    sys.exit(main())
