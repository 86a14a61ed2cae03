"""Sensor model: range-limited detection, field of view, noisy speed and position.

Detection (paper section 4.1): every frame (20 Hz) an object of interest not yet detected
is detected with probability p(d) = 1 / (1 + exp((d - d50) / k)), d the gap from the EV's
front bumper to the object's rear, d50 = R - k ln 9 so that p(R) = 0.1: R is the paper's
sensor range, "the distance at which the probability of detecting a stationary object is
10%". Once detected an object stays detected (lock-on) and is measured every frame in
which it is in the field of view.

Field of view (paper section 4.2): an object whose road coordinate (front bumper) is below
`visible_from_m` is hidden (trees or elevation along a ramp): neither detected nor measured.
Line of sight (`line_of_sight`, off by default): in the world frame, an object is also hidden
in a frame in which less than `min_visible_share` of its outline's angular width is seen
from the sensor's mount point past the other vehicles' outlines and the scenario's
occluders (raqmdp.perception.occlusion). Off, no geometry is read and nothing changes.

Measurement: position z_x = x + N(0, position_noise_m^2); speed z_v = v + b + w with
w ~ N(0, sigma_w^2) white and b_t = sigma_b(age_t) u_t a bias whose std depends on the
track age (time since the object's first measurement; paper section 4.2: the noise "is
high initially and decreases gradually as MV is tracked for a longer time"):

    sigma_b(age) = sigma_inf + (sigma_0 - sigma_inf) exp(-age / T),

and u the standardized bias, a stationary first-order Gauss-Markov (AR(1)) process,
u_0 ~ N(0, 1) at first detection, u_t = phi u_{t-1} + sqrt(1 - phi^2) e_t,
phi = exp(-dt / tau). T = inf (the default) is a constant sigma_b = sigma_0. The
standardized u is drawn whatever the stds are (b = sigma_b(age) u), so a noise
realization is a property of the seed alone.

Randomness: `perception_rng(seed)` is the perception stream of an episode. `Sensor` spawns
two children from it: [detection, noise]; the n-th object of interest to be detected (in
order of first detection; objects detected in the same frame in order of id) measures
with the n-th child spawned from the noise stream. Each measurement draws, in this order,
e (bias innovation), the white-noise normal, the position-noise normal, always all three.
Every other vehicle goes through the same model with streams of its own: a pair
(detection, noise) spawned from a third child of the perception stream with the CRC-32 of
its id as spawn key, so the declared objects draw exactly as they did when the other
vehicles were passed through exactly (`Sensor(exact_others=True)`, still available), and a
vehicle's draws do not depend on which other vehicles exist.
"""

from __future__ import annotations

import math
import zlib
from dataclasses import dataclass

import numpy as np
from scipy.special import expit

from ..world import VehicleTruth, WorldSnapshot
from .frozen import record_maker
from .occlusion import Sight, snapshot_sight
from .sensor_params import SensorParams  # its rules: raqmdp.perception.sensor_params
from .speed_noise import SpeedNoise

EPISODE_STREAMS = 3  # numpy.random.SeedSequence(seed).spawn(EPISODE_STREAMS)
PERCEPTION_STREAM = 0  # index of the perception stream (detection + sensor noise)
PLANNER_STREAM = 1  # index of the planner stream (epsilon-greedy draws)
# index 2 is reserved (e.g. scenario randomisation); SUMO gets its own --seed.


def detection_probability(distance_m, params: SensorParams):
    """Per-frame probability p(d) of detecting an object at gap d (vectorised).

    p(d) = 1 / (1 + exp((d - d50) / k)), d50 = R - k ln 9: p(R) = 0.1, p -> 1 as d -> -inf,
    p -> 0 as d -> inf, strictly decreasing. R = inf gives 1 everywhere.
    distance_m: float or array [m]; returns a float or an array of the same shape.
    """
    d = np.asarray(distance_m, dtype=np.float64)
    if math.isinf(params.range_m):
        p = np.ones_like(d)
    else:
        p = expit(-(d - params.d50_m) / params.detection_width_m)
    return float(p) if p.ndim == 0 else p


def _probability(gap_m: float, params: SensorParams) -> float:
    """`detection_probability` of one finite-range gap, without the array round trip:
    the same double operations and the same expit."""
    return float(expit(-(gap_m - params.d50_m) / params.detection_width_m))


