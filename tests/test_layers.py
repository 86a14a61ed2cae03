"""Layering: the planner and perception import and decide with libsumo unavailable."""

import subprocess
import sys

CODE = r"""
import sys
class Block:
    def find_spec(self, name, path=None, target=None):
        if name.split('.')[0] in ('libsumo', 'traci', 'sumolib'):
            raise ImportError('blocked: ' + name)
sys.meta_path.insert(0, Block())
import raqmdp, raqmdp.perception, raqmdp.baselines, raqmdp.cosim.motion, raqmdp.cosim.metrics
from raqmdp import Belief, EgoState, ObjectEstimate, PlannerConfig, RAQMDPPlanner
b = Belief(EgoState(0.0, 20.0), (ObjectEstimate('x', 60.0, 0.0, existence_prob=0.1),))
d = RAQMDPPlanner(PlannerConfig(queries=200)).decide(b)
assert len(d.samples) == 2
assert not any(m.split('.')[0] in ('libsumo', 'sumolib') for m in sys.modules)
print('ok')
"""


def test_planner_imports_and_decides_without_libsumo():
    done = subprocess.run([sys.executable, "-c", CODE], capture_output=True, text=True,
                          timeout=120)
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip().endswith("ok")


def test_only_cosim_imports_libsumo():
    from pathlib import Path
    root = Path(__file__).resolve().parents[1] / "raqmdp"
    offenders = [p for p in root.rglob("*.py")
                 if "import libsumo" in p.read_text() and p.parent.name != "cosim"]
    assert offenders == []
