"""Vehicle models of the paper: IDM with the RSS safe distance, exact EV kinematics.

Kernels take scalars and the `KernelParams` NamedTuple; the Python wrappers at the end take
the frozen `IDMParams` of Table 1 and are what users call.
"""

from __future__ import annotations

import math

import numpy as np

from .jit import BIG, kernel
from .params import IDMParams, KernelParams, kernel_params

# --------------------------------------------------------------------------- kernels


@kernel(inline="always")
def safe_distance_k(v, v_lead, p):
    """s*(v, v_lead), paper eq. 8 (Mobileye RSS, Lemma 2) [m]."""
    reach = v + p.rho * p.a_max
    d = (v * p.rho + 0.5 * p.a_max * p.rho * p.rho + reach * reach / (2.0 * p.b_safe)
         - v_lead * v_lead / (2.0 * p.b_max))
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


def _kp(params: IDMParams) -> KernelParams:
    return kernel_params(idm=params)


def safe_distance(v_mps, v_lead_mps, params: IDMParams = IDMParams()):
    """RSS safe distance s*(v, v_lead) of paper eq. 8 [m]; vectorises over numpy arrays."""
    p = params
    v = np.asarray(v_mps, dtype=np.float64)
    vl = np.asarray(v_lead_mps, dtype=np.float64)
    d = (v * p.rho_s + 0.5 * p.a_max_mps2 * p.rho_s ** 2
         + (v + p.rho_s * p.a_max_mps2) ** 2 / (2 * p.b_safe_mps2)
         - vl ** 2 / (2 * p.b_max_mps2))
    out = np.maximum(p.s0_m, d)
    return float(out) if out.ndim == 0 else out


def idm_acceleration(v_mps: float, gap_m: float = math.inf, v_lead_mps: float = 0.0,
                     params: IDMParams = IDMParams()) -> float:
    """IDM acceleration of paper eq. 7 with the RSS s* [m/s^2], bounded below by -b_max.

    gap_m: bumper-to-bumper distance to the lead; inf (default) for a free road.
    """
    gap = BIG if not math.isfinite(gap_m) else float(gap_m)
    return float(idm_k(float(v_mps), gap, float(v_lead_mps), _kp(params)))


def advance(x_m: float, v_mps: float, a_mps2: float, dt_s: float):
    """(x, v, a_effective) after dt at constant acceleration, stopping at v = 0."""
    return advance_k(float(x_m), float(v_mps), float(a_mps2), float(dt_s))