def episode_seed_sequences(seed: int) -> list[np.random.SeedSequence]:
    """The episode's independent streams: SeedSequence(seed).spawn(EPISODE_STREAMS)."""
    return np.random.SeedSequence(seed).spawn(EPISODE_STREAMS)


def perception_rng(seed: int) -> np.random.Generator:
    """The perception Generator of the episode with this seed (stream PERCEPTION_STREAM)."""
    return np.random.Generator(np.random.PCG64(episode_seed_sequences(seed)[PERCEPTION_STREAM]))


def _child_generator(rng: np.random.Generator) -> np.random.Generator:
    return rng.spawn(1)[0]


def paper_realization_seed(
    params: SensorParams,
    n_draws: int = 20,
    threshold: float = -0.4,
    start_seed: int = 0,
    max_seed: int = 10_000,
) -> int:
    """First seed in [start_seed, max_seed) whose first object of interest's first `n_draws`
    standardized speed-bias draws u_t = b_t / sigma_b(age_t) average `threshold` or less.

    The paper's experiment 2 shows "a realization of the noise under which initial
    measurements of MV velocity are lower than its actual value": with the defaults, the
    first second (20 frames) of bias is on average 0.4 sigma_b or more below zero (the
    decay of sigma_b with the track age does not enter: u is standardized). Uses the
    sensor's stream derivation (perception_rng -> noise child -> first object's child) with
    the frame spacing of `params`, so it holds for an MV measured every frame from its
    first detection on. Raises ValueError if no seed in the range qualifies.
    """
    if n_draws < 1:
        raise ValueError(f"paper_realization_seed: n_draws = {n_draws!r}: must be >= 1")
    for seed in range(start_seed, max_seed):
        _, noise_rng = perception_rng(seed).spawn(2)
        stream = SpeedNoise(_child_generator(noise_rng), params.speed_bias_corr_s)
        for _ in range(n_draws):
            stream.draw(params.frame_s)
        if float(np.mean(stream.standardized_bias)) <= threshold:
            return seed
    raise ValueError(
        f"paper_realization_seed: no seed in [{start_seed}, {max_seed}) has "
        f"its first {n_draws} standardized bias draws average <= {threshold}"
    )


@dataclass(frozen=True)
class Detection:
    """One measurement of one object in one frame (road frame, SI units).

    exact: True for pass-through vehicles (not objects of interest): the values are exact.
    """

    id: str
    time_s: float  # [s]
    position_m: float  # measured front bumper road coordinate [m]
    speed_mps: float  # measured longitudinal speed [m/s]
    length_m: float  # [m]
    lane_from_m: float  # map knowledge: see raqmdp.world [m]
    exact: bool = False
    lane: int = 0  # main-road lane it is on or merges into (raqmdp.world.road_lane)
    road_from_m: float | None = None  # from where it is on that lane (None: lane_from_m) [m]


_detection = record_maker(Detection)  # Detection(*values) without the frozen __init__


def _by_id(vehicle: VehicleTruth) -> str:
    return vehicle.id


NEGLIGIBLE_WIDTHS = 21.0  # expit(-21) < 1e-9: a vehicle this many k beyond d50 is not drawn


