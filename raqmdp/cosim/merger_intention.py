"""The merging vehicle's intention in the co-simulation (docs/intention.md).

A scenario with an `[intention]` table in its scenario.toml (sumo_scenarios/
highway-ramp-yield) names the merging vehicle and two of its route file's vehicle types:
one that ignores the right of way at the merge junction (it goes) and one that gives way
(it yields). Per episode the merger yields iff u < yield_share, with u ~ U(0, 1) drawn from
the episode seed's own stream `INTENTION_STREAM` (nothing else draws from it): the choice
is seeded, and seed-matched across shares (the yielders at share 0.3 are a subset of those
at 0.7, and every other stream of the episode is the same).

The type is applied in a copy of the route file with the merger's `type` attribute set,
written to the raqmdp cache keyed by its content (`raqmdp.cosim.variants`): the user's
folder is never written, SUMO loads the vehicle with its type from the start (no type
switch at depart that SUMO would see as a different vehicle), and the copy can be opened
in sumo-gui as it is. There are only two copies per scenario.

`IntentionRuntime` is the episode's glue: it feeds the tracks to perception's estimate
(`raqmdp.perception.intention_filter`) every frame and crosses the planner's belief with the
intention variable at each decision (`raqmdp.planning.intention`).
"""

from __future__ import annotations

import dataclasses
import tomllib
import xml.etree.ElementTree as ET
from dataclasses import dataclass

import numpy as np

from ..perception import SensorParams
from ..perception.intention_filter import IntentionEstimator, IntentionModel
from ..planning.belief import Belief
from ..planning.intention import (
    INTENTION_COLUMNS,
    INTENTION_MODES,
    intention_probability,
    with_intention,
)
from ..rules import Rule, check_fields, ruled
from .scenario import SCENARIO_FILE, Scenario, ScenarioError, parse_xml
from .variants import with_route_file

INTENTION_STREAM = 3  # SeedSequence(seed) child index: 0 perception, 1 planner, 2 SUMO


@dataclass(frozen=True)
class IntentionSpec:
    """A scenario's [intention] table: which vehicle, its two types, the default share."""

    vehicle: str
    go_type: str
    yield_type: str
    yield_share: float


@dataclass(frozen=True)
class IntentionConfig:
    """The episode's intention settings (config keys intention, yield_share,
    intention_prior).

    mode: "none" (no planner models the intention: the merger always goes, as before) or
        "estimate" (RA-QMDP crosses its belief with p(yield) from the estimate; MCTS-Noisy
        takes the most likely intention, MCTS-Genie the true one).
    yield_share: share of seeds in which the merger yields; None: the scenario's default.
    prior: p(yield) of the estimate before any observation (the planner does not know the
        share: 0.5 by default).
    """

    mode: str = ruled(
        "none",
        Rule(
            "choice",
            choices=INTENTION_MODES,
            help="the merging vehicle's intention in the belief: none (it always goes) or "
            "estimate (p(yield) from perception; docs/intention.md)",
        ),
    )
    yield_share: float | None = ruled(
        None,
        Rule(
            "float",
            0,
            1,
            unset=None,
            help="share of seeds in which the merging vehicle yields, seed-matched across shares",
        ),
    )
    prior: float = ruled(  # open: a prior of 0 or 1 could never change
        0.5,
        Rule("float", 0, 1, low_open=True, high_open=True, help="the estimate's prior p(yield)"),
    )

    def __post_init__(self) -> None:
        check_fields(self)


def read_intention(scenario: Scenario) -> IntentionSpec | None:
    """The scenario's [intention] table, checked against its route files; None without."""
    path = scenario.folder / SCENARIO_FILE
    with open(path, "rb") as f:
        table = tomllib.load(f).get("intention")
    if table is None:
        return None
    if not isinstance(table, dict):
        raise ScenarioError(path, "intention", "must be a table [intention]")
    allowed = {"vehicle", "go_type", "yield_type", "yield_share"}
    for key in table:
        if key not in allowed:
            raise ScenarioError(
                path, f"intention.{key}", f"unknown field; allowed: {sorted(allowed)}"
            )
    values = {}
    for key in ("vehicle", "go_type", "yield_type"):
        value = table.get(key)
        if not isinstance(value, str) or not value:
            raise ScenarioError(path, f"intention.{key}", f"{value!r}: must be a non-empty string")
        values[key] = value
    share = table.get("yield_share", 0.5)
    if isinstance(share, bool) or not isinstance(share, (int, float)) or not 0.0 <= share <= 1.0:
        raise ScenarioError(path, "intention.yield_share", f"{share!r}: must be a number in [0, 1]")
    types, vehicles = set(), set()
    for route in scenario.routes:
        root = parse_xml(route)
        types |= {e.get("id") for e in root.iter("vType")}
        vehicles |= {e.get("id") for e in root.iter("vehicle")}
    if values["vehicle"] not in vehicles:
        raise ScenarioError(
            path, "intention.vehicle", f"no vehicle {values['vehicle']!r} in the route files"
        )
    for key in ("go_type", "yield_type"):
        if values[key] not in types:
            raise ScenarioError(
                path,
                f"intention.{key}",
                f"no vType {values[key]!r} in the "
                f"route files; known: {sorted(t for t in types if t)}",
            )
    return IntentionSpec(values["vehicle"], values["go_type"], values["yield_type"], float(share))


def yield_draw(seed: int) -> float:
    """u ~ U(0, 1) of the episode with this seed, from its own stream INTENTION_STREAM."""
    seq = np.random.SeedSequence(seed, spawn_key=(INTENTION_STREAM,))
    return float(np.random.Generator(np.random.PCG64(seq)).random())


