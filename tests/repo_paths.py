"""Where the tests find the repository, its scenario library and the committed test data
(the test files live in folders that mirror the package; they import these names)."""

from pathlib import Path

TESTS = Path(__file__).resolve().parent
REPO = TESTS.parent
DATA = TESTS / "data"
LIBRARY = REPO / "sumo_scenarios"
