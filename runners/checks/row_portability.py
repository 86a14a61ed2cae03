"""Does an episode's row depend on the CPU features the process uses? A check.

    python -m runners.checks.row_portability [--scenario hazard-cut-out] [--seed 24]
        [--alpha 0.01] [--planner ra-qmdp]

Runs one episode (`raqmdp run`'s row, in a fresh process each) with the host's defaults,
then under each variant of VARIANTS: the numba kernels compiled for another CPU
(NUMBA_CPU_NAME, an empty kernel cache each), numpy's SIMD dispatch turned off
(NPY_DISABLE_CPU_FEATURES), OpenBLAS held to an older core (OPENBLAS_CORETYPE) and glibc's
libm held to its SSE2 code (GLIBC_TUNABLES). Prints each variant's metrics and whether
they equal the host's; exit status 1 if any differs. It was written for the 19 exp4 rows
that differ between results/ at a363b39 and at d5f6c76 (the default episode is one of
them); on the machine of 2026-12-24 every variant gives the host's row (docs/results_notes.md).
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile

from .row_check import METRICS

VARIANTS = (
    ("numba for x86-64-v2 (no AVX, no FMA)", {"NUMBA_CPU_NAME": "x86-64-v2"}),
    ("numba for x86-64-v3 (AVX2, FMA)", {"NUMBA_CPU_NAME": "x86-64-v3"}),
    ("numba for skylake-avx512", {"NUMBA_CPU_NAME": "skylake-avx512"}),
    ("numpy without SIMD dispatch", {"NPY_DISABLE_CPU_FEATURES": "X86_V3 X86_V4 AVX512_ICL"}),
    ("OpenBLAS as on Sandybridge", {"OPENBLAS_CORETYPE": "Sandybridge"}),
    (
        "glibc without AVX2, FMA, AVX-512",
        {"GLIBC_TUNABLES": "glibc.cpu.hwcaps=-AVX2,-FMA,-AVX512F,-AVX512DQ,-AVX512VL,-AVX512BW"},
    ),
)
ROW = (
    "import json, sys; from runners.sweeps.episodes import run_episode; "
    "row = run_episode(json.loads(sys.argv[1])); "
    "print(json.dumps({k: row.get(k) for k in json.loads(sys.argv[2])}, default=str))"
)


def row_in(config: dict, env_extra: dict) -> dict:
    """The episode's metrics in a fresh process with env_extra (and its own kernel cache
    when the kernels' CPU changes)."""
    import json

    with tempfile.TemporaryDirectory(prefix="raqmdp-portability-") as cache:
        env = dict(os.environ, PYTHONPATH=os.getcwd(), **env_extra)
        if "NUMBA_CPU_NAME" in env_extra:
            env["NUMBA_CACHE_DIR"] = cache
        done = subprocess.run(
            [sys.executable, "-c", ROW, json.dumps(config), json.dumps(list(METRICS))],
            env=env,
            capture_output=True,
            text=True,
            check=True,
        )
    return json.loads(done.stdout.strip().splitlines()[-1])


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="python -m runners.checks.row_portability")
    parser.add_argument("--scenario", default="hazard-cut-out")
    parser.add_argument("--planner", default="ra-qmdp")
    parser.add_argument("--alpha", type=float, default=0.01)
    parser.add_argument("--seed", type=int, default=24)
    args = parser.parse_args(argv)
    config = dict(scenario=args.scenario, planner=args.planner, seed=args.seed)
    if args.planner != "sumo":
        config["alpha"] = args.alpha
    host = row_in(config, {})
    print(f"host: {host}")
    differ = 0
    for label, env in VARIANTS:
        got = row_in(config, env)
        same = got == host
        differ += not same
        print(f"{label}: {'same' if same else got}")
    print(f"{len(VARIANTS) - differ}/{len(VARIANTS)} variants give the host's row")
    return 1 if differ else 0


if __name__ == "__main__":
    sys.exit(main())
