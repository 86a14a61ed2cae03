"""Layering: only the co-simulation layer (raqmdp/cosim) reaches SUMO.

Two checks that can fail:
- behaviour: in a fresh interpreter whose import system refuses (and records) every
  import of libsumo, traci, sumolib and the eclipse-sumo wheel's `sumo`, every module of
  raqmdp outside raqmdp.cosim imports, and the planner and perception run;
- source: no import of those packages anywhere in raqmdp/ outside raqmdp/cosim, nor in
  runners/, in any spelling (`import x`, `import x.y as z`, `from x import y`,
  `from x.y import z`, `importlib.import_module("x")`, `__import__("x")`).
"""

from __future__ import annotations

import ast
import subprocess
import sys

import pytest
from repo_paths import REPO

SIMULATOR_PACKAGES = ("libsumo", "traci", "sumolib", "sumo")

CODE = r"""
import importlib, pkgutil, sys
BLOCKED = %r
attempts = []

class Block:
    def find_spec(self, name, path=None, target=None):
        if name.split('.')[0] in BLOCKED:
            attempts.append(name)
            raise ImportError('blocked: ' + name)
        return None

sys.meta_path.insert(0, Block())
for name in BLOCKED:
    sys.modules.pop(name, None)

import raqmdp
imported = []
for info in pkgutil.walk_packages(raqmdp.__path__, 'raqmdp.'):
    if info.name.startswith(('raqmdp.cosim', 'raqmdp.runners')):
        continue
    importlib.import_module(info.name)
    imported.append(info.name)
for needed in ('raqmdp.planning.planner', 'raqmdp.perception', 'raqmdp.planning.baselines',
               'raqmdp.tree.mcts'):
    assert needed in imported, (needed, imported)

import numpy as np
from raqmdp import Belief, EgoState, ObjectEstimate, PlannerConfig, RAQMDPPlanner
from raqmdp.perception import Perception, SensorParams, perception_rng
from raqmdp.world import VehicleTruth, WorldSnapshot

belief = Belief(EgoState(0.0, 20.0), (ObjectEstimate('x', 60.0, 0.0, existence_prob=0.1),))
decision = RAQMDPPlanner(PlannerConfig(queries=200)).decide(belief)
assert len(decision.samples) == 2 and np.all(np.isfinite(decision.q_mean))

perception = Perception(SensorParams(range_m=60.0), perception_rng(1), {'mv'})
world = WorldSnapshot(time_s=0.0, ego=VehicleTruth('ev', 0.0, 20.0, 0.0, 5.0, 0, 'e'),
                      others=(VehicleTruth('mv', 30.0, 20.0, 0.0, 5.0, 0, 'e'),))
for step in range(20):
    perception.observe(world)

assert attempts == [], attempts  # not even a guarded try/except import
loaded = sorted(m for m in sys.modules if m.split('.')[0] in BLOCKED)
assert loaded == [], loaded
print('ok', len(imported))
"""


def test_planner_and_perception_run_with_the_simulator_unavailable():
    done = subprocess.run(
        [sys.executable, "-c", CODE % (SIMULATOR_PACKAGES,)],
        capture_output=True,
        text=True,
        timeout=300,
        cwd=REPO,
    )
    assert done.returncode == 0, done.stderr[-3000:]
    assert done.stdout.split()[0] == "ok"


def simulator_imports(source: str) -> list[str]:
    """The simulator packages a module's source imports, in any spelling."""
    found = []
    for node in ast.walk(ast.parse(source)):
        names: list[str] = []
        if isinstance(node, ast.Import):
            names = [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            names = [node.module]
        elif (
            isinstance(node, ast.Call)
            and node.args
            and isinstance(node.args[0], ast.Constant)
            and isinstance(node.args[0].value, str)
        ):
            func = node.func
            called = (
                func.attr
                if isinstance(func, ast.Attribute)
                else func.id
                if isinstance(func, ast.Name)
                else ""
            )
            if called in ("import_module", "__import__"):
                names = [node.args[0].value]
        found += [n for n in names if n.split(".")[0] in SIMULATOR_PACKAGES]
    return found


@pytest.mark.parametrize(
    "source",
    [
        "import libsumo",
        "import traci.constants as tc",
        "from libsumo import vehicle",
        "from sumolib.net import readNet",
        "def f():\n    import sumo\n    return sumo.SUMO_HOME",
        "import importlib\nsim = importlib.import_module('libsumo')",
        "from importlib import import_module\nimport_module('traci')",
        "lib = __import__('libsumo')",
        "try:\n    import libsumo\nexcept ImportError:\n    libsumo = None",
    ],
)
def test_the_scan_finds_every_spelling(source):
    assert simulator_imports(source) != []


@pytest.mark.parametrize(
    "source",
    [
        "import sumo_scenarios",
        "from .session import SumoSession",
        "import numpy as np",
        "from . import libsumo_free",
        "x = 'import libsumo'",
    ],
)
def test_the_scan_ignores_what_is_not_a_simulator_import(source):
    assert simulator_imports(source) == []


def test_only_cosim_imports_the_simulator():
    cosim = REPO / "raqmdp" / "cosim"
    files = [p for p in (REPO / "raqmdp").rglob("*.py") if cosim not in p.parents]
    files += list((REPO / "runners").rglob("*.py"))
    assert len(files) > 20
    offenders = {
        str(p.relative_to(REPO)): found
        for p in files
        if (found := simulator_imports(p.read_text()))
    }
    assert offenders == {}
    # and the scan sees the imports that cosim does have
    assert "libsumo" in simulator_imports((cosim / "session.py").read_text())
