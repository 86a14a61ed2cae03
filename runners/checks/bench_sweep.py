"""Sweep throughput: episodes per minute of a grid with 1 and 2 (or more) workers.

    python -m runners.checks.bench_sweep runners/grids/example.toml --workers 1 2 --limit 8
    python -m runners.checks.bench_sweep GRID --workers 2 --compare REV [--rounds 2]

Each worker count runs the same first `--limit` episodes into a fresh temporary table.
`--episode-fn runners.checks.bench_sweep:noop_episode` measures the cost of the isolation itself
(worker processes, the table). `--episodes-per-process 1` gives a fresh process per
episode. `--compare REV` checks git revision REV out in a temporary worktree and
alternates this script between REV's code and the working tree, `--rounds` times each
(the machine is shared: runs at different times do not compare), each side with its own
numba cache warmed first. A benchmark, not a test.
"""

from __future__ import annotations

import argparse
import csv
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from ..sweeps.grid_file import load_grid
from ..sweeps.sweep import DEFAULT_EPISODE_FN, run_configs
from ..sweeps.table import provenance


def noop_episode(config: dict) -> dict:
    """An episode that does nothing: what is left is the per-episode process overhead."""
    return {**config, "status": "ok"}


REPO = Path(__file__).resolve().parents[2]  # runners/checks/ -> the checkout


def bench(
    grid_path: str,
    workers: list[int],
    limit: int | None,
    episode_fn: str,
    timeout_s: float | None,
    episodes_per_process: int | None = None,
) -> list[dict]:
    """One measurement per worker count: episodes, failed, wall_s, per_min, median_wall_s."""
    grid = load_grid(grid_path)
    configs = grid.configs()[:limit] if limit else grid.configs()
    results = []
    with tempfile.TemporaryDirectory() as tmp:
        for n in workers:
            out = Path(tmp) / f"bench_{n}.csv"
            start = time.monotonic()
            extra = {"episodes_per_process": episodes_per_process} if episodes_per_process else {}
            summary = run_configs(
                configs,
                out,
                workers=n,
                episode_fn=episode_fn,
                progress=False,
                source=grid.path,
                timeout_s=timeout_s or grid.timeout_s,
                **extra,
            )
            wall_s = time.monotonic() - start
            with open(out, newline="") as f:
                episode_s = [float(r["wall_s"]) for r in csv.DictReader(f) if r["wall_s"]]
            results.append(
                {
                    "workers": n,
                    "episodes": summary.ran,
                    "failed": summary.failed,
                    "wall_s": wall_s,
                    "per_min": summary.ran / wall_s * 60.0,
                    "median_wall_s": statistics.median(episode_s) if episode_s else float("nan"),
                }
            )
    return results


def _run_side(tree: Path, cache: Path, args: list[str]) -> float:
    """Episodes per minute of the last table line of this script run from `tree`."""
    env = dict(os.environ, NUMBA_CACHE_DIR=str(cache), PYTHONPATH=str(tree))
    done = subprocess.run(
        [sys.executable, "-m", "runners.checks.bench_sweep", *args],
        cwd=tree,
        env=env,
        capture_output=True,
        text=True,
    )
    if done.returncode != 0:
        raise RuntimeError(f"bench in {tree} failed: {done.stderr.strip()[-600:]}")
    return float(done.stdout.strip().splitlines()[-1].split()[4])


def compare(rev: str, grid: str, workers: int, limit: int | None, rounds: int) -> dict:
    """Episodes per minute of REV and of the working tree, alternated `rounds` times."""
    sha = subprocess.run(
        ["git", "-C", str(REPO), "rev-parse", "--verify", f"{rev}^{{commit}}"],
        capture_output=True,
        text=True,
        check=True,
    ).stdout.strip()
    grid = str(Path(grid).resolve())
    args = [grid, "--workers", str(workers)] + (["--limit", str(limit)] if limit else [])
    with tempfile.TemporaryDirectory(prefix="raqmdp-bench-sweep-") as tmp:
        old_tree = Path(tmp) / "old"
        subprocess.run(
            ["git", "-C", str(REPO), "worktree", "add", "--detach", str(old_tree), sha],
            capture_output=True,
            check=True,
        )
        try:
            sides = {
                "old": (old_tree, Path(tmp) / "cache-old"),
                "new": (REPO, Path(tmp) / "cache-new"),
            }
            for tree, cache in sides.values():  # compile / load the kernels, untimed
                _run_side(tree, cache, [grid, "--workers", "1", "--limit", "2"])
            rates: dict[str, list[float]] = {side: [] for side in sides}
            for _ in range(rounds):
                for side, (tree, cache) in sides.items():
                    rates[side].append(_run_side(tree, cache, args))
                    print(f"  {side}: {rates[side][-1]:.1f} episodes/min", flush=True)
        finally:
            subprocess.run(
                ["git", "-C", str(REPO), "worktree", "remove", "--force", str(old_tree)],
                capture_output=True,
            )
    return {
        "rev": sha,
        "rates": rates,
        "old": statistics.median(rates["old"]),
        "new": statistics.median(rates["new"]),
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m runners.checks.bench_sweep", description=__doc__.splitlines()[0]
    )
    parser.add_argument("grid")
    parser.add_argument("--workers", type=int, nargs="+", default=[1, 2])
    parser.add_argument(
        "--limit", type=int, default=None, help="run only the first N episodes of the grid"
    )
    parser.add_argument("--episode-fn", default=DEFAULT_EPISODE_FN)
    parser.add_argument("--timeout", type=float, default=None)
    parser.add_argument("--episodes-per-process", type=int, default=None, metavar="N")
    parser.add_argument(
        "--compare",
        metavar="REV",
        default=None,
        help="alternate with git revision REV (first --workers value)",
    )
    parser.add_argument("--rounds", type=int, default=2)
    args = parser.parse_args(argv)
    info = provenance()
    if args.compare:
        print(
            f"grid {args.grid}, {args.workers[0]} workers, limit {args.limit}: "
            f"{args.compare} vs working tree ({info['git_sha'][:10]}), "
            f"{args.rounds} rounds alternated"
        )
        result = compare(args.compare, args.grid, args.workers[0], args.limit, args.rounds)
        print(
            f"episodes/min, median of rounds: {args.compare} ({result['rev'][:10]}) "
            f"{result['old']:.1f}, working tree {result['new']:.1f}, "
            f"ratio {result['new'] / result['old']:.2f}"
        )
        return 0
    print(
        f"grid {args.grid}, episode function {args.episode_fn}, "
        f"raqmdp {info['raqmdp_version']} ({info['git_sha'][:10]})"
    )
    results = bench(
        args.grid,
        args.workers,
        args.limit,
        args.episode_fn,
        args.timeout,
        args.episodes_per_process,
    )
    base = results[0]["per_min"]
    print(
        f"{'workers':>7} {'episodes':>8} {'failed':>6} {'wall s':>8} {'episodes/min':>12} "
        f"{'median episode s':>16} {'speedup':>7}"
    )
    for r in results:
        print(
            f"{r['workers']:>7} {r['episodes']:>8} {r['failed']:>6} {r['wall_s']:>8.1f} "
            f"{r['per_min']:>12.1f} {r['median_wall_s']:>16.2f} "
            f"{r['per_min'] / base:>7.2f}"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
