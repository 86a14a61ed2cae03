"""Issue 21's harness: enumerate faults and bad inputs so that CI, not a user, finds the
next list. Three families, each counted (docs/sweeps.md, "Checked by the harness", gives
the counts and `test_the_documented_counts_are_the_harness_counts` keeps them true):

- table corruption: the last line cut at every byte offset and every byte of it replaced
  (by each of a few telling bytes), in a new table (with row_crc32) and an old one; the
  header cut at every offset and a few of its bytes replaced;
- every `raqmdp run` flag with nan, inf, -inf, empty, huge, too big for 64 bits and
  wrong-type values: one line naming the flag, exit 2, before SUMO starts, the table
  byte-identical (the few accepted in-bound values run in SUMO: marked `sumo`);
- every output `raqmdp run` writes, aliasing the table (or another output) by spelling,
  case, symlink, hard link and a symlinked folder.
"""

import csv
import io
import logging
import os
import re
from pathlib import Path

import pytest
from repo_paths import REPO

from runners.cli import build_parser, main  # noqa: E402
from runners.sweeps.fields import DECLARATIONS  # noqa: E402
from runners.sweeps.table import EpisodeTable, TableError  # noqa: E402

DOCS = REPO / "docs" / "sweeps.md"
TELLING = (b'"', b",", b"\n", b"\r", b"\x00", b"\xff", b"x", b"0")


# --- table corruption -----------------------------------------------------------------


def new_table(path: Path) -> bytes:
    """A table of this version (row_crc32), as a sweep writes it, without the sweep."""
    with EpisodeTable.open(path) as table:
        for seed in range(3):
            table.append(
                {
                    "scenario": "stationary-object",
                    "planner": "idm",
                    "seed": seed,
                    "episode_key": f"k{seed}",
                    "status": "ok",
                    "v_mean_mps": 12.5,
                    "fake_extra_column": "x",
                    "wall_s": 1.25,
                }
            )
    return path.read_bytes()


def old_table(path: Path) -> bytes:
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow(
        ["scenario", "planner", "seed", "episode_key", "status", "error", "v_mean_mps", "wall_s"]
    )
    for i in range(3):
        writer.writerow(["stationary-object", "idm", i, f"k{i}", "ok", "", "12.5", "1.25"])
    path.write_bytes(buffer.getvalue().encode())
    return path.read_bytes()


def opened(path: Path):
    """(keys, None) or (None, the TableError's message)."""
    try:
        with EpisodeTable.open(path) as table:
            return set(table.keys), None
    except TableError as exc:
        return None, str(exc)


def last_line_cases(data: bytes):
    """(name, bytes, expectation) for the last line cut and damaged."""
    start = data.rstrip(b"\n").rfind(b"\n") + 1
    for offset in range(start, len(data)):
        yield f"cut@{offset}", data[:offset], "torn"
        for byte in TELLING:
            if data[offset : offset + 1] != byte and offset < len(data) - 1:
                yield f"{byte!r}@{offset}", data[:offset] + byte + data[offset + 1 :], "damaged"


def header_cases(data: bytes):
    end = data.index(b"\n")
    for offset in range(1, end + 1):
        yield f"header-cut@{offset}", data[:offset], "header-cut"
    for offset in range(0, end, 7):
        for byte in (b'"', b"\x00", b"\xff"):
            yield f"header{byte!r}@{offset}", data[:offset] + byte + data[offset + 1 :], "damaged"


def corruption_failures(path: Path, data: bytes, checked: bool) -> tuple[int, list[str]]:
    start = data.rstrip(b"\n").rfind(b"\n") + 1
    complete_keys = opened_keys_of(path, data[:start])
    all_keys = opened_keys_of(path, data)
    cases, failures = 0, []
    for name, content, expect in [*last_line_cases(data), *header_cases(data)]:
        cases += 1
        path.write_bytes(content)
        keys, error = opened(path)
        after = path.read_bytes()
        if expect == "torn":  # cut: the complete rows stay, exactly
            ok = (
                keys == complete_keys
                and after == data[:start]
                or content == data[:-1]
                and keys == all_keys
                and after == data
                or not checked
                and keys == all_keys
                and after == content + b"\n"
            )  # (*)
        elif expect == "header-cut":  # a new table, or the header with its newline
            ok = (
                keys == set()
                and after in (b"", content + b"\n")
                or not checked
                and error is not None
                and after == content
            )
        else:  # damaged: refused untouched, or (old tables only) read untouched
            ok = (
                error is not None
                and after == content
                or not checked
                and keys is not None
                and after == content
            )
        # (*) an old table (no row_crc32) cannot tell a last line cut inside its last
        # field from a complete one: it keeps it (docs/sweeps.md says so)
        if not ok:
            failures.append(f"{name}: keys={keys} error={error} changed={after != content}")
    return cases, failures


