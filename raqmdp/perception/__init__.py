"""Perception: the sensor model and the tracker between the world and the planner.

`Perception(params, rng, objects_of_interest).observe(world)` is called every 20 Hz frame
and returns the tracks the behavior and motion planners see; they never see the world
snapshot. Every vehicle goes through detection (range), field of view and noise (the
scenario's declared objects of interest on the perception stream, the others on streams of
their own: raqmdp.perception.sensor); `exact_others=True` passes the others through exactly. \
numpy/scipy
only: this layer never imports libsumo. See docs/sensor_model.md.
"""

from __future__ import annotations

import numpy as np

from ..world import WorldSnapshot
from .occlusion import known_blockers, lane_hidden_from_m
from .sensor import (
    EPISODE_STREAMS,
    PERCEPTION_STREAM,
    PLANNER_STREAM,
    Detection,
    Sensor,
    SensorParams,
    SpeedNoise,
    detection_probability,
    episode_seed_sequences,
    paper_realization_seed,
    perception_rng,
)
from .tracker import SpeedFilter, Track, Tracker, TrackerParams

__all__ = [
    "EPISODE_STREAMS",
    "PERCEPTION_STREAM",
    "PLANNER_STREAM",
    "Detection",
    "Perception",
    "Sensor",
    "SensorParams",
    "SpeedFilter",
    "SpeedNoise",
    "Track",
    "Tracker",
    "TrackerParams",
    "detection_probability",
    "episode_seed_sequences",
    "paper_realization_seed",
    "perception_rng",
]


class Perception:
    """Sensor + tracker of one episode.

    params: the sensor model. rng: the perception stream, `perception_rng(seed)`.
    objects_of_interest: the scenario's declared objects; None means every other vehicle.
    tracker_params: speed-filter tuning (default TrackerParams()).
    exact_others: measure the vehicles that are not declared exactly (`Sensor`).
    occluders: the scenario's occluder segments [m, 4] (x0, y0, x1, y1) in SUMO's world
        frame (raqmdp.cosim.occluders), for `SensorParams.line_of_sight`.
    """

    def __init__(
        self,
        params: SensorParams,
        rng: np.random.Generator,
        objects_of_interest: set[str] | frozenset[str] | None = None,
        tracker_params: TrackerParams | None = None,
        exact_others: bool = False,
        occluders: np.ndarray | None = None,
    ):
        self.params = params
        self.sensor = Sensor(params, rng, objects_of_interest, exact_others, occluders)
        self.tracker = Tracker(params, tracker_params or TrackerParams())

    def observe(self, world: WorldSnapshot) -> tuple[Track, ...]:
        """One frame: detect, measure, track. Tracks sorted by id."""
        detections = self.sensor.measure(world)
        present = self.sensor.tracked_ids()  # the snapshot's vehicles `tracking` holds for
        return self.tracker.update(world.time_s, detections, present)

    def lane_hidden_from_m(self, lane_xy: np.ndarray, lane_s: np.ndarray) -> np.ndarray:
        """Per lane, the first road coordinate s of its centre line that the sensor could
        not see in the last frame (inf: all seen), `occlusion.lane_hidden_from_m` against
        the occluders and the outlines of the vehicles it saw (a hidden vehicle's truth
        never enters). lane_xy: [L, P, 2] world x, y ahead of the EV; lane_s: [L, P].
        Needs `SensorParams.line_of_sight` and one observed frame."""
        sight = self.sensor.sight
        if sight is None:
            raise ValueError("lane_hidden_from_m needs line_of_sight on and an observed frame")
        blockers = known_blockers(sight, self.sensor.occluders, self.params.min_visible_share)
        return lane_hidden_from_m(sight.sensor_xy, blockers, lane_xy, lane_s)

    def detected(self, vehicle_id: str) -> bool:
        """True once the object has been detected (pass-through vehicles: while present)."""
        return self.sensor.detected(vehicle_id)

    def undetected_objects_of_interest(self) -> tuple[str, ...]:
        return self.sensor.undetected_objects_of_interest()

    def standardized_bias_draws(self, vehicle_id: str) -> np.ndarray:
        """u_t = b_t / sigma_b(age_t) of every speed measurement of this object so far, [n]."""
        return self.sensor.standardized_bias_draws(vehicle_id)
