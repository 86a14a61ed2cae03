"""Fixtures shared by the test folders (pytest puts this folder on sys.path, so the helper
modules beside it, repo_paths, sweep_fixtures, golden_search, netvariants, plugin_planner,
import by name from every folder)."""

import sys

import pytest
from repo_paths import REPO

# episode processes (spawned: they inherit sys.path) import runners and tests.sweep_fixtures
if str(REPO) not in sys.path:
    sys.path.insert(0, str(REPO))


@pytest.fixture
def no_sumo(monkeypatch):
    """Fail the test if an episode (and so SUMO) would start."""

    def refuse(*args, **kwargs):
        raise AssertionError("an episode started: the bad input was not refused first")

    monkeypatch.setattr("runners.sweeps.episodes.run_episode", refuse)
