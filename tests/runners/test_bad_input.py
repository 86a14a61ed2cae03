"""Issue 21: every bad input of `raqmdp run` and `raqmdp sweep` gets one line naming the
flag or file and what is allowed, exit status 2, before SUMO starts, and leaves the
user's files byte-identical."""

import os
from pathlib import Path

import pytest

from runners.cli import main  # noqa: E402
from runners.sweeps.grid_file import GridError, normalize_value, parse_grid  # noqa: E402
from runners.sweeps.sweep import main_sweep, run_configs  # noqa: E402

FIX = "tests.sweep_fixtures:"
RUN = ["run", "stationary-object", "--planner", "idm"]


def one_line(capfd):
    """The one stderr line, read at the file-descriptor level (SUMO writes there too)."""
    err = capfd.readouterr().err
    lines = [line for line in err.splitlines() if line.strip()]
    assert "Traceback" not in err and len(lines) == 1, err
    return lines[0]


@pytest.fixture
def table(tmp_path):
    out = tmp_path / "T.csv"
    run_configs(
        [{"scenario": "stationary-object", "planner": "idm", "seed": s} for s in range(3)],
        out,
        workers=1,
        episode_fn=FIX + "ok_episode",
        progress=False,
    )
    return out


# --- 1. output paths ------------------------------------------------------------------


def _aliases(tmp_path, out):
    """(--out, --trace, --plot) triples where some output names the table `out`."""
    sub = tmp_path / "sub"
    sub.mkdir(exist_ok=True)
    link = tmp_path / "link.csv"
    link.symlink_to(out)
    hard = tmp_path / "hard.csv"
    os.link(out, hard)
    trace = tmp_path / "X.csv"
    (tmp_path / "X.decisions.csv").symlink_to(out)
    return {
        "trace-decisions-is-out": (tmp_path / "T.decisions.csv", tmp_path / "T.csv", None),
        "trace-vehicles-is-out": (tmp_path / "T.vehicles.csv", tmp_path / "T.csv", None),
        "dot-slash": (out, Path(f"{tmp_path}/./T.csv"), None),
        "dot-dot": (out, sub / ".." / "T.csv", None),
        "case": (out, tmp_path / "t.csv", None),
        "symlink": (out, link, None),
        "hard-link": (out, hard, None),
        "sibling-symlink": (out, trace, None),
        "plot-is-out": (out, None, out),
        "plot-is-trace": (None, tmp_path / "p.csv", tmp_path / "p.csv"),
        "plot-is-lock": (out, None, Path(str(out) + ".lock")),
    }


ALIAS_IDS = [
    "trace-decisions-is-out",
    "trace-vehicles-is-out",
    "dot-slash",
    "dot-dot",
    "case",
    "symlink",
    "hard-link",
    "sibling-symlink",
    "plot-is-out",
    "plot-is-trace",
    "plot-is-lock",
]


@pytest.mark.parametrize("case", ALIAS_IDS)
def test_no_output_may_alias_another(tmp_path, table, capfd, no_sumo, case):
    out, trace, plot = _aliases(tmp_path, table)[case]
    before = table.read_bytes()
    args = [*RUN]
    for flag, path in (("--out", out), ("--trace", trace), ("--plot", plot)):
        if path is not None:
            args += [flag, str(path)]
    capfd.readouterr()
    assert main(args) == 2
    line = one_line(capfd)
    assert "same file" in line, line
    assert table.read_bytes() == before


# --- 2. --sumo-args -------------------------------------------------------------------

REFUSED_SUMO_ARGS = [
    "--remote-port 1234",
    "--num-clients 2",
    "-c x.sumocfg",
    "--configuration-file=x.cfg",
    "--net-file n.net.xml",
    "-n n.net.xml",
    "--route-files r.rou.xml",
    "-r r.rou.xml",
    "-a extra.add.xml",
    "--step-length 0.1",
    "--begin 5",
    "-b 5",
    "--end 5",
    "-e 5",
    "--seed 3",
    "--random",
    "--collision.action none",
    "--collision.check-junctions",
    "--time-to-teleport -1",
    "--time-to-teleport.highways true",
    "--save-configuration x",
    "-C x",
    "--error-log e.txt",
    "--log l.txt",
    "-l l.txt",
    "--message-log m.txt",
    "--summary-output s.xml",
    "--fcd-output f.xml",
    "--output-prefix run_",
    "--device.ssm.file s.xml",
    "--start",
    "--help",
    "--version",
    "--mesosim",
    "--lanechange.duration 2",
    "--lateral-resolution 0.8 --seed 3",
]


