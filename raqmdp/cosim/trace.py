"""An episode's trace in long form: per step, per decision x action x sample, per vehicle.

`EpisodeTrace.steps` has one row per 20 Hz step (EV state, the action in force, the gap
the motion planner knew and the true one, the decision time on the step after a
decision); `decisions` one row per decision x action x belief sample (actions and samples
by name, the sample's weight, its tree's Q and root visits, the action's Q mean,
variance, score and whether it was chosen, and the cost of its first step per term,
cost_<term> of raqmdp.tree.costs.TERMS); `vehicles` one row per step x other vehicle
(its true position and speed, and the tracker's estimate with its speed std when it is
tracked). Iterating an `EpisodeTrace` gives its steps.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field


def _finite(x):
    return x if x is not None and math.isfinite(x) else None


@dataclass
class EpisodeTrace:
    steps: list = field(default_factory=list)
    decisions: list = field(default_factory=list)
    vehicles: list = field(default_factory=list)

    def __iter__(self):
        return iter(self.steps)

    def __len__(self) -> int:
        return len(self.steps)

    def __getitem__(self, index):
        return self.steps[index]

    def add_step(
        self, world, accel, action, gap, lead_speed, true_gap, decision, extra: dict | None = None
    ) -> None:
        ego = world.ego
        row = {
            "time_s": round(world.time_s, 3),
            "ev_position_m": ego.position_m,
            "ev_speed_mps": ego.speed_mps,
            "ev_accel_mps2": accel,
            "ev_lane": ego.road_lane,
            "action": action.label,
            "known_gap_m": _finite(gap),
            "known_lead_speed_mps": lead_speed if math.isfinite(gap) else None,
            "known_headway_s": gap / ego.speed_mps
            if math.isfinite(gap) and ego.speed_mps > 0.1
            else None,
            "true_gap_m": _finite(true_gap),
        }
        if decision is not None:
            row["decision_ms"] = round(decision.planning_ms, 3)
            row["samples"] = len(decision.samples)
        if extra:
            row.update(extra)
        self.steps.append(row)

    def add_decision(
        self, time_s: float, decision, labels: tuple[str, ...], step_costs=None
    ) -> None:
        """step_costs: float [S, A, terms] of `RAQMDPPlanner.first_step_costs`, shown as
        cost_<term> columns (the first step's cost per term), or None."""
        from ..tree.costs import TERMS

        index = self.decisions[-1]["decision"] + 1 if self.decisions else 0
        for a, label in enumerate(labels):
            common = {
                "time_s": round(time_s, 3),
                "decision": index,
                "action": label,
                "q_mean": _finite(float(decision.q_mean[a])),
                "q_var": _finite(float(decision.q_var[a])),
                "score": _finite(float(decision.score[a])),
                "chosen": a == decision.action_index,
            }
            if not decision.samples:
                self.decisions.append(
                    {**common, "sample": "", "weight": None, "q": None, "visits": None}
                )
            for i, sample in enumerate(decision.samples):
                row = {
                    **common,
                    "sample": sample.label or f"sample{i}",
                    "weight": float(decision.weights[i]),
                    "q": _finite(float(decision.q_samples[i, a])),
                    "visits": int(decision.visits[i, a]),
                }
                if step_costs is not None:
                    row.update(
                        {
                            f"cost_{t}": _finite(float(step_costs[i, a, k]))
                            for k, t in enumerate(TERMS)
                        }
                    )
                self.decisions.append(row)

    def add_vehicles(self, world, tracks) -> None:
        by_id = {t.id: t for t in tracks}
        for v in world.others:
            t = by_id.get(v.id)
            var = getattr(t, "speed_var_mps2", None) if t is not None else None
            self.vehicles.append(
                {
                    "time_s": round(world.time_s, 3),
                    "id": v.id,
                    "position_m": v.position_m,
                    "speed_mps": v.speed_mps,
                    "road_lane": v.road_lane,
                    "tracked": t is not None,
                    "est_position_m": t.position_m if t is not None else None,
                    "est_speed_mps": t.speed_mps if t is not None else None,
                    "est_speed_std_mps": math.sqrt(max(var, 0.0)) if var is not None else None,
                }
            )
