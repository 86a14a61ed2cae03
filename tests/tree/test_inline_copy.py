"""raqmdp/tree/inline_copy.py: numba's IR inliner copies a callee's blocks with one memo,
and the kernels it compiles are the same machine code as without the fix."""

from __future__ import annotations

import inspect
import json
import os
import subprocess
import sys

import numba
import pytest
from numba.core import inline_closurecall as icc
from repo_paths import REPO

from raqmdp.tree import inline_copy

CHECKED_NUMBA = "0.68."  # the numba whose inline_ir the fix was written against

# Compiles search_k (the planner's kernel) in a fresh process with an empty cache, the fix
# on or off ("off": as if numba's source had not matched), and prints its assembly's hash.
COMPILE = """
import hashlib, json, sys
import raqmdp.tree.inline_copy as fix
if sys.argv[1] == "off":
    fix._state["applied"] = False
from runners.checks.bench import exp1_belief
from raqmdp import RAQMDPPlanner
from raqmdp.tree.mcts import search_k
decision = RAQMDPPlanner().decide(exp1_belief())
asm = [search_k.inspect_asm(sig) for sig in search_k.signatures]
print(json.dumps({
    "applied": fix._state["applied"],
    "patched": getattr(icc_worker(), "__wrapped__", None) is not None,
    "asm": [hashlib.sha256(a.encode()).hexdigest() for a in asm],
    "score": decision.score.tolist(),
}))
"""
PRELUDE = (
    "from numba.core import inline_closurecall as _icc\n"
    "def icc_worker():\n    return _icc.InlineWorker.inline_ir\n"
)


def _compiled(mode: str, cache: str) -> dict:
    env = {**os.environ, "PYTHONPATH": str(REPO), "NUMBA_CACHE_DIR": cache}
    done = subprocess.run(
        [sys.executable, "-c", PRELUDE + COMPILE, mode],
        env=env,
        capture_output=True,
        text=True,
        timeout=300,
        check=True,
    )
    return json.loads(done.stdout.strip().splitlines()[-1])


def test_the_installed_numba_has_the_lines_the_fix_changes():
    source = inline_copy.patched_source(inspect.getsource(icc.InlineWorker.inline_ir))
    if source is None and not numba.__version__.startswith(CHECKED_NUMBA):
        # a numba the fix was not written against: it may have fixed issue 8989 itself
        pytest.skip(f"numba {numba.__version__}: inline_ir changed; see inline_copy.py")
    assert source is not None and "copy.deepcopy(the_ir.blocks[block_label], memo)" in source
    assert "memo = {}" in source


def test_a_source_without_the_lines_is_left_alone():
    assert inline_copy.patched_source("def inline_ir(self):\n    return None\n") is None
    twice = inline_copy._PER_BLOCK * 2
    assert inline_copy.patched_source("def f():\n" + twice) is None


def test_the_kernels_compiled_with_the_fix_are_the_same_machine_code(tmp_path):
    if inline_copy.patched_source(inspect.getsource(icc.InlineWorker.inline_ir)) is None:
        pytest.skip(f"numba {numba.__version__}: the fix does not apply (see above)")
    on = _compiled("on", str(tmp_path / "on"))
    off = _compiled("off", str(tmp_path / "off"))
    assert on["applied"] is True and on["patched"] is True
    assert off["applied"] is False and off["patched"] is False
    assert on["asm"] and on["asm"] == off["asm"]
    assert on["score"] == off["score"]
