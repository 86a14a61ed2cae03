"""Sweep throughput: episodes per minute of a grid with 1 and 2 (or more) workers.

    python -m runners.bench_sweep runners/grids/example.toml --workers 1 2 --limit 8

Each worker count runs the same first `--limit` episodes into a fresh temporary table.
`--episode-fn runners.bench_sweep:noop_episode` measures the cost of the isolation itself
(one fresh Python process per episode). A benchmark, not a test.
"""

from __future__ import annotations

import argparse
import csv
import statistics
import sys
import tempfile
import time
from pathlib import Path

from runners.grid import load_grid
from runners.sweep import DEFAULT_EPISODE_FN, run_configs
from runners.table import provenance


def noop_episode(config: dict) -> dict:
    """An episode that does nothing: what is left is the per-episode process overhead."""
    return {**config, "status": "ok"}


def bench(grid_path: str, workers: list[int], limit: int | None, episode_fn: str,
          timeout_s: float | None) -> list[dict]:
    """One measurement per worker count: episodes, failed, wall_s, per_min, median_wall_s."""
    grid = load_grid(grid_path)
    configs = grid.configs()[:limit] if limit else grid.configs()
    results = []
    with tempfile.TemporaryDirectory() as tmp:
        for n in workers:
            out = Path(tmp) / f"bench_{n}.csv"
            start = time.monotonic()
            summary = run_configs(configs, out, workers=n, episode_fn=episode_fn,
                                  progress=False, source=grid.path,
                                  timeout_s=timeout_s or grid.timeout_s)
            wall_s = time.monotonic() - start
            with open(out, newline="") as f:
                episode_s = [float(r["wall_s"]) for r in csv.DictReader(f) if r["wall_s"]]
            results.append({"workers": n, "episodes": summary.ran, "failed": summary.failed,
                            "wall_s": wall_s, "per_min": summary.ran / wall_s * 60.0,
                            "median_wall_s": statistics.median(episode_s) if episode_s
                            else float("nan")})
    return results


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m runners.bench_sweep",
                                     description=__doc__.splitlines()[0])
    parser.add_argument("grid")
    parser.add_argument("--workers", type=int, nargs="+", default=[1, 2])
    parser.add_argument("--limit", type=int, default=None,
                        help="run only the first N episodes of the grid")
    parser.add_argument("--episode-fn", default=DEFAULT_EPISODE_FN)
    parser.add_argument("--timeout", type=float, default=None)
    args = parser.parse_args(argv)
    info = provenance()
    print(f"grid {args.grid}, episode function {args.episode_fn}, "
          f"raqmdp {info['raqmdp_version']} ({info['git_sha'][:10]})")
    results = bench(args.grid, args.workers, args.limit, args.episode_fn, args.timeout)
    base = results[0]["per_min"]
    print(f"{'workers':>7} {'episodes':>8} {'failed':>6} {'wall s':>8} {'episodes/min':>12} "
          f"{'median episode s':>16} {'speedup':>7}")
    for r in results:
        print(f"{r['workers']:>7} {r['episodes']:>8} {r['failed']:>6} {r['wall_s']:>8.1f} "
              f"{r['per_min']:>12.1f} {r['median_wall_s']:>16.2f} "
              f"{r['per_min'] / base:>7.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
