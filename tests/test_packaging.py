"""A non-editable install (the built wheel, in a fresh venv) runs from any folder.

The wheel is built offline (`--no-build-isolation`: setuptools and wheel come with the
test extra); the fresh venv gets only the wheel, and the dependencies (numba, libsumo, ...)
are borrowed from this interpreter's site-packages through a .pth file written after the
install, so pip never sees (or touches) the editable install of the source tree.
"""

from __future__ import annotations

import csv
import shutil
import subprocess
import sys
import sysconfig
import tomllib
import zipfile
from pathlib import Path

import pytest
from repo_paths import REPO


def _pyproject_version() -> str:
    with open(REPO / "pyproject.toml", "rb") as handle:
        return tomllib.load(handle)["project"]["version"]


def test_version_flag_prints_the_pyproject_version():
    done = subprocess.run(
        [sys.executable, "-m", "runners.cli", "--version"],
        cwd=REPO,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == f"raqmdp {_pyproject_version()}"


def test_repository_ships_license_citation_and_type_marker():
    assert "MIT License" in (REPO / "LICENSE").read_text()
    citation = (REPO / "CITATION.cff").read_text()
    assert "arXiv:1812.01254" in citation and "Naghshvar" in citation
    assert (REPO / "raqmdp" / "py.typed").is_file()


# What a source distribution holds: the wheel is built from a copy of these, so the build
# neither writes into the checkout nor picks up stale files from an old build/ folder.
SOURCES = ("pyproject.toml", "README.md", "LICENSE", "raqmdp", "runners", "sumo_scenarios")


@pytest.fixture(scope="module")
def wheel(tmp_path_factory) -> Path:
    source = tmp_path_factory.mktemp("source")
    for name in SOURCES:
        if (REPO / name).is_dir():
            shutil.copytree(
                REPO / name, source / name, ignore=shutil.ignore_patterns("__pycache__", "*.pyc")
            )
        else:
            shutil.copy2(REPO / name, source / name)
    out = tmp_path_factory.mktemp("dist")
    done = subprocess.run(
        [
            sys.executable,
            "-m",
            "pip",
            "wheel",
            "--no-deps",
            "--no-build-isolation",
            "--no-index",
            "-q",
            "-w",
            str(out),
            str(source),
        ],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert done.returncode == 0, done.stderr[-3000:]
    (found,) = out.glob("raqmdp-*.whl")
    return found


@pytest.mark.slow
def test_wheel_has_one_top_level_name_and_the_scenarios(wheel):
    names = zipfile.ZipFile(wheel).namelist()
    tops = {n.split("/")[0] for n in names if not n.split("/")[0].endswith(".dist-info")}
    assert tops == {"raqmdp"}
    for scenario in ("stationary-object", "highway-ramp"):
        assert f"raqmdp/sumo_scenarios/{scenario}/scenario.toml" in names
        assert f"raqmdp/sumo_scenarios/{scenario}/{scenario}.net.xml" in names
    assert "raqmdp/runners/cli.py" in names and "raqmdp/py.typed" in names
    assert "raqmdp/runners/grids/example.toml" in names
    entry = next(n for n in names if n.endswith(".dist-info/entry_points.txt"))
    assert "raqmdp = raqmdp.runners.cli:main" in zipfile.ZipFile(wheel).read(entry).decode()


@pytest.mark.slow
def test_installed_wheel_runs_a_bundled_scenario_from_another_folder(wheel, tmp_path):
    venv = tmp_path / "venv"
    subprocess.run(
        [sys.executable, "-m", "venv", "--without-pip", str(venv)], check=True, timeout=300
    )
    python = venv / "bin" / "python"
    done = subprocess.run(
        [
            sys.executable,
            "-m",
            "pip",
            "--python",
            str(python),
            "install",
            "-q",
            "--no-deps",
            "--no-index",
            str(wheel),
        ],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert done.returncode == 0, done.stderr[-3000:]
    site = subprocess.run(
        [str(python), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
        capture_output=True,
        text=True,
        check=True,
    ).stdout.strip()
    # The dependencies, after the install: this interpreter's site-packages, last on the
    # path (lines of a .pth are appended; the .pth files found there are not run, so the
    # source tree's editable finder stays out).
    Path(site, "zz_raqmdp_test_deps.pth").write_text(sysconfig.get_paths()["purelib"] + "\n")
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    raqmdp = venv / "bin" / "raqmdp"

    version = subprocess.run(
        [str(raqmdp), "--version"], cwd=elsewhere, capture_output=True, text=True, timeout=120
    )
    assert version.returncode == 0, version.stderr
    assert version.stdout.strip() == f"raqmdp {_pyproject_version()}"

    where = subprocess.run(
        [
            str(python),
            "-c",
            "import raqmdp, raqmdp.runners.cli, sys; "
            "print(raqmdp.__file__); print('runners' in sys.modules)",
        ],
        cwd=elsewhere,
        capture_output=True,
        text=True,
        timeout=120,
    )
    file, runners_loaded = where.stdout.split()
    assert Path(file).resolve().is_relative_to(venv.resolve()), file
    assert runners_loaded == "False"

    out = elsewhere / "episodes.csv"
    done = subprocess.run(
        [
            str(raqmdp),
            "run",
            "stationary-object",
            "--planner",
            "idm",
            "--queries",
            "50",
            "--out",
            str(out),
        ],
        cwd=elsewhere,
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert done.returncode == 0, done.stderr[-3000:]
    assert "status=ok" in done.stdout
    (row,) = list(csv.DictReader(out.open()))
    assert Path(row["scenario_dir"]).resolve().is_relative_to(venv.resolve())
    assert row["raqmdp_version"] == _pyproject_version()
    assert row["git_sha"] == ""  # an installed copy has no revision of its own

    from runners.sweeps.scenarios import identify

    assert row["scenario_hash"] == identify("stationary-object").hash  # the same files


def test_runners_import_each_other_relatively():
    """Installed, runners/ is raqmdp.runners: an absolute `runners.` import inside it
    would fail there (it works only from a source checkout)."""
    import ast

    absolute = []
    for path in sorted((REPO / "runners").rglob("*.py")):
        for node in ast.walk(ast.parse(path.read_text())):
            names = (
                [a.name for a in node.names]
                if isinstance(node, ast.Import)
                else [node.module or ""]
                if isinstance(node, ast.ImportFrom) and node.level == 0
                else []
            )
            absolute += [
                f"{path.relative_to(REPO)}: {n}"
                for n in names
                if n == "runners" or n.startswith("runners.")
            ]
    assert not absolute, absolute
