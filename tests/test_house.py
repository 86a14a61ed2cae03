"""The house rules a reader relies on (docs/architecture.md): short functions, modules of one
idea, no two modules of one name, and tests in folders that mirror the package's."""

import ast
from collections import Counter

from repo_paths import REPO, TESTS

MAX_FUNCTION_LINES = 80
MAX_MODULE_LINES = 400
SOURCE_FOLDERS = ("raqmdp", "runners")


def sources():
    for folder in SOURCE_FOLDERS:
        yield from sorted(p for p in (REPO / folder).rglob("*.py") if "__pycache__" not in p.parts)


def long_functions(text: str, limit: int = MAX_FUNCTION_LINES) -> list[tuple[str, int]]:
    """(name, lines) of each function or method longer than `limit` lines, its decorators
    left out and its docstring and blank lines counted."""
    found = []
    for node in ast.walk(ast.parse(text)):
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
            lines = node.end_lineno - node.lineno + 1
            if lines > limit:
                found.append((node.name, lines))
    return found


def test_the_scan_finds_a_long_function_and_passes_a_short_one():
    def function(name: str, statements: int) -> str:
        return f"def {name}():\n" + "".join(f"    x{i} = {i}\n" for i in range(statements))

    assert long_functions(function("long", MAX_FUNCTION_LINES)) == [
        ("long", MAX_FUNCTION_LINES + 1)
    ]
    assert long_functions(function("short", MAX_FUNCTION_LINES - 1)) == []


def test_no_function_over_80_lines():
    offenders = {
        f"{p.relative_to(REPO)}:{name}": lines
        for p in sources()
        for name, lines in long_functions(p.read_text(encoding="utf-8"))
    }
    assert not offenders, f"functions over {MAX_FUNCTION_LINES} lines: {offenders}"


def test_no_module_over_400_lines():
    offenders = {
        str(p.relative_to(REPO)): n
        for p in sources()
        if (n := len(p.read_text(encoding="utf-8").splitlines())) > MAX_MODULE_LINES
    }
    assert len(list(sources())) > 80
    assert not offenders, f"modules over {MAX_MODULE_LINES} lines: {offenders}"


def test_no_two_modules_share_a_name():
    names = Counter(p.name for p in sources() if p.name != "__init__.py")
    assert not {n: c for n, c in names.items() if c > 1}


def test_the_test_folders_mirror_the_package():
    packages = {
        p.parent.relative_to(REPO).as_posix().removeprefix("raqmdp/").removeprefix("raqmdp")
        for p in sources()
        if p.name == "__init__.py"
    }
    folders = {
        p.parent.relative_to(TESTS).as_posix()
        for p in TESTS.rglob("test_*.py")
        if p.parent != TESTS
    }
    assert folders, "the tests live in folders"
    # every test folder names a package folder (raqmdp/<x> as <x>, runners/<x> as runners/<x>)
    assert folders <= packages, folders - packages
    # every package folder with code of its own has tests in its folder
    assert {"tree", "planning", "perception", "cosim", "envs", "runners"} <= folders
