"""The merging vehicle's intention, estimated from its track: p(yield) (docs/intention.md).

Two hypotheses about the merger (MV), each a prediction of its acceleration from what is
tracked (its speed v and road coordinate x, the EV's position and speed):

- go: it drives its IDM to the merge point ignoring the EV, and follows the EV once the EV
  is past the merge point ahead of it (a_go = IDM(v, gap to the EV's rear, v_EV), else the
  free-road IDM);
- yield: it gives way, i.e. it treats the stop line of the merge junction as a standing
  obstacle (a_yield = min(a_go, IDM(v, x_stop - x, 0)), the way SUMO's minor-link vehicle
  plans to wait at the link).

IDM in SUMO's form (the MV is a SUMO vehicle of the scenario's IDM type; `IntentionModel`
holds that type's values): a = a_max [1 - (v / v0)^delta - (s* / s)^2],
s* = s0 + max(0, v T + v (v - v_lead) / (2 sqrt(a_max b))).

The observation is the tracker's acceleration estimate a_hat with variance P_aa; its
likelihood under hypothesis h is N(a_hat; a_h, P_aa + sigma_m^2 + g^2 P_vv), sigma_m the
models' own error and g = max_h |d a_h / d v| (finite difference): the predictions are
made from the tracked speed, whose variance P_vv is large at first. The filter keeps the log-odds l = ln p / (1 - p) of yield:

    l <- l_prior + (1 - dt / tau_f) (l - l_prior) + (dt / tau_c) ln(N_yield / N_go)

- the likelihood is tempered by dt / tau_c: the tracker's a_hat is strongly correlated
  from frame to frame (it is a filtered state), so one frame is worth dt / tau_c of an
  independent observation, tau_c its correlation time (without it the 20 Hz filter would
  count the same evidence 10 times per 0.5 s and be overconfident);
- the log-odds relax toward the prior with time constant tau_f: a driver's intention can
  change, and a stale certainty must not survive a changed situation.

The reported p(yield) passes l through a calibration map (Platt scaling),
p = sigma(l_prior + s (l - l_prior) + c), fitted by logistic regression of the true
intention on l over recorded episodes (docs/intention.md: seeds 0-59 at yield_share 0.5;
the test checks the reliability on other seeds).

The estimate stops changing when the MV reaches the stop line or the EV's rear passes the
merge point (the intention is then acted out or moot); before the first observation it
is the prior. Once the EV is through the junction a yielding MV has nothing to give way
to: a_yield = a_go. numpy only, no libsumo.
"""

from __future__ import annotations

import math
from dataclasses import dataclass