@pytest.mark.parametrize("words", REFUSED_SUMO_ARGS)
def test_sumo_args_that_take_over_the_testbed_are_refused(capfd, no_sumo, words):
    assert main([*RUN, "--sumo-args", words]) == 2
    line = one_line(capfd)
    assert "--sumo-args" in line and "allowed" in line, line


@pytest.mark.parametrize("words", ["--no-such-option 1", "--lateral-resolution abc"])
def test_sumo_args_sumo_rejects_get_one_line_of_ours(capfd, no_sumo, words):
    assert main([*RUN, "--sumo-args", words]) == 2
    line = one_line(capfd)
    assert line.startswith("raqmdp: --sumo-args") and "SUMO" in line, line


def test_sumo_args_are_checked_in_a_grid_too():
    assert normalize_value("sumo_args", "--lateral-resolution 0.8") == "--lateral-resolution 0.8"
    with pytest.raises(GridError, match=r"g.toml: key 'sumo_args'.*--remote-port"):
        parse_grid(
            {"scenario": "s", "planner": "idm", "seeds": 1, "sumo_args": "--remote-port 1234"},
            "g.toml",
        )


# --- 3. --planner module:callable -----------------------------------------------------


@pytest.mark.parametrize(
    "name",
    [
        "os:system",
        "os:getcwd",
        "subprocess:Popen",
        "plugin_planner:not_a_planner",
        "builtins:print",
        "plugin_planner:unmarked_factory",
    ],
)
def test_a_planner_that_is_not_a_plug_in_is_refused_and_never_called(
    monkeypatch, capfd, no_sumo, name
):
    calls = []
    monkeypatch.setattr(os, "system", lambda *a: calls.append(a))
    monkeypatch.setattr(os, "getcwd", lambda *a: calls.append(a) or "/")
    code = main(["run", "stationary-object", "--planner", name])
    line = one_line(capfd)
    assert code == 2 and "--planner" in line and "docs/planner_plugins.md" in line, line
    assert calls == []


@pytest.mark.parametrize("name", ["plugin_planner:HeadwayKeeper", "plugin_planner:marked_factory"])
def test_a_plug_in_class_or_marked_factory_is_accepted(name):
    assert normalize_value("planner", name) == name


# --- 4. --sumo-output-dir -------------------------------------------------------------


@pytest.mark.parametrize("where", ["file", "under-a-file", "nul"])
def test_a_sumo_output_dir_that_cannot_be_a_folder_is_refused(tmp_path, capfd, no_sumo, where):
    file = tmp_path / "notes.txt"
    file.write_text("mine")
    path = {"file": str(file), "under-a-file": str(file / "sub"), "nul": str(tmp_path / "a\0b")}[
        where
    ]
    code = main([*RUN, "--sumo-outputs", "fcd", "--sumo-output-dir", path])
    line = one_line(capfd)
    assert code == 2 and "--sumo-output-dir" in line and "allowed" in line, line
    assert file.read_text() == "mine"


def test_a_grid_sumo_output_dir_that_is_a_file_is_refused(tmp_path):
    file = tmp_path / "notes.txt"
    file.write_text("mine")
    config = {
        "scenario": "stationary-object",
        "planner": "idm",
        "seed": 0,
        "sumo_outputs": "fcd",
        "sumo_output_dir": str(file),
    }
    with pytest.raises(GridError, match="sumo_output_dir.*notes.txt"):
        run_configs(
            [config], tmp_path / "t.csv", workers=1, progress=False, episode_fn=FIX + "ok_episode"
        )
    assert not (tmp_path / "t.csv").exists()


# --- 7. argparse-type errors ----------------------------------------------------------

ARGPARSE_CASES = [
    ["--sensor-range-m", "-inf"],
    ["--sensor-range-m", ""],
    ["--sensor-range-m", "60m"],
    ["--sensor-range-m", "nan"],
    ["--alpha", ""],
    ["--seed=1.5"],
    ["--seed", "nan"],
    ["--seed", "-1"],
    ["--queries", "1e3x"],
    ["--gui-delay", "fast"],
    ["--depth"],
    ["--no-such-flag"],
    ["--planner"],
]


@pytest.mark.parametrize("args", ARGPARSE_CASES, ids=lambda a: " ".join(a) or "empty")
def test_argparse_errors_are_one_line(capfd, no_sumo, args):
    assert main([*RUN, *args]) == 2
    line = one_line(capfd)
    assert line.startswith("raqmdp"), line
    flag = args[0].split("=")[0]
    assert flag in line, line


def test_a_negative_number_is_a_value_not_a_flag(capfd, no_sumo):
    assert main([*RUN, "--sensor-range-m", "-5"]) == 2
    line = one_line(capfd)
    assert "--sensor-range-m" in line and "allowed" in line and "-5" in line, line