def opened_keys_of(path: Path, content: bytes) -> set:
    path.write_bytes(content)
    keys, error = opened(path)
    assert error is None, error
    return keys


TABLES = (("new", new_table, True), ("old", old_table, False))


def test_table_corruption_at_every_byte_of_the_last_line_and_in_the_header(
    tmp_path, monkeypatch, caplog
):
    monkeypatch.setattr(os, "fsync", lambda fd: None)  # durability is not under test here
    caplog.set_level(logging.ERROR, logger="runners.sweeps.table")  # a warning per repair
    for name, make, checked in TABLES:
        path = tmp_path / f"{name}.csv"
        cases, failures = corruption_failures(path, make(path), checked)
        assert cases > 100 and failures == [], (name, failures[:10])


# --- every flag of raqmdp run with bad values ----------------------------------------

BAD_VALUES = {
    "nan": "nan",
    "inf": "inf",
    "-inf": "-inf",
    "empty": "",
    "huge": "1e308",
    "2**64": str(2**64),
    "wrong-type": "{x}",
}
PATH_FLAGS = {"--out", "--trace", "--plot", "--sumo-output-dir"}  # any name is a name
NO_VALUE = {"--gui", "-v", "--verbose", "-q", "--quiet", "-h", "--help"}


def run_flags() -> list[str]:
    run = build_parser()._subparsers._group_actions[0].choices["run"]
    return sorted(
        {
            next(o for o in a.option_strings if o.startswith("--"))
            for a in run._actions
            if a.option_strings and not set(a.option_strings) & NO_VALUE
        }
    )


# flags whose field takes inf (a sensor's unlimited range: raqmdp.perception.sensor_params)
TAKES_INF = {f.flag for f in DECLARATIONS if f.rule is not None and f.rule.inf}


def flag_cases() -> list[tuple[str, str, str]]:
    cases = [("SCENARIO", kind, value) for kind, value in BAD_VALUES.items()]
    for flag in run_flags():
        for kind, value in BAD_VALUES.items():
            if flag in PATH_FLAGS and kind != "empty" or flag in TAKES_INF and kind == "inf":
                continue
            cases.append((flag, kind, value))
    return cases


def test_every_run_flag_with_bad_values_is_one_line_exit_2_before_sumo(tmp_path, capfd, no_sumo):
    out = tmp_path / "t.csv"
    before = new_table(out)
    names = sorted(os.listdir(tmp_path))
    failures = []
    for flag, kind, value in flag_cases():
        args = [
            "run",
            value if flag == "SCENARIO" else "stationary-object",
            "--planner",
            "idm",
            "--out",
            str(out),
        ]
        if flag != "SCENARIO":
            args += [flag, value]
        if flag == "--key":
            args += ["--from", str(out)]
        capfd.readouterr()
        try:
            code = main(args)
        except AssertionError as exc:
            code = f"{exc}"
        err = capfd.readouterr().err
        lines = [line for line in err.splitlines() if line.strip()]
        named = flag == "SCENARIO" or flag in err or flag == "--from"
        if not (code == 2 and len(lines) == 1 and "Traceback" not in err and named):
            failures.append(f"{flag} {kind}: code={code} err={err[:300]!r}")
        if out.read_bytes() != before or sorted(os.listdir(tmp_path)) != names:
            failures.append(f"{flag} {kind}: the user's files changed")
    assert failures == [], failures


@pytest.mark.sumo
def test_an_in_bound_huge_sensor_range_gives_a_correct_row(tmp_path, capsys):
    """10 km sees the object from the first step: the speed before detection does not
    apply (v_mean_mps empty), the stretch's speed does; nothing overflows."""
    out = tmp_path / "t.csv"
    assert (
        main(
            [
                "run",
                "stationary-object",
                "--planner",
                "ra-qmdp",
                "--queries",
                "500",
                "--sensor-range-m",
                "10000",
                "--out",
                str(out),
            ]
        )
        == 0
    )
    (row,) = csv.DictReader(open(out, newline=""))
    assert row["status"] == "ok" and float(row["sensor_range_m"]) == 10000.0
    assert row["first_detection_gap_m"] == "400.0" and row["v_mean_mps"] == ""
    assert 0 < float(row["v_mean_stretch_mps"]) < 40


