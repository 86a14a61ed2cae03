"""The one libsumo simulation of a process, as a context manager.

This is the only module that imports libsumo (inside `SumoSession.start`, so importing
raqmdp never needs it). libsumo runs one simulation per process: a second session started
while one is running is refused with RuntimeError rather than silently replacing it.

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

import logging
import math
import os
import tempfile
from pathlib import Path
from typing import ClassVar

from ..world import IN_LANE, NEVER_IN_LANE, VehicleTruth, WorldSnapshot
from .roadframe import RoadFrame
from .scenario import Scenario, ScenarioError

logger = logging.getLogger(__name__)

STEP_S = 0.05  # simulation step [s] (the motion planner's 20 Hz)
EGO_SPEED_MODE = 32  # every SUMO check off: the testbed alone sets the ego's speed
EGO_LANE_CHANGE_MODE = 0  # no lane change of SUMO's own for the ego


class EgoNotPresent(RuntimeError):
    """The ego is not in the simulation (not departed yet, or arrived)."""


class SumoSession:
    """Owns the process's libsumo simulation of one scenario; closes in `__exit__`.

    scenario: a validated `Scenario`; seed: SUMO's `--seed` (an explicit int);
    step_s: simulation step [s]; warnings: let SUMO print its warnings (collisions among
    them) to stderr; extra_args: further SUMO options, appended last.
    """

    _active: ClassVar[SumoSession | None] = None  # the running session of this process

    def __init__(self, scenario: Scenario, seed: int, *, step_s: float = STEP_S,
                 warnings: bool = False, extra_args: tuple[str, ...] = ()):
        if not isinstance(seed, int) or isinstance(seed, bool) or seed < 0:
            raise ValueError(f"seed = {seed!r}: must be an integer >= 0")
        if not (math.isfinite(step_s) and step_s > 0):
            raise ValueError(f"step_s = {step_s!r}: must be a finite number > 0")
        self.scenario = scenario
        self.seed = seed
        self.step_s = float(step_s)
        self._warnings = warnings
        self._extra_args = tuple(extra_args)
        self._lib = None
        self._frame: RoadFrame | None = None
        self._lengths: dict[str, float] = {}
        self._controlled = False

    # ------------------------------------------------------------------ lifecycle

    def command(self) -> list[str]:
        """The SUMO command line this session starts."""
        args = ["sumo", "-c", str(self.scenario.sumocfg),
                "--step-length", repr(self.step_s),
                "--seed", str(self.seed),
                "--begin", "0",
                "--time-to-teleport", "-1",
                "--collision.action", "warn",
                "--collision.check-junctions", "true",
                "--no-step-log", "true",
                "--duration-log.disable", "true"]
        if not self._warnings:
            args += ["--no-warnings", "true"]
        return args + list(self._extra_args)

    def start(self) -> SumoSession:
        if SumoSession._active is not None:
            raise RuntimeError(
                f"a SUMO session ({SumoSession._active.scenario.name}) is already running "
                f"in this process; libsumo allows one simulation per process: close it "
                f"first or run this one in another process")
        import libsumo

        self._frame = RoadFrame.from_net(
            self.scenario.net,
            *((self.scenario.merge.x_m, self.scenario.merge.ramp_edges,
               self.scenario.merge.target_lane) if self.scenario.merge else ()))
        fd, error_log = tempfile.mkstemp(prefix="raqmdp-sumo-", suffix=".log")
        os.close(fd)
        SumoSession._active = self
        try:
            libsumo.start(self.command() + ["--error-log", error_log])
        except Exception as exc:
            SumoSession._active = None
            detail = Path(error_log).read_text(errors="replace").strip()
            message = " ".join(str(exc).split())
            if detail and detail not in message:
                message += f"; SUMO's log: {' '.join(detail.split())}"
            raise ScenarioError(self.scenario.sumocfg, "sumo",
                                f"SUMO could not load the scenario: {message}") from None
        finally:
            try:
                os.unlink(error_log)
            except OSError:
                pass
        self._lib = libsumo
        logger.debug("started %s", " ".join(self.command()))
        return self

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
        self._sim().simulationStep()

    @property
    def time_s(self) -> float:
        return self._sim().simulation.getTime()

    # ------------------------------------------------------------------ ego

    def ego_present(self) -> bool:
        return self.scenario.ego_id in self._sim().vehicle.getIDList()

    def take_control_of_ego(self) -> None:
        """Switch off SUMO's own driving of the ego; it holds its speed until commanded."""
        vehicle = self._sim().vehicle
        ego = self._require_ego()
        vehicle.setSpeedMode(ego, EGO_SPEED_MODE)
        vehicle.setLaneChangeMode(ego, EGO_LANE_CHANGE_MODE)
        vehicle.setSpeed(ego, vehicle.getSpeed(ego))
        self._controlled = True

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

    def _require_ego(self) -> str:
        ego = self.scenario.ego_id
        if not self.ego_present():
            raise EgoNotPresent(f"the ego {ego!r} is not in the simulation at t = "
                                f"{self.time_s:.2f} s (not departed yet, or arrived)")
        return ego

    # ------------------------------------------------------------------ world

    def snapshot(self) -> WorldSnapshot:
        """Ground truth of the current step in the road frame (raqmdp.world)."""
        sim = self._sim()
        vehicle = sim.vehicle
        frame = self._frame
        ego_id = self.scenario.ego_id
        ids = vehicle.getIDList()
        if ego_id not in ids:
            raise EgoNotPresent(f"the ego {ego_id!r} is not in the simulation at t = "
                                f"{self.time_s:.2f} s")
        ego_lane = vehicle.getLaneID(ego_id)
        ego_road_lane = frame.road_lane(ego_lane)
        merges_into_ego_lane = (frame.merge_x_m is not None
                                and ego_road_lane == frame.target_lane)
        ego = None
        others = []
        for vid in ids:
            lane = vehicle.getLaneID(vid)
            road_lane = frame.road_lane(lane)
            if vid == ego_id:
                lane_from = IN_LANE
            elif road_lane is None:  # on the ramp, before the target lane
                lane_from = frame.merge_x_m if merges_into_ego_lane else NEVER_IN_LANE
            elif ego_road_lane is None:  # the ego itself on the ramp
                lane_from = IN_LANE if lane == ego_lane else NEVER_IN_LANE
            else:
                lane_from = IN_LANE if road_lane == ego_road_lane else NEVER_IN_LANE
            length = self._lengths.get(vid)
            if length is None:
                length = self._lengths[vid] = vehicle.getLength(vid)
            truth = VehicleTruth(
                id=vid,
                position_m=frame.position_m(lane, vehicle.getLanePosition(vid),
                                            vehicle.getPosition(vid)[0]),
                speed_mps=vehicle.getSpeed(vid),
                accel_mps2=vehicle.getAcceleration(vid),
                length_m=length,
                lane_index=vehicle.getLaneIndex(vid),
                edge_id=vehicle.getRoadID(vid),
                lane_from_m=lane_from)
            if vid == ego_id:
                ego = truth
            else:
                others.append(truth)
        return WorldSnapshot(time_s=sim.simulation.getTime(), ego=ego, others=tuple(others))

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