def merger_yields(seed: int, share: float) -> bool:
    """True iff the merger yields in this episode: u(seed) < share."""
    if not (isinstance(share, (int, float)) and 0.0 <= share <= 1.0):
        raise ValueError(f"yield_share = {share!r}: must be a number in [0, 1]")
    return yield_draw(seed) < share


def with_vehicle_type(scenario: Scenario, vehicle_id: str, type_id: str) -> Scenario:
    """The scenario with one vehicle's type set, in a cached copy of its route file."""
    for path in scenario.routes:
        root = parse_xml(path)
        tree = ET.ElementTree(root)
        element = next((e for e in root.iter("vehicle") if e.get("id") == vehicle_id), None)
        if element is None:
            continue
        if element.get("type") == type_id:
            return scenario
        element.set("type", type_id)
        return with_route_file(scenario, path, tree, "variants")
    raise ScenarioError(
        scenario.routes[0] if scenario.routes else scenario.sumocfg,
        "vehicle.id",
        f"no vehicle {vehicle_id!r} in the route files",
    )


PROBE_TIMES_S = (1.0, 2.0, 3.0)  # the row records p(yield) this long after the start [s]


class IntentionRuntime:
    """One episode's intention: the truth, the estimate, the belief crossing.

    Built by `setup`. On a scenario without a merging vehicle it does nothing; on one
    without an [intention] table the merger always goes (truth False) and the estimate
    still runs (and is recorded).
    """

    def __init__(
        self,
        config: IntentionConfig,
        merging_id: str | None,
        merge_x_m: float | None,
        yields: bool | None,
        sensor: SensorParams | None = None,
        model: IntentionModel = IntentionModel(),
    ):
        self.config = config
        self.merging_id = merging_id
        self.merge_x_m = merge_x_m
        self.yields = yields  # the truth (the merger's vType); None: no merger
        self.estimator = (
            IntentionEstimator(merge_x_m, config.prior, model, sensor)
            if merging_id is not None and merge_x_m is not None
            else None
        )
        self.probes: dict[float, float] = {}
        self._start_s: float | None = None
        self.mv_merge_s: float | None = None
        self.ev_merge_s: float | None = None

    @classmethod
    def setup(
        cls, scenario: Scenario, seed: int, config: IntentionConfig
    ) -> tuple[Scenario, "IntentionRuntime"]:
        """(the scenario with the merger's type of this seed, the runtime)."""
        spec = read_intention(scenario)
        merging = scenario.object_with_role("merging-vehicle")
        merge_x = scenario.merge.x_m if scenario.merge else None
        sensor = SensorParams(**scenario.sensor)
        if spec is None:
            if config.yield_share is not None:
                raise ValueError(
                    f"yield_share = {config.yield_share!r}: scenario "
                    f"{scenario.name!r} has no [intention] table in its "
                    f"{SCENARIO_FILE}; leave yield_share out"
                )
            return scenario, cls(
                config,
                merging.id if merging else None,
                merge_x,
                None if merging is None else False,
                sensor,
            )
        share = spec.yield_share if config.yield_share is None else config.yield_share
        yields = merger_yields(seed, share)
        scenario = with_vehicle_type(
            scenario, spec.vehicle, spec.yield_type if yields else spec.go_type
        )
        return scenario, cls(
            dataclasses.replace(config, yield_share=share), spec.vehicle, merge_x, yields, sensor
        )

    def observe(self, time_s: float, ego_position_m: float, ego_speed_mps: float, tracks) -> None:
        """One frame's tracks (every frame, before the decision)."""
        if self.estimator is None:
            return
        if self._start_s is None:
            self._start_s = time_s
        track = next((t for t in tracks if t.id == self.merging_id), None)
        if track is not None:
            self.estimator.update(time_s, track, ego_position_m, ego_speed_mps)
        for probe in PROBE_TIMES_S:
            if probe not in self.probes and time_s - self._start_s >= probe - 1e-9:
                self.probes[probe] = self.estimator.p_yield

    def cross(self, belief: Belief, belief_name: str) -> Belief:
        """The planner's belief with the intention variable (unchanged in mode none)."""
        if self.config.mode == "none" or self.estimator is None:
            return belief
        p = intention_probability(belief_name, self.estimator.p_yield, self.yields)
        assert self.merging_id is not None  # an estimator needs the merging vehicle
        return with_intention(belief, self.merging_id, p)

    def on_step(self, world) -> None:
        """Note when the EV and the merger pass the merge point (the outcome)."""
        if self.merge_x_m is None or self.merging_id is None:
            return
        if self.ev_merge_s is None and world.ego.position_m >= self.merge_x_m:
            self.ev_merge_s = world.time_s
        mv = world.other(self.merging_id)
        if mv is not None and self.mv_merge_s is None and mv.position_m >= self.merge_x_m:
            self.mv_merge_s = world.time_s

    def columns(self) -> dict:
        """The row's intention columns (none without a merging vehicle): mv_yields (the
        truth), mv_merged_behind (the MV passed the merge point after the EV, or never
        while the EV did), p_yield_<t>s (the estimate t s after the start)."""
        if self.merging_id is None:
            return {}
        behind = None
        if self.ev_merge_s is not None:
            behind = self.mv_merge_s is None or self.mv_merge_s > self.ev_merge_s
        elif self.mv_merge_s is not None:
            behind = False
        values = (self.yields, behind, *(self.probes.get(t) for t in PROBE_TIMES_S))
        return dict(zip(INTENTION_COLUMNS, values))
