"""Compare the planner's decision time with another git revision, on this machine, now.

    python -m runners.checks.bench_compare REV [--rounds 3] [--decisions 30]

The machine is shared and its speed changes over minutes, so two `raqmdp bench` runs made
at different times do not compare. This script checks REV out in a temporary worktree and
alternates `raqmdp bench --json --quick` between REV and the working tree, `rounds` times
each, each side with its own numba cache. It prints the median of each side's medians and
the ratio, per belief row both sides report (exp1, exp2, the lane beliefs, ...). A
benchmark, not a test.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]  # runners/checks/ -> the checkout


class CompareError(RuntimeError):
    """REV cannot be checked out or benchmarked; the message says why."""


def _git(*args: str, cwd: Path = REPO) -> str:
    done = subprocess.run(["git", "-C", str(cwd), *args], capture_output=True, text=True)
    if done.returncode != 0:
        raise CompareError(f"git {' '.join(args)}: {done.stderr.strip()}")
    return done.stdout.strip()


def bench_once(tree: Path, cache: Path, decisions: int) -> dict:
    """One `bench --json --quick` run of the code in `tree` (its own packages first)."""
    env = dict(os.environ, NUMBA_CACHE_DIR=str(cache), NUMBA_NUM_THREADS="1", PYTHONPATH=str(tree))
    done = subprocess.run(
        [
            sys.executable,
            "-m",
            "runners.cli",
            "bench",
            "--json",
            "--quick",
            "--decisions",
            str(decisions),
        ],
        cwd=tree,
        env=env,
        capture_output=True,
        text=True,
    )
    if done.returncode != 0:
        raise CompareError(f"bench in {tree} failed: {done.stderr.strip()[-400:]}")
    return json.loads(done.stdout.strip().splitlines()[-1])


def belief_medians(report: dict) -> dict[str, float]:
    """{belief row: its median decision time [ms]} of one bench report."""
    return {k: v["p50_ms"] for k, v in report.items() if isinstance(v, dict) and "p50_ms" in v}


def compare(rev: str, rounds: int, decisions: int) -> dict:
    sha = _git("rev-parse", "--verify", f"{rev}^{{commit}}")
    with tempfile.TemporaryDirectory(prefix="raqmdp-compare-") as tmp:
        tmp_path = Path(tmp)
        old_tree = tmp_path / "old"
        _git("worktree", "add", "--detach", str(old_tree), sha)
        try:
            sides = {
                "old": (old_tree, tmp_path / "cache-old"),
                "new": (REPO, tmp_path / "cache-new"),
            }
            p50: dict[str, dict[str, list[float]]] = {side: {} for side in sides}
            for _ in range(rounds):
                for side, (tree, cache) in sides.items():
                    for b, p in belief_medians(bench_once(tree, cache, decisions)).items():
                        p50[side].setdefault(b, []).append(p)
        finally:
            _git("worktree", "remove", "--force", str(old_tree))
    out: dict = {"rev": rev, "sha": sha, "rounds": rounds, "decisions": decisions}
    out["beliefs"] = beliefs = [b for b in p50["new"] if b in p50["old"]]
    for b in beliefs:
        old, new = statistics.median(p50["old"][b]), statistics.median(p50["new"][b])
        out[b] = {
            "old_p50_ms": old,
            "new_p50_ms": new,
            "ratio": new / old,
            "old_runs": p50["old"][b],
            "new_runs": p50["new"][b],
        }
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m runners.checks.bench_compare", description=__doc__.split("\n\n")[0]
    )
    parser.add_argument("rev", help="git revision to compare the working tree with")
    parser.add_argument("--rounds", type=int, default=3, help="bench runs per side (3)")
    parser.add_argument("--decisions", type=int, default=30, help="timed decisions (30)")
    parser.add_argument("--json", action="store_true", help="one JSON object")
    args = parser.parse_args(argv)
    if args.rounds < 1 or args.decisions < 1:
        print("bench_compare: --rounds and --decisions must be integers >= 1", file=sys.stderr)
        return 2
    try:
        result = compare(args.rev, args.rounds, args.decisions)
    except CompareError as exc:
        print(f"bench_compare: {exc}", file=sys.stderr)
        return 2
    if args.json:
        print(json.dumps(result))
        return 0
    print(
        f"decision time, working tree vs {args.rev} ({result['sha'][:10]}), "
        f"{args.rounds} alternating bench runs per side, median of their medians:"
    )
    for b in result["beliefs"]:
        r = result[b]
        print(f"  {b}: {r['old_p50_ms']:.2f} ms -> {r['new_p50_ms']:.2f} ms (x{r['ratio']:.3f})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
