"""The SUMO simulation of an episode, as a context manager.

This is the only module that imports libsumo or traci (inside `SumoSession.start`, so
importing raqmdp never needs them). The session reaches SUMO through its `SumoBackend`
(`raqmdp.cosim.sumo_command`, with the command line the session starts): in process
through libsumo (the default), or through TraCI to a SUMO process of the eclipse-sumo
wheel (`sumo`, or `sumo-gui` to watch the episode). Both expose one API, so the episode
is the same code either way. libsumo runs one simulation per process: a second libsumo
session started while one is running is refused with RuntimeError rather than silently
replacing it. The connection belongs to the session (TraCI's module-level "current
connection" is never switched).

    with SumoSession(load_scenario("highway-ramp"), seed=1) as sim:
        while not sim.ego_present():
            sim.step()
        sim.take_control_of_ego()
        while sim.time_s < horizon_s:
            world = sim.snapshot()
            sim.apply_ego_acceleration(accel_mps2)
            sim.step()

SUMO's `--end` is not honoured by libsumo: the caller loops on its own horizon.
"""

from __future__ import annotations

import contextlib
import io
import itertools
import logging
import math
import os
import subprocess
import tempfile
import warnings
from pathlib import Path
from typing import ClassVar

from ..world import WorldSnapshot
from .roadframe import RouteFrame
from .scenario import Scenario, ScenarioError
from .sumo_command import SumoBackend, sumo_command
from .truth import TruthReader

logger = logging.getLogger(__name__)

STEP_S = 0.05  # simulation step [s] (the motion planner's 20 Hz)
EGO_SPEED_MODE = 32  # every SUMO check off: the testbed alone sets the ego's speed
EGO_LANE_CHANGE_MODE = 0  # no lane change of SUMO's own for the ego
SUMO_SPEED_MODE = 31  # SUMO's default: every safety check on (the `sumo` planner)
SUMO_LANE_CHANGE_MODE = 1621  # SUMO's default lane-change mode (the `sumo` planner)
SUMO_EGO_TYPE = "raqmdp-sumo-ego"  # the ego's vType under the `sumo` planner
GUI_VIEW = "View #0"  # sumo-gui's main view
TRACI_RETRIES = 5  # TraCI: connection attempts (1 s apart), and restarts of a SUMO that died
_labels = itertools.count()  # TraCI connection labels, unique in the process


class EgoNotPresent(RuntimeError):
    """The ego is not in the simulation (not departed yet, or arrived)."""


