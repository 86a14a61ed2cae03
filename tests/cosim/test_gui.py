"""`raqmdp run --gui`: the same episode in sumo-gui, through TraCI instead of libsumo.

The GUI itself is not opened here: the command it would run is checked, and the TraCI
path (the same code, with the plain `sumo` program) must give the libsumo row.
"""

from __future__ import annotations

import multiprocessing
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import pytest

from raqmdp.cosim.scenario import load_scenario
from raqmdp.cosim.session import SumoSession
from raqmdp.cosim.sumo_command import SumoBackend
from runners import cli

TIMING = {"decision_ms_median", "decision_ms_max"}


def _wheel_bin() -> Path:
    import sumo

    return Path(sumo.SUMO_HOME) / "bin"


def test_gui_command_runs_the_wheels_sumo_gui_with_the_same_options():
    scenario = load_scenario("stationary-object")
    plain = SumoSession(scenario, seed=7).command()
    gui = SumoSession(scenario, seed=7, backend=SumoBackend.watch(20.0)).command()
    assert plain[0] == "sumo"  # libsumo: in process, the name only
    assert Path(gui[0]) == _wheel_bin() / "sumo-gui" and Path(gui[0]).is_file()
    options = gui[1:]
    for flag, value in (("--start", "true"), ("--quit-on-end", "true"), ("--delay", "20.0")):
        assert options[options.index(flag) + 1] == value
    assert options[: len(plain) - 1] == plain[1:]  # the episode's own options unchanged


def test_traci_without_gui_runs_the_wheels_sumo():
    command = SumoSession(
        load_scenario("highway-ramp"), seed=1, backend=SumoBackend("traci")
    ).command()
    assert Path(command[0]) == _wheel_bin() / "sumo"
    assert "--start" not in command and "--delay" not in command


@pytest.mark.parametrize(
    "kwargs, message",
    [
        ({"kind": "libsumo", "gui": True}, "needs kind 'traci'"),
        ({"kind": "sumo-gui"}, "must be one of libsumo, traci"),
        ({"kind": "traci", "gui": True, "gui_delay_ms": -1.0}, "gui_delay_ms"),
    ],
)
def test_bad_backends_are_refused(kwargs, message):
    with pytest.raises(ValueError, match=message):
        SumoBackend(**kwargs)


def test_gui_flag_selects_sumo_gui_and_the_default_stays_libsumo():
    parser = cli.build_parser()
    assert cli._backend(parser.parse_args(["run", "stationary-object"])) is None
    watched = cli._backend(parser.parse_args(["run", "stationary-object", "--gui"]))
    assert watched == SumoBackend("traci", gui=True, gui_delay_ms=50.0)
    fast = cli._backend(
        parser.parse_args(["run", "stationary-object", "--gui", "--gui-delay", "0"])
    )
    assert fast.gui_delay_ms == 0.0


@pytest.mark.parametrize(
    "argv, flag",
    [
        (["--gui-delay", "10"], "--gui-delay 10.0: only with --gui"),
        (["--gui", "--gui-delay", "-5"], "--gui-delay -5.0: must be"),
    ],
)
def test_bad_gui_flags_exit_2_naming_the_flag(argv, flag, capsys):
    assert cli.main(["run", "stationary-object", *argv]) == 2
    err = capsys.readouterr().err.strip()
    assert flag in err and len(err.splitlines()) == 1


def _rows(scenario: str) -> tuple[dict, dict]:
    from runners.sweeps.episodes import run_episode

    config = {"scenario": scenario, "planner": "ra-qmdp", "seed": 3, "queries": 200, "depth": 6}
    return run_episode(dict(config)), run_episode(dict(config), backend=SumoBackend("traci"))


@pytest.mark.sumo
@pytest.mark.parametrize("scenario", ["stationary-object", "highway-ramp"])
def test_traci_gives_the_libsumo_row(scenario):
    with ProcessPoolExecutor(1, mp_context=multiprocessing.get_context("spawn")) as pool:
        in_process, over_traci = pool.submit(_rows, scenario).result(timeout=300)
    assert in_process["decisions"] > 0
    assert {k: v for k, v in over_traci.items() if k not in TIMING} == {
        k: v for k, v in in_process.items() if k not in TIMING
    }


def test_gui_without_a_display_is_refused_before_sumo_starts(monkeypatch, capsys):
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    monkeypatch.setattr(cli.sys, "platform", "linux")
    assert cli.main(["run", "stationary-object", "--planner", "idm", "--gui"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("raqmdp: --gui: no display") and len(err.splitlines()) == 1
