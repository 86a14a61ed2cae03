"""The compilation policy (raqmdp/tree/jit.py): no import-time side effect, nothing deleted
outside the project's own cache folder, and a key that follows the kernels' sources only."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

from repo_paths import REPO as ROOT

import raqmdp.tree.jit as jit

PROBE = """
import json, os, numba
before = numba.config.CACHE_DIR
import raqmdp, raqmdp.tree.mcts, raqmdp.tree.rollout, raqmdp.planning.planner
import raqmdp.perception.occlusion
import raqmdp.tree.jit as jit
out = {"config_unchanged": numba.config.CACHE_DIR == before, "state": list(jit._state)}
if os.environ.get("RESOLVE"):
    out["dir"] = str(jit.cache_dir())
print(json.dumps(out))
"""


def _probe(env_extra: dict) -> dict:
    env = {**os.environ, "PYTHONPATH": str(ROOT), **env_extra}
    env.pop("NUMBA_CACHE_DIR", None) if "NUMBA_CACHE_DIR" not in env_extra else None
    done = subprocess.run(
        [sys.executable, "-c", PROBE],
        env=env,
        capture_output=True,
        text=True,
        timeout=120,
        check=True,
    )
    return json.loads(done.stdout.strip().splitlines()[-1])


def test_importing_the_package_hashes_sets_and_deletes_nothing():
    stale = jit.PACKAGE / "__pycache__" / "numba-0000000000000000"
    stale.mkdir(parents=True, exist_ok=True)
    try:
        before = sorted(p.name for p in (jit.PACKAGE / "__pycache__").glob("numba-*"))
        out = _probe({})
        after = sorted(p.name for p in (jit.PACKAGE / "__pycache__").glob("numba-*"))
        assert out == {"config_unchanged": True, "state": []}
        assert before == after and stale.is_dir()  # pruned only when a kernel is needed
    finally:
        shutil.rmtree(stale, ignore_errors=True)


def test_a_foreign_folder_in_the_users_numba_cache_dir_survives(tmp_path):
    for name in ("raqmdp-0123456789abcdef", "someone-elses", "raqmdp"):
        (tmp_path / name).mkdir()
        (tmp_path / name / "keep.txt").write_text("x")
    out = _probe({"NUMBA_CACHE_DIR": str(tmp_path), "RESOLVE": "1"})
    assert out["config_unchanged"]
    assert Path(out["dir"]) == tmp_path / f"raqmdp-{jit.kernel_key()}"
    for name in ("raqmdp-0123456789abcdef", "someone-elses", "raqmdp"):
        assert (tmp_path / name / "keep.txt").read_text() == "x"


def test_the_key_covers_the_kernels_and_what_they_import_only():
    names = {str(p.relative_to(jit.PACKAGE)) for p in jit.kernel_modules()}
    # modules that define kernels, and the modules whose constants they inline
    assert {
        "tree/mcts.py",
        "tree/search_phases.py",
        "tree/tree_arrays.py",
        "tree/rollout.py",
        "tree/road.py",
        "tree/costs.py",
        "tree/models.py",
        "tree/jit.py",
        "perception/occlusion.py",
        "params.py",
    } <= names
    assert not any(n.startswith(("cosim/", "envs/")) for n in names)
    assert not any(n.startswith("planning/") for n in names)


def test_editing_a_non_kernel_module_keeps_the_key_and_a_kernel_source_changes_it(tmp_path):
    package = tmp_path / "raqmdp"
    shutil.copytree(jit.PACKAGE, package, ignore=shutil.ignore_patterns("__pycache__"))
    key = jit.kernel_key(package)
    assert key == jit.kernel_key()  # the key does not depend on where the checkout is
    with open(package / "cosim" / "episode.py", "a") as f:
        f.write("\n# an edit to the step loop\n")
    with open(package / "planning" / "planner.py", "a") as f:
        f.write("\n# an edit to the planner's Python\n")
    assert jit.kernel_key(package) == key
    with open(package / "params.py", "a") as f:  # imported by kernels: inlined constants
        f.write("\n# an edit\n")
    changed = jit.kernel_key(package)
    assert changed != key
    with open(package / "tree" / "road.py", "a") as f:  # inlined into mcts.py's kernels
        f.write("\n# an edit\n")
    assert jit.kernel_key(package) not in (key, changed)


def test_a_new_module_that_defines_a_kernel_joins_the_key(tmp_path):
    package = tmp_path / "raqmdp"
    shutil.copytree(jit.PACKAGE, package, ignore=shutil.ignore_patterns("__pycache__"))
    (package / "helper.py").write_text("X = 1\n")
    (package / "newkernel.py").write_text("from .jit import kernel\nfrom . import helper\n")
    names = {str(p.relative_to(package)) for p in jit.kernel_modules(package)}
    assert {"newkernel.py", "helper.py"} <= names


def test_the_cache_is_warm_once_a_kernel_ran():
    from raqmdp import Belief, EgoState, PlannerConfig, RAQMDPPlanner
    from raqmdp.tree import jit

    RAQMDPPlanner(PlannerConfig(queries=20)).decide(Belief(EgoState(0.0, 20.0, 0.0), ()))
    assert jit.is_cold() is False


def test_an_empty_cache_folder_is_cold(tmp_path):
    import subprocess
    import sys

    env = {**__import__("os").environ, "NUMBA_CACHE_DIR": str(tmp_path)}
    done = subprocess.run(
        [sys.executable, "-c", "from raqmdp.tree import jit; print(jit.is_cold())"],
        capture_output=True,
        text=True,
        env=env,
        timeout=120,
    )
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == "True"