class SumoSession:
    """Owns one SUMO simulation of one scenario and its connection; closes in `__exit__`.

    scenario: a validated `Scenario`; seed: SUMO's `--seed` (an explicit int);
    step_s: simulation step [s]; warnings: let SUMO print its warnings (collisions among
    them) to stderr; extra_args: further SUMO options, appended last; backend: libsumo
    (default) or TraCI to `sumo` / `sumo-gui` (`SumoBackend`).
    """

    _active: ClassVar[SumoSession | None] = None  # the running libsumo session

    def __init__(
        self,
        scenario: Scenario,
        seed: int,
        *,
        step_s: float = STEP_S,
        warnings: bool = False,
        extra_args: tuple[str, ...] = (),
        backend: SumoBackend = SumoBackend(),
    ):
        if not isinstance(backend, SumoBackend):
            raise ValueError(f"backend = {backend!r}: must be a SumoBackend")
        if not isinstance(seed, int) or isinstance(seed, bool) or seed < 0:
            raise ValueError(f"seed = {seed!r}: must be an integer >= 0")
        if not (math.isfinite(step_s) and step_s > 0):
            raise ValueError(f"step_s = {step_s!r}: must be a finite number > 0")
        self.scenario = scenario
        self.seed = seed
        self.step_s = float(step_s)
        self._warnings = warnings
        self._extra_args = tuple(extra_args)
        self.backend = backend
        self._lib = None
        self._frame: RouteFrame | None = None
        self._truth: TruthReader | None = None  # the snapshots' subscriptions
        self._id_list: tuple[str, ...] | None = None  # this step's vehicle ids
        self._controlled = False
        self.truth_range_m = math.inf  # snapshots hold the vehicles this near the ego [m]

    # ------------------------------------------------------------------ lifecycle

    def command(self) -> list[str]:
        """The SUMO command line this session starts (its program: `SumoBackend.binary`)."""
        return sumo_command(
            self.backend,
            self.scenario.sumocfg,
            self.step_s,
            self.seed,
            self._warnings,
            self._extra_args,
        )

    def start(self) -> SumoSession:
        in_process = self.backend.kind == "libsumo"
        if in_process and SumoSession._active is not None:
            raise RuntimeError(
                f"a SUMO session ({SumoSession._active.scenario.name}) is already running "
                f"in this process; libsumo allows one simulation per process: close it "
                f"first or run this one in another process"
            )
        self._frame = self.scenario.frame()
        self._truth = TruthReader(self._frame, self.scenario.ego_id)
        self._id_list = None
        fd, error_log = tempfile.mkstemp(prefix="raqmdp-sumo-", suffix=".log")
        os.close(fd)
        if in_process:
            SumoSession._active = self
        try:
            self._lib = self._connect(self.command() + ["--error-log", error_log])
        except Exception as exc:
            if SumoSession._active is self:
                SumoSession._active = None
            detail = Path(error_log).read_text(errors="replace").strip()
            message = " ".join(str(exc).split())
            if detail and detail not in message:
                message += f"; SUMO's log: {' '.join(detail.split())}"
            what = (
                "SUMO could not load the scenario"
                if in_process
                else f"{Path(self.backend.binary()).name} did not start or load the scenario"
            )
            raise ScenarioError(self.scenario.sumocfg, "sumo", f"{what}: {message}") from None
        finally:
            try:
                os.unlink(error_log)
            except OSError:
                pass
        logger.debug("started %s", " ".join(self.command()))
        return self

    def _connect(self, command: list[str]):
        """libsumo itself (one simulation per process), or this session's own TraCI
        connection (the traci module's current connection is left as it was)."""
        if self.backend.kind == "libsumo":
            import libsumo

            libsumo.start(command)
            return libsumo
        import traci

        label = f"raqmdp-{os.getpid()}-{next(_labels)}"
        said = io.StringIO()  # traci prints and warns about its retries: into the log
        try:
            with contextlib.redirect_stdout(said), warnings.catch_warnings(record=True) as seen:
                warnings.simplefilter("always")
                traci.start(
                    command,
                    label=label,
                    stdout=subprocess.DEVNULL,
                    doSwitch=False,
                    numRetries=TRACI_RETRIES,
                )
        finally:
            for line in [said.getvalue()] + [str(w.message) for w in seen]:
                if line.strip():
                    logger.debug("traci: %s", " ".join(line.split()))
        return traci.getConnection(label)

    def close(self) -> None:
        """Close the simulation; safe to call twice."""
        if self._lib is None:
            return
        try:
            self._lib.close()
        finally:
            self._lib = None
            if SumoSession._active is self:
                SumoSession._active = None

    def __enter__(self) -> SumoSession:
        return self.start()

    def __exit__(self, *exc_info) -> None:
        self.close()

    @property
    def running(self) -> bool:
        return self._lib is not None

    def _sim(self):
        if self._lib is None:
            raise RuntimeError("the SUMO session is not running (start it or use `with`)")
        return self._lib

    def sumo_version(self) -> str:
        """SUMO's version string, e.g. 'SUMO 1.28.0'."""
        return self._sim().getVersion()[1]

    # ------------------------------------------------------------------ time

    def step(self) -> None:
        """Advance the simulation by one step of `step_s` seconds."""
        self._id_list = None
        self._sim().simulationStep()

    def _ids(self) -> tuple[str, ...]:
        """SUMO's vehicle ids of the current step (read once per step)."""
        if self._id_list is None:
            self._id_list = self._sim().vehicle.getIDList()
        return self._id_list

    def vehicle_count(self) -> int:
        """How many vehicles are in the simulation now (the ego included)."""
        return len(self._ids())

    @property
    def time_s(self) -> float:
        return self._sim().simulation.getTime()

    # ------------------------------------------------------------------ ego

    def ego_present(self) -> bool:
        return self.scenario.ego_id in self._ids()

    def take_control_of_ego(self) -> None:
        """Switch off SUMO's own driving of the ego; it holds its speed until commanded."""
        vehicle = self._sim().vehicle
        ego = self._require_ego()
        vehicle.setSpeedMode(ego, EGO_SPEED_MODE)
        vehicle.setLaneChangeMode(ego, EGO_LANE_CHANGE_MODE)
        vehicle.setSpeed(ego, vehicle.getSpeed(ego))
        self._controlled = True

    def let_sumo_drive_ego(self, idm) -> None:
        """Leave the ego to SUMO's own models (the `sumo` reference planner): its vType's
        car-following model (IDM in the scenarios) with the limits of `idm`
        (raqmdp.params.IDMParams, the paper's Table 1: accel a_max, decel b_safe,
        emergencyDecel b_max, maxSpeed v_desired) and its lane-change model (LC2013) in
        SUMO's default speed mode (31) and lane-change mode (1621). SUMO's driver sees
        the truth, not the sensor model."""
        sim = self._sim()
        vehicle, vtypes = sim.vehicle, sim.vehicletype
        ego = self._require_ego()
        # SUMO's IDM caches 2 sqrt(accel decel) when its vType is built, so setting the
        # limits on the ego's own type would leave the gap term of the wide limits: set
        # them on a copy, then build the ego's type as a copy of that copy.
        draft, final = f"{SUMO_EGO_TYPE}-draft", SUMO_EGO_TYPE
        vtypes.copy(vehicle.getTypeID(ego), draft)
        vtypes.setAccel(draft, idm.a_max_mps2)
        vtypes.setDecel(draft, idm.b_safe_mps2)
        vtypes.setEmergencyDecel(draft, idm.b_max_mps2)
        vtypes.setMaxSpeed(draft, idm.v_desired_mps)
        vtypes.copy(draft, final)
        vehicle.setType(ego, final)
        vehicle.setSpeedMode(ego, SUMO_SPEED_MODE)
        vehicle.setLaneChangeMode(ego, SUMO_LANE_CHANGE_MODE)
        self._controlled = False

    def apply_ego_acceleration(self, accel_mps2: float) -> float:
        """Command v_next = max(0, v + a * step_s) for the next step; returns v_next [m/s].

        With speed mode 32, setSpeed makes SUMO's speed after the step exactly v_next.
        """
        if not self._controlled:
            raise RuntimeError("call take_control_of_ego() before commanding the ego")
        if not math.isfinite(accel_mps2):
            raise ValueError(f"accel_mps2 = {accel_mps2!r}: must be finite")
        vehicle = self._sim().vehicle
        ego = self._require_ego()
        speed = max(0.0, vehicle.getSpeed(ego) + accel_mps2 * self.step_s)
        vehicle.setSpeed(ego, speed)
        return speed

    @property
    def frame(self) -> RouteFrame:
        """The road frame of the ego's route (raqmdp.cosim.roadframe)."""
        if self._frame is None:
            raise RuntimeError("the SUMO session is not running (start it or use `with`)")
        return self._frame

    def road(self):
        """The planner's `raqmdp.tree.road.Road` of this network (lanes, their extents, merge)."""
        if self._frame is None:
            raise RuntimeError("the SUMO session is not running (start it or use `with`)")
        return self._frame.road()

    def change_ego_lane(self, road_lane: int, hold_s: float) -> None:
        """Start the ego's change into main-road lane `road_lane` now.

        SUMO moves it over continuously in `--lanechange.duration` seconds (the session's
        caller sets it; lane-change mode 0: SUMO neither vetoes nor adds a change, so the
        planner alone is responsible), and keeps the request for hold_s seconds.
        """
        if not self._controlled:
            raise RuntimeError("call take_control_of_ego() before commanding the ego")
        ego = self._require_ego()
        vehicle = self._sim().vehicle
        edge = vehicle.getRoadID(ego)
        index = self.frame.edge_lane_index(edge, int(road_lane))
        if not edge.startswith(":"):
            lanes = self._sim().edge.getLaneNumber(edge)
            if not 0 <= index < lanes:
                raise ValueError(
                    f"road lane {road_lane}: the ego's edge {edge!r} has road "
                    f"lanes {road_lane - index}..{road_lane - index + lanes - 1}"
                )
        vehicle.changeLane(ego, index, float(hold_s))

    def _require_ego(self) -> str:
        ego = self.scenario.ego_id
        if not self.ego_present():
            raise EgoNotPresent(
                f"the ego {ego!r} is not in the simulation at t = "
                f"{self.time_s:.2f} s (not departed yet, or arrived)"
            )
        return ego

    # ------------------------------------------------------------------ world

    def snapshot(self, *, getters: bool = False) -> WorldSnapshot:
        """Ground truth of the current step in the road frame (raqmdp.world): the ego and
        every other vehicle within `truth_range_m` of it (straight-line distance; inf:
        all). Positions are distances along the ego's route (raqmdp.cosim.roadframe);
        x_m, y_m, angle_deg and width_m keep SUMO's world geometry for the sensor. Read
        through variable subscriptions (raqmdp.cosim.truth); getters=True reads the same
        snapshot through the per-vehicle getters (the reference the tests compare)."""
        sim = self._sim()
        ids = self._ids()
        if self.scenario.ego_id not in ids:
            raise EgoNotPresent(
                f"the ego {self.scenario.ego_id!r} is not in the simulation "
                f"at t = {self.time_s:.2f} s"
            )
        truth = self._truth
        assert truth is not None  # set by start(), as the session runs (_sim() above)
        read = truth.read_by_getters if getters else truth.read
        return read(sim.vehicle, ids, sim.simulation.getTime(), self.truth_range_m)

    # ------------------------------------------------------------------ view (sumo-gui)

    def gui_follow(self, vehicle_id: str, zoom: float) -> None:
        """sumo-gui's view tracks `vehicle_id` at `zoom` (GUI backends only)."""
        gui = self._sim().gui
        gui.trackVehicle(GUI_VIEW, vehicle_id)
        gui.setZoom(GUI_VIEW, float(zoom))

    def gui_highlight(self, vehicle_id: str, rgba: tuple[int, int, int, int]) -> None:
        """A ring around `vehicle_id` in sumo-gui (no effect on the simulation)."""
        self._sim().vehicle.highlight(vehicle_id, rgba)

    def gui_marker(
        self, marker_id: str, x_m: float, y_m: float, rgba: tuple[int, int, int, int]
    ) -> None:
        """A point of interest at (x_m, y_m) in SUMO's world frame, added or moved."""
        poi = self._sim().poi
        if marker_id in poi.getIDList():
            poi.setPosition(marker_id, x_m, y_m)
        else:
            poi.add(marker_id, x_m, y_m, rgba, "phantom", 10, "", 4.0, 4.0)

    def gui_remove_marker(self, marker_id: str) -> None:
        """Remove a point of interest `gui_marker` added (if it is there)."""
        poi = self._sim().poi
        if marker_id in poi.getIDList():
            poi.remove(marker_id)

    def gui_screenshot(self, path: str | Path) -> None:
        """Save sumo-gui's view to `path` (written when the next step is drawn)."""
        self._sim().gui.screenshot(GUI_VIEW, str(path))

    def colliding_with_ego(self) -> list[str]:
        """Ids of the vehicles the ego collided with during the last step."""
        ego = self.scenario.ego_id
        out = []
        for collision in self._sim().simulation.getCollisions():
            if collision.collider == ego:
                out.append(collision.victim)
            elif collision.victim == ego:
                out.append(collision.collider)
        return out
