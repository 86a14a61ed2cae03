"""Vehicle models of the paper: IDM with the RSS safe distance, exact EV kinematics, and
the one lane-keeping acceleration model that the tree and the motion planner share.

`lane_keep_accel_k(v, gap, v_lead, lo, hi, p)` is what an action [lo, hi] does: the
reference acceleration (IDM/RSS of eq. 7-8 with the comfortable stop of `StopParams`)
clipped to the interval. The tree's actions, its rollout policy ([-8, 0]) and the 20 Hz
motion planner all call it, so a plan is made on the model that executes it
(docs/planner.md: what the motion planner adds, and why that difference is small).

Kernels take scalars and the `KernelParams` NamedTuple; the Python wrappers at the end take
the frozen `IDMParams` of Table 1 and are what users call.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from ..params import IDMParams, KernelParams, StopParams, kernel_params
from .jit import BIG, kernel

# --------------------------------------------------------------------------- kernels


@kernel(inline="always")
def safe_distance_k(v, v_lead, p):
    """s*(v, v_lead), paper eq. 8 (Mobileye RSS, Lemma 2) [m]."""
    reach = v + p.rho * p.a_max
    d = (
        v * p.rho
        + 0.5 * p.a_max * p.rho * p.rho
        + reach * reach / (2.0 * p.b_safe)
        - v_lead * v_lead / (2.0 * p.b_max)
    )
    return max(d, p.s0)


@kernel(inline="always")
def idm_k(v, gap, v_lead, p):
    """IDM acceleration, paper eq. 7, bounded below by -b_max [m/s^2].

    gap: bumper-to-bumper distance to the lead [m] (>= BIG: no lead).
    """
    r = v / p.v_des
    r2 = r * r
    a = 1.0 - r2 * r2
    if gap < BIG:
        q = safe_distance_k(v, v_lead, p) / max(gap, 1e-3)
        a -= q * q
    return max(a * p.a_max, -p.b_max)


@kernel(inline="always")
def reference_accel_k(v, gap, v_lead, p):
    """a_ref: IDM/RSS (eq. 7-8) with the comfortable stop, bounded below by -b_max.

    Behind a lead slower than stop_lead_v, with room = gap - stop_gap and
    a_stop = -v^2 / (2 room) (-b_max when there is no room): a_stop >= -b_safe gives
    max(a_idm, a_stop, -v / stop_taper) (a smooth stop stop_gap behind); otherwise
    min(a_idm, a_stop) (at least what stopping in the room needs).
    """
    a = idm_k(v, gap, v_lead, p)
    if gap < BIG and v_lead < p.stop_lead_v and v > 0.0:
        room = gap - p.stop_gap
        a_stop = -v * v / (2.0 * room) if room > 0.0 else -p.b_max
        if a_stop >= -p.b_safe:
            a = max(a, a_stop, -v / p.stop_taper)
        else:
            a = min(a, a_stop)
    return max(a, -p.b_max)


@kernel(inline="always")
def lane_keep_accel_k(v, gap, v_lead, lo, hi, p):
    """The acceleration of LaneKeep [lo, hi]: a_ref clipped to the interval [m/s^2]."""
    # min/max, not branches: the clip's outcome is hard to predict (measured).
    return min(max(reference_accel_k(v, gap, v_lead, p), lo), hi)


@kernel(inline="always")
def advance_k(x, v, a, dt):
    """Exact constant-acceleration step that stops at v = 0 within the step.

    Returns (x_next, v_next, a_effective) with a_effective = (v_next - v) / dt, which is
    zero for a stopped vehicle that is commanded to brake.
    """
    v1 = v + a * dt
    if v1 >= 0.0:
        return x + (v + 0.5 * a * dt) * dt, v1, a
    if a < 0.0:
        return x + 0.5 * v * (v / -a), 0.0, -v / dt
    return x, 0.0, -v / dt


# --------------------------------------------------------------------------- wrappers


def _kp(params: IDMParams, stop: StopParams = StopParams()) -> KernelParams:
    return kernel_params(idm=params, stop=stop)


@kernel
def _reference_accel(v, gap, v_lead, p):
    return reference_accel_k(v, gap, v_lead, p)


def reference_accel_call(kernel_p: KernelParams):
    """`_reference_accel` compiled for kernel_p's type, as a callable without numba's
    dispatch, whose typing of the 26-field KernelParams is ~1.4 us of a ~1.6 us call (the
    motion planner calls it every 0.05 s step): the same compiled code, called with three
    floats (gap BIG for a free road) and kernel_p."""
    _reference_accel(1.0, BIG, 0.0, kernel_p)  # compiled, or loaded from the cache
    overloads = getattr(_reference_accel, "overloads", {})  # none with NUMBA_DISABLE_JIT
    overload = overloads.get((numba.float64,) * 3 + (numba.typeof(kernel_p),))
    return _reference_accel if overload is None else overload.entry_point


@kernel
def _lane_keep_accel(v, gap, v_lead, lo, hi, p):
    return lane_keep_accel_k(v, gap, v_lead, lo, hi, p)


def safe_distance(v_mps, v_lead_mps, params: IDMParams = IDMParams()):
    """RSS safe distance s*(v, v_lead) of paper eq. 8 [m]; vectorises over numpy arrays."""
    p = params
    v = np.asarray(v_mps, dtype=np.float64)
    vl = np.asarray(v_lead_mps, dtype=np.float64)
    d = (
        v * p.rho_s
        + 0.5 * p.a_max_mps2 * p.rho_s**2
        + (v + p.rho_s * p.a_max_mps2) ** 2 / (2 * p.b_safe_mps2)
        - vl**2 / (2 * p.b_max_mps2)
    )
    out = np.maximum(p.s0_m, d)
    return float(out) if out.ndim == 0 else out


def idm_acceleration(
    v_mps: float, gap_m: float = math.inf, v_lead_mps: float = 0.0, params: IDMParams = IDMParams()
) -> float:
    """IDM acceleration of paper eq. 7 with the RSS s* [m/s^2], bounded below by -b_max.

    gap_m: bumper-to-bumper distance to the lead; inf (default) for a free road.
    """
    gap = BIG if not math.isfinite(gap_m) else float(gap_m)
    return float(idm_k(float(v_mps), gap, float(v_lead_mps), _kp(params)))


def reference_acceleration(
    v_mps: float,
    gap_m: float = math.inf,
    v_lead_mps: float = 0.0,
    params: IDMParams = IDMParams(),
    stop: StopParams = StopParams(),
    kernel_p: KernelParams | None = None,
) -> float:
    """a_ref of `reference_accel_k`: IDM/RSS with the comfortable stop [m/s^2].

    kernel_p: prebuilt kernel parameters (a hot caller's shortcut; params and stop are
    then ignored).
    """
    gap = BIG if not math.isfinite(gap_m) else float(gap_m)
    p = kernel_p if kernel_p is not None else _kp(params, stop)
    return float(_reference_accel(float(v_mps), gap, float(v_lead_mps), p))


def lane_keep_acceleration(
    v_mps: float,
    lo_mps2: float,
    hi_mps2: float,
    gap_m: float = math.inf,
    v_lead_mps: float = 0.0,
    params: IDMParams = IDMParams(),
    stop: StopParams = StopParams(),
) -> float:
    """What LaneKeep [lo, hi] commands in the tree: a_ref clipped to [lo, hi] [m/s^2]."""
    gap = BIG if not math.isfinite(gap_m) else float(gap_m)
    return float(
        _lane_keep_accel(
            float(v_mps), gap, float(v_lead_mps), float(lo_mps2), float(hi_mps2), _kp(params, stop)
        )
    )


def advance(x_m: float, v_mps: float, a_mps2: float, dt_s: float):
    """(x, v, a_effective) after dt at constant acceleration, stopping at v = 0."""
    return advance_k(float(x_m), float(v_mps), float(a_mps2), float(dt_s))