# --- every output aliasing the table, or another output ------------------------------

ROLES = ("trace", "decisions", "vehicles", "plot", "lock", "plot-trace")
KINDS = ("plain", "dot", "dotdot", "case", "symlink", "hardlink", "folder-symlink")
TABLE_NAME = {"decisions": "T.decisions.csv", "vehicles": "T.vehicles.csv"}


def spelled(tmp_path: Path, name: str, kind: str, suffix: str) -> Path:
    """Another name for tmp_path/w/<name>: by spelling, case, link or linked folder
    (links are made, as A<suffix>)."""
    folder = tmp_path / "w"
    if kind in ("symlink", "hardlink"):
        link = folder / f"A{suffix}"
        if kind == "symlink":
            link.symlink_to(folder / name)
        else:
            os.link(folder / name, link)
        return link
    return {
        "plain": folder / name,
        "dot": Path(f"{folder}/./{name}"),
        "dotdot": folder / "sub" / ".." / name,
        "case": folder / name.lower(),
        "folder-symlink": tmp_path / "link-w" / name,
    }[kind]


def alias_args(tmp_path: Path, role: str, kind: str) -> list[str]:
    """The outputs of one case: an output of `role` names the table (plot-trace: --plot
    names the trace) through `kind`."""
    folder = tmp_path / "w"
    (folder / "sub").mkdir(parents=True)
    (tmp_path / "link-w").symlink_to(folder)
    table = folder / TABLE_NAME.get(role, "T.csv")
    if role == "plot-trace":
        return [
            "--trace",
            str(folder / "T.csv"),
            "--plot",
            str(spelled(tmp_path, "T.csv", kind, ".csv")),
        ]
    new_table(table)
    out = ["--out", str(table)]
    if role in ("decisions", "vehicles"):
        if kind in ("symlink", "hardlink"):
            spelled(tmp_path, table.name, kind, f".{role}.csv")  # A.<role>.csv -> table
            return [*out, "--trace", str(folder / "A.csv")]
        return [*out, "--trace", str(spelled(tmp_path, "T.csv", kind, ".csv"))]
    if role == "lock":
        return [*out, "--plot", str(spelled(tmp_path, "T.csv.lock", kind, ".png"))]
    flag = "--plot" if role == "plot" else "--trace"
    return [*out, flag, str(spelled(tmp_path, "T.csv", kind, ".csv"))]


def alias_cases() -> list[tuple[str, str]]:
    return [
        (role, kind)
        for role in ROLES
        for kind in KINDS
        if not (role == "plot-trace" and kind == "hardlink")
    ]  # no file to link yet


@pytest.mark.parametrize("role, kind", alias_cases())
def test_every_output_aliasing_the_table_is_refused(tmp_path, capfd, no_sumo, role, kind):
    args = alias_args(tmp_path, role, kind)
    before = {p: p.read_bytes() for p in (tmp_path / "w").iterdir() if p.is_file()}
    capfd.readouterr()
    assert main(["run", "stationary-object", "--planner", "idm", *args]) == 2
    err = capfd.readouterr().err
    assert "same file" in err and len(err.strip().splitlines()) == 1, err
    assert {p: p.read_bytes() for p in (tmp_path / "w").iterdir() if p.is_file()} == before


# --- the counts in docs/sweeps.md -----------------------------------------------------


def harness_counts(tmp_path: Path) -> dict[str, int]:
    corruption = 0
    for name, make, _ in TABLES:
        data = make(tmp_path / f"{name}.csv")
        corruption += len([*last_line_cases(data), *header_cases(data)])
    from tests.runners.sweeps.test_scenario_edits import SEEDS  # one case per episode edited

    return {
        "table corruption": corruption,
        "bad flag values": len(flag_cases()),
        "output aliases": len(alias_cases()),
        "scenario edits": SEEDS,
    }


def test_the_documented_counts_are_the_harness_counts(tmp_path):
    text = DOCS.read_text()
    for family, count in harness_counts(tmp_path).items():
        found = re.search(rf"{family}: (\d+) cases, failures: 0", text)
        assert found and int(found[1]) == count, (family, count)