@dataclass(frozen=True)
class IntentionModel:
    """The estimate's model (SI units). IDM values: the scenario's merger vType.

    accel_mps2 (a_max), decel_mps2 (b), min_gap_m (s0), headway_s (T: SUMO's tau default),
    delta, max_speed_mps (v0); ego_length_m: the EV's length (its rear is the MV's lead);
    stop_before_merge_m: the stop line's distance before the merge point x_m (the ramp's
    end: 4 m before x_m in highway-ramp-yield); model_std_mps2: sigma_m;
    correlation_s: tau_c; forget_s: tau_f; clip_log_odds: |l| is kept below this;
    evidence_scale, evidence_offset: s and c of the calibration map (Platt scaling).
    """

    accel_mps2: float = 2.0
    decel_mps2: float = 4.0
    min_gap_m: float = 2.0
    headway_s: float = 1.0
    delta: float = 4.0
    max_speed_mps: float = 29.17
    ego_length_m: float = 5.0
    stop_before_merge_m: float = 4.0
    model_std_mps2: float = 0.5
    correlation_s: float = 1.0
    forget_s: float = 10.0
    clip_log_odds: float = 9.0  # p in [1.2e-4, 1 - 1.2e-4]
    evidence_scale: float = 0.79  # s of the calibration map (docs/intention.md)
    evidence_offset: float = 0.84  # c of the calibration map

    def __post_init__(self) -> None:
        for name in ("accel_mps2", "decel_mps2", "headway_s", "delta", "max_speed_mps",
                     "model_std_mps2", "correlation_s", "forget_s", "clip_log_odds"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                raise ValueError(f"IntentionModel.{name} = {value!r}: must be a finite "
                                 "number > 0")
        for name in ("min_gap_m", "ego_length_m", "stop_before_merge_m"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value >= 0):
                raise ValueError(f"IntentionModel.{name} = {value!r}: must be a finite "
                                 "number >= 0")


def idm_accel(model: IntentionModel, speed_mps: float, gap_m: float,
              lead_speed_mps: float) -> float:
    """SUMO-form IDM acceleration [m/s^2]; gap_m = inf: free road."""
    v = max(speed_mps, 0.0)
    free = 1.0 - (v / model.max_speed_mps) ** model.delta
    if not math.isfinite(gap_m):
        return model.accel_mps2 * free
    s_star = model.min_gap_m + max(0.0, v * model.headway_s + v * (v - lead_speed_mps)
                                   / (2.0 * math.sqrt(model.accel_mps2 * model.decel_mps2)))
    gap = max(gap_m, 0.1)
    return model.accel_mps2 * (free - (s_star / gap) ** 2)


def hypothesis_accels(model: IntentionModel, mv_position_m: float, mv_speed_mps: float,
                      merge_x_m: float, ego_position_m: float, ego_speed_mps: float
                      ) -> tuple[float, float]:
    """(a_go, a_yield) predicted for the MV [m/s^2] (module docstring), each clipped to
    [-2 b, a_max] (an IDM with a tiny gap would predict any deceleration)."""
    ego_rear = ego_position_m - model.ego_length_m
    stop_x = merge_x_m - model.stop_before_merge_m
    if ego_position_m >= merge_x_m and ego_rear > mv_position_m:
        # the EV is on the lane the MV merges into, ahead of it: its leader
        a_go = idm_accel(model, mv_speed_mps, ego_rear - mv_position_m, ego_speed_mps)
    else:  # a merger that goes ignores the EV until both are past the junction
        a_go = idm_accel(model, mv_speed_mps, math.inf, 0.0)
    if ego_rear >= stop_x:
        a_yield = a_go  # the EV is through: nothing left to give way to
    else:
        a_yield = min(a_go, idm_accel(model, mv_speed_mps, stop_x - mv_position_m, 0.0))
    low = -2.0 * model.decel_mps2
    return (min(max(a_go, low), model.accel_mps2), min(max(a_yield, low), model.accel_mps2))


def _log_normal_ratio(x: float, mean_a: float, mean_b: float, var: float) -> float:
    """ln N(x; mean_a, var) - ln N(x; mean_b, var)."""
    return ((x - mean_b) ** 2 - (x - mean_a) ** 2) / (2.0 * var)


class IntentionEstimator:
    """p(yield) of one merging vehicle, updated every frame from its track.

    merge_x_m: the merge point x_m. prior: p(yield) before any observation, in (0, 1).
    """

    def __init__(self, merge_x_m: float, prior: float = 0.5,
                 model: IntentionModel = IntentionModel()):
        if not (isinstance(prior, (int, float)) and 0.0 < prior < 1.0):
            raise ValueError(f"intention prior = {prior!r}: must be a number in (0, 1)")
        if not math.isfinite(merge_x_m):
            raise ValueError(f"merge_x_m = {merge_x_m!r}: must be finite")
        self.merge_x_m = float(merge_x_m)
        self.model = model
        self.prior = float(prior)
        self._prior_log_odds = math.log(prior / (1.0 - prior))
        self.log_odds = self._prior_log_odds
        self._last_s: float | None = None
        self.settled = False
        self.observed = False  # True once evidence has been fused

    @property
    def p_yield(self) -> float:
        """p(yield): the prior until the first evidence, then the calibrated posterior
        sigma(l_prior + s (l - l_prior) + c)."""
        if not self.observed:
            return self.prior
        m = self.model
        z = self._prior_log_odds + m.evidence_scale * (self.log_odds - self._prior_log_odds) \
            + m.evidence_offset
        return 1.0 / (1.0 + math.exp(-z))

    def update(self, time_s: float, track, ego_position_m: float,
               ego_speed_mps: float) -> float:
        """Fuse one frame of the MV's track (position_m, speed_mps, speed_var_mps2,
        accel_mps2, accel_var_mps4); returns p(yield)."""
        m = self.model
        if self.settled or track.position_m >= self.merge_x_m - m.stop_before_merge_m \
                or ego_position_m - m.ego_length_m >= self.merge_x_m:
            self.settled = True
            return self.p_yield
        if self._last_s is None:
            self._last_s = time_s
            return self.p_yield
        dt = time_s - self._last_s
        self._last_s = time_s
        if dt <= 0:
            return self.p_yield
        a_go, a_yield = hypothesis_accels(m, track.position_m, track.speed_mps,
                                          self.merge_x_m, ego_position_m, ego_speed_mps)
        # the predictions' own uncertainty through the speed estimate's: (da/dv)^2 P_vv
        dv = 0.1
        go_up, yield_up = hypothesis_accels(m, track.position_m, track.speed_mps + dv,
                                            self.merge_x_m, ego_position_m, ego_speed_mps)
        slope = max(abs(go_up - a_go), abs(yield_up - a_yield)) / dv
        var = max(float(track.accel_var_mps4), 0.0) + m.model_std_mps2 ** 2 \
            + slope ** 2 * max(float(track.speed_var_mps2), 0.0)
        evidence = _log_normal_ratio(float(track.accel_mps2), a_yield, a_go, var)
        relax = max(0.0, 1.0 - dt / m.forget_s)
        l = self._prior_log_odds + relax * (self.log_odds - self._prior_log_odds) \
            + (dt / m.correlation_s) * evidence
        self.log_odds = min(max(l, -m.clip_log_odds), m.clip_log_odds)
        self.observed = True
        return self.p_yield