class Sensor:
    """Detection, field of view and noise for one episode (state: who is detected, noise).

    objects_of_interest: the scenario's declared objects; None means every other vehicle.
    exact_others: False (default): every vehicle goes through the sensor model; the
        declared objects draw from the perception stream in id order as they always did
        (so experiments 1 and 2 keep their draws), every other vehicle from a stream of
        its own (the episode's seed and the vehicle id: its draws do not depend on who
        else is on the road). True: the other vehicles are measured exactly at any range
        (the behaviour before the sensor model covered all traffic).
    occluders: the scenario's occluder segments [m, 4] (x0, y0, x1, y1), world frame;
        used with `SensorParams.line_of_sight` only.
    """

    def __init__(
        self,
        params: SensorParams,
        rng: np.random.Generator,
        objects_of_interest: set[str] | frozenset[str] | None = None,
        exact_others: bool = False,
        occluders: np.ndarray | None = None,
    ):
        self.params = params
        self.occluders = (
            np.empty((0, 4))
            if occluders is None
            else np.ascontiguousarray(np.asarray(occluders, dtype=np.float64).reshape(-1, 4))
        )
        self.sight: Sight | None = None  # the last frame's line of sight (if on)
        self.visible_shares: dict[str, float] = {}  # id -> share, from `sight`
        self._detection_rng, self._noise_rng = rng.spawn(2)
        (self._others_seed,) = rng.spawn(1)  # spawned after: the first two are unchanged
        self._others_rngs: dict[str, tuple[np.random.Generator, np.random.Generator]] = {}
        self._exact_others = bool(exact_others)
        self._interest = None if objects_of_interest is None else frozenset(objects_of_interest)
        self._noise: dict[str, SpeedNoise] = {}  # id -> stream, insertion = detection order
        self._first_measured_s: dict[str, float] = {}  # age 0 of the bias std decay
        self._last_measured_s: dict[str, float] = {}
        self._last_ids: tuple[str, ...] = ()
        # sigma_b when it does not age (None: it does), read once instead of per draw
        self._bias_std = None if params.speed_noise_decays else params.speed_bias_std_mps

    def is_of_interest(self, vehicle_id: str) -> bool:
        return self._interest is None or vehicle_id in self._interest

    def is_modelled(self, vehicle_id: str) -> bool:
        """Whether the sensor model applies (detection, view, noise) to this vehicle."""
        return not self._exact_others or self.is_of_interest(vehicle_id)

    def _streams(self, vehicle_id: str) -> tuple[np.random.Generator, np.random.Generator]:
        """(detection, noise) generators of a vehicle: the shared perception streams for
        a declared object, a pair of its own (seeded by its id) for any other."""
        if self.is_of_interest(vehicle_id):
            return self._detection_rng, self._noise_rng
        pair = self._others_rngs.get(vehicle_id)
        if pair is None:
            base = self._others_seed.bit_generator.seed_seq
            assert isinstance(base, np.random.SeedSequence)  # rng.spawn's PCG64 has one
            seq = np.random.SeedSequence(
                base.entropy,
                spawn_key=tuple(base.spawn_key) + (zlib.crc32(vehicle_id.encode("utf-8")),),
            )
            det, noise = (np.random.Generator(np.random.PCG64(s)) for s in seq.spawn(2))
            pair = self._others_rngs[vehicle_id] = (det, noise)
        return pair

    def detected(self, vehicle_id: str) -> bool:
        """True once a modelled vehicle has been detected; an exactly measured one while
        it is in the last snapshot."""
        if self.is_modelled(vehicle_id):
            return vehicle_id in self._noise
        return vehicle_id in self._last_ids

    def undetected_objects_of_interest(self) -> tuple[str, ...]:
        """Ids of objects of interest not detected yet, sorted. With objects_of_interest
        None these are the vehicles of the last snapshot (for metrics, not the planner)."""
        pool = self._interest if self._interest is not None else self._last_ids
        return tuple(sorted(i for i in pool if i not in self._noise))

    def standardized_bias_draws(self, vehicle_id: str) -> np.ndarray:
        """u_t = b_t / sigma_b(age_t) of every measurement of this object so far, [n]."""
        stream = self._noise.get(vehicle_id)
        return np.array([] if stream is None else stream.standardized_bias)

    def visible(self, vehicle: VehicleTruth) -> bool:
        """In the field of view and, with line of sight, seen in the last measured frame."""
        if vehicle.position_m < self.params.visible_from_m:
            return False
        return (
            not self.params.line_of_sight
            or self.visible_shares.get(vehicle.id, 0.0) >= self.params.min_visible_share
        )

    def measure(self, world: WorldSnapshot) -> tuple[Detection, ...]:
        """Detections of this frame, sorted by id: the modelled vehicles that are detected
        and visible (noisy), and the exactly measured ones (`exact_others`). A detected
        vehicle beyond the tracking range is lost whether it is visible or not."""
        self._last_ids = tuple(v.id for v in world.others)
        if self.params.line_of_sight:
            self.sight = snapshot_sight(
                world, self.occluders, self.params.mount_x_m, self.params.mount_y_m
            )
            self.visible_shares = dict(zip(self.sight.ids, self.sight.shares.tolist()))
        out = []
        ego, noise, every_one = world.ego, self._noise, not self._exact_others
        ranged = not math.isinf(self.params.tracking_range_m)
        # `visible` without the call when only the field of view decides (no line of sight)
        sight, view_from = self.params.line_of_sight, self.params.visible_from_m
        for vehicle in sorted(world.others, key=_by_id):
            vid = vehicle.id
            if not (every_one or self.is_of_interest(vid)):  # not is_modelled: exact
                out.append(
                    _detection(
                        vid,
                        world.time_s,
                        vehicle.position_m,
                        vehicle.speed_mps,
                        vehicle.length_m,
                        vehicle.lane_from_m,
                        True,
                        vehicle.road_lane,
                        vehicle.road_from_m,
                    )
                )
                continue
            detected = vid in noise  # self.detected(vid) of a modelled vehicle
            if detected and ranged and not self._in_tracking_range(ego, vehicle):
                self._lose(vid)
                continue
            if not self.visible(vehicle) if sight else vehicle.position_m < view_from:
                continue
            if not detected and not self._detect(ego, vehicle):
                continue
            out.append(self._noisy(world.time_s, vehicle))
        return tuple(out)

    def tracked_ids(self) -> frozenset[str]:
        """The ids of the last snapshot's vehicles that `tracking` holds for."""
        if not self._exact_others:  # every vehicle modelled: tracking = detected
            noise = self._noise
            return frozenset(vid for vid in self._last_ids if vid in noise)
        return frozenset(vid for vid in self._last_ids if self.tracking(vid))

    def tracking(self, vehicle_id: str) -> bool:
        """Whether the vehicle is tracked now: measured exactly, or detected and not lost."""
        return not self.is_modelled(vehicle_id) or vehicle_id in self._noise

    def _in_tracking_range(self, ego: VehicleTruth, vehicle: VehicleTruth) -> bool:
        limit = self.params.tracking_range_m
        if math.isinf(limit):
            return True
        d = vehicle.position_m - ego.position_m
        gap = d - vehicle.length_m if d > 0 else -d - ego.length_m
        return gap <= limit

    def _lose(self, vehicle_id: str) -> None:
        """Out of tracking range: the track ends; a new detection starts a new one."""
        self._noise.pop(vehicle_id, None)
        self._first_measured_s.pop(vehicle_id, None)
        self._last_measured_s.pop(vehicle_id, None)

    def _detect(self, ego: VehicleTruth, vehicle: VehicleTruth) -> bool:
        gap_m = vehicle.position_m - vehicle.length_m - ego.position_m
        if not self._in_tracking_range(ego, vehicle):
            return False  # beyond the tracking range nothing is detected (no draw)
        declared = self.is_of_interest(vehicle.id)
        if (
            not declared
            and gap_m > self.params.d50_m + NEGLIGIBLE_WIDTHS * self.params.detection_width_m
        ):
            return False  # p < 1e-9: no draw from the vehicle's own stream
        detection_rng, noise_rng = self._streams(vehicle.id)
        if gap_m < 0 or math.isinf(self.params.range_m):
            hit = True  # overlapping or behind the EV, or unlimited range: no draw
        else:
            hit = detection_rng.random() < _probability(gap_m, self.params)
        if hit:
            self._noise[vehicle.id] = SpeedNoise(
                _child_generator(noise_rng), self.params.speed_bias_corr_s
            )
        return hit

    def _noisy(self, time_s: float, vehicle: VehicleTruth) -> Detection:
        p, vid = self.params, vehicle.id
        last_s = self._last_measured_s.get(vid)
        dt_s = p.frame_s if last_s is None else max(time_s - last_s, 0.0)
        self._last_measured_s[vid] = time_s
        age_s = time_s - self._first_measured_s.setdefault(vid, time_s)
        u, white, position = self._noise[vid].draw(dt_s)
        bias_std = self._bias_std if self._bias_std is not None else p.speed_bias_std_at(age_s)
        speed = vehicle.speed_mps + bias_std * u + p.speed_white_std_mps * white
        return _detection(
            vid,
            time_s,
            vehicle.position_m + p.position_noise_m * position,
            speed,
            vehicle.length_m,
            vehicle.lane_from_m,
            False,
            vehicle.road_lane,
            vehicle.road_from_m,
        )
