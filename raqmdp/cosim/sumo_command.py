"""How a SUMO session starts: the backend that runs SUMO and the command line it gets.

`SumoBackend` says how a session reaches SUMO (libsumo in process, or TraCI to the
eclipse-sumo wheel's `sumo` / `sumo-gui`) and what the program is; `sumo_command` is the
command line `raqmdp.cosim.session.SumoSession` starts with. Neither imports libsumo or
traci: the session connects (`SumoSession.start`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

BACKENDS = ("libsumo", "traci")


@dataclass(frozen=True)
class SumoBackend:
    """How a session reaches SUMO.

    kind: "libsumo" (in process, the default) or "traci" (a SUMO process of the
    eclipse-sumo wheel over a socket); gui: run `sumo-gui` instead of `sumo` (TraCI only),
    started at once and closed at the end; gui_delay_ms: sumo-gui's pause per step [ms]
    (50 ms plays a 0.05 s step in real time; 0 as fast as it can draw). With the GUI the
    view follows the ego (`raqmdp.cosim.gui`): window_px is sumo-gui's window size
    (width, height) [px], zoom its zoom [%] (100: the whole net; the default shows
    about 130 m of road across the default window), and record_dir, if set, where one \
screenshot per decision and the
    episode's MP4 go.
    """

    kind: str = "libsumo"
    gui: bool = False
    gui_delay_ms: float = 50.0
    record_dir: str = ""
    window_px: tuple[int, int] = (960, 540)
    zoom: float = 1000.0

    def __post_init__(self) -> None:
        if self.kind not in BACKENDS:
            raise ValueError(f"backend kind = {self.kind!r}: must be one of {', '.join(BACKENDS)}")
        if self.gui and self.kind != "traci":
            raise ValueError("gui = True needs kind 'traci': sumo-gui is driven over TraCI")
        if not (math.isfinite(self.gui_delay_ms) and self.gui_delay_ms >= 0):
            raise ValueError(f"gui_delay_ms = {self.gui_delay_ms!r}: must be a finite number >= 0")
        if self.record_dir and not self.gui:
            raise ValueError("record_dir needs gui = True: the screenshots are sumo-gui's")
        if len(self.window_px) != 2 or not all(
            isinstance(n, int) and 64 <= n <= 8192 for n in self.window_px
        ):
            raise ValueError(
                f"window_px = {self.window_px!r}: must be two integers in "
                "[64, 8192] (width, height)"
            )
        if not (math.isfinite(self.zoom) and self.zoom > 0):
            raise ValueError(f"zoom = {self.zoom!r}: must be a finite number > 0")

    @classmethod
    def watch(cls, delay_ms: float = 50.0, record_dir: str = "") -> SumoBackend:
        """sumo-gui through TraCI (recording into record_dir if given)."""
        return cls("traci", gui=True, gui_delay_ms=delay_ms, record_dir=str(record_dir))

    def binary(self) -> str:
        """The SUMO program: "sumo" for libsumo (a name only: libsumo runs in process),
        else the eclipse-sumo wheel's `sumo` or `sumo-gui` (never a system SUMO)."""
        if self.kind == "libsumo":
            return "sumo"
        import sumo  # the eclipse-sumo wheel

        return str(Path(sumo.SUMO_HOME) / "bin" / ("sumo-gui" if self.gui else "sumo"))

    def options(self) -> list[str]:
        """Options of this backend's program (sumo-gui's start, quit and delay)."""
        if not self.gui:
            return []
        from .gui import settings_file

        width, height = self.window_px
        return [
            "--start",
            "true",
            "--quit-on-end",
            "true",
            "--delay",
            repr(float(self.gui_delay_ms)),
            "--gui-settings-file",
            str(settings_file()),
            "--window-size",
            f"{width},{height}",
        ]


def sumo_command(
    backend: SumoBackend,
    sumocfg: Path,
    step_s: float,
    seed: int,
    warnings: bool,
    extra_args: tuple[str, ...],
) -> list[str]:
    """The SUMO command line of a session (its program: `SumoBackend.binary`): the
    scenario's .sumocfg at step_s and seed, no teleports, collisions warned (junctions
    too), SUMO's warnings only if `warnings`, then the backend's options and extra_args."""
    args = [
        backend.binary(),
        "-c",
        str(sumocfg),
        "--step-length",
        repr(step_s),
        "--seed",
        str(seed),
        "--begin",
        "0",
        "--time-to-teleport",
        "-1",
        "--collision.action",
        "warn",
        "--collision.check-junctions",
        "true",
        "--no-step-log",
        "true",
        "--duration-log.disable",
        "true",
    ]
    if not warnings:
        args += ["--no-warnings", "true"]
    return args + backend.options() + list(extra_args)