@pytest.mark.parametrize("args", [["--timeout=60m"], ["--timeout", "nan"], ["--workers", "two"]])
def test_sweep_argparse_errors_are_one_line(tmp_path, capfd, args):
    grid = tmp_path / "g.toml"
    grid.write_text('scenario = "stationary-object"\nplanner = "idm"\nseeds = 1\n')
    assert main(["sweep", str(grid), "--out", str(tmp_path / "t.csv"), *args]) == 2
    assert args[0].split("=")[0] in one_line(capfd)
    assert main_sweep([str(grid), "--out", str(tmp_path / "t.csv"), *args]) == 2
    assert args[0].split("=")[0] in one_line(capfd)
    assert not (tmp_path / "t.csv").exists()


def test_a_grid_that_is_not_utf8_names_its_file(tmp_path, capfd):
    grid = tmp_path / "latin1.toml"
    grid.write_bytes(
        'scenario = "stationary-object"\nplanner = "idm"\nseeds = 1\n# caf\xe9\n'.encode("latin-1")
    )
    assert main_sweep([str(grid), "--out", str(tmp_path / "t.csv"), "--no-progress"]) == 2
    line = one_line(capfd)
    assert "latin1.toml" in line and "UTF-8" in line, line


def test_alpha_beyond_its_bound_says_what_is_allowed_once(capfd, no_sumo):
    assert main([*RUN, "--alpha", "1e308"]) == 2
    line = one_line(capfd)
    assert "allowed: a number in [0, 1e+06]" in line and "(and" not in line, line


# --- 8. failed runs, huge values, seeds -----------------------------------------------


@pytest.mark.parametrize("failure", [ValueError("SUMO said no"), KeyboardInterrupt()])
def test_a_failed_run_leaves_no_empty_table_and_no_lock(tmp_path, monkeypatch, capfd, failure):
    def fail(*args, **kwargs):
        raise failure

    monkeypatch.setattr("runners.sweeps.episodes.run_episode", fail)
    out = tmp_path / "new.csv"
    code = main([*RUN, "--out", str(out)])
    assert code in (2, 130) and len(one_line(capfd)) > 0
    assert sorted(p.name for p in tmp_path.iterdir()) == []


def test_a_failed_run_keeps_an_existing_table(table, monkeypatch, capfd):
    def fail(*args, **kwargs):
        raise ValueError("SUMO said no")

    monkeypatch.setattr("runners.sweeps.episodes.run_episode", fail)
    before = table.read_bytes()
    assert main([*RUN, "--out", str(table)]) == 2
    one_line(capfd)
    assert table.read_bytes() == before


@pytest.mark.parametrize(
    "args, allowed",
    [
        (["--sensor-range-m", "1e308"], "(0, 10000]"),
        (["--detection-width-m", "1e308"], "(0, 10000]"),
        (["--seed", str(2**64)], "[0, 9223372036854775807]"),
        (["--seed", str(2**63)], "[0, 9223372036854775807]"),
    ],
)
def test_huge_values_are_refused_with_their_bound(capfd, no_sumo, args, allowed):
    assert main([*RUN, *args]) == 2
    line = one_line(capfd)
    assert args[0] in line and allowed in line, line


def test_the_largest_seed_is_accepted():
    assert normalize_value("seed", 2**63 - 1) == 2**63 - 1


def test_every_option_of_the_refused_sumo_groups_is_refused(tmp_path):
    """The refusal follows SUMO's own option groups: read them from this SUMO, so that a
    new SUMO option in a refused group is refused too (or this test says which)."""
    import subprocess
    import xml.etree.ElementTree as ET

    from runners.sweeps.sumo_args import _sumo_binary, refused_group

    binary = _sumo_binary()
    if binary is None:
        pytest.skip("no SUMO binary")
    template = tmp_path / "template.xml"
    subprocess.run(
        [binary, "--save-template", str(template)], check=True, capture_output=True, timeout=60
    )
    groups = {g.tag: [o.tag for o in g] for g in ET.parse(template).getroot()}
    refused = (
        "configuration",
        "input",
        "output",
        "time",
        "random_number",
        "traci_server",
        "gui_only",
        "ssm_device",
    )
    missed = [(g, o) for g in refused for o in groups[g] if refused_group(o) is None]
    assert missed == []
    for allowed in (
        "lateral-resolution",
        "default.speeddev",
        "step-method.ballistic",
        "no-step-log",
        "no-warnings",
        "xml-validation",
    ):
        assert refused_group(allowed) is None, allowed
