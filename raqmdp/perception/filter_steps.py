"""The tracker's Kalman steps over many speed filters (raqmdp.perception.tracker): each
frame's coasting predicts (`predict_many`) and measured predicts and updates
(`step_many`), bit for bit what numpy's products in `SpeedFilter.transition`'s F, Q and
the Joseph update give one filter at a time (tests/cosim/test_truth.py), with every
covariance made once per input and the means in Python floats.

A filter's covariance path is a function of its inputs' bits alone (P' = F P F^T + Q; K
and P'' of P' and r), and every filter of a sensor starts from the same P0 and is mostly
measured at the same dt, so most steps repeat one already made: stationary-object's
filters cycle among 17 covariances after 13 frames, dense-highway's settle within 259,
and each new filter retraces the first one's. So a covariance is a `CovState`, interned
by its bytes (`state_of`), that holds its read-only array, its speed variance and the
states one step leads to (by the step's inputs): a frame's step is one dict look-up per
filter, without the ~20 numpy calls of the products or the bytes of the array.

The means: F x with F = [[1, dt, 0], [0, 1, 0], [0, 0, f_bb]] in floats, each row's three
products summed left to right as numpy's matrix-vector product does (no fused
multiply-add: tests/cosim/test_truth.py compares with numpy); x + K (z - H x) element by
element as numpy makes it. H x = 1 v + 0 a + 1 b: its products are exact, so the sum is
v + b whatever order a kernel uses.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from .tracker import SpeedFilter

H = np.array([1.0, 0.0, 1.0])  # z = v + b + w
EYE = np.eye(3)
_MAX_STATES = 32768  # interned covariances (about 1 KB each with a step), cleared when full
_MAX_STEPS = 64  # steps kept per state (distinct dt, age or r), cleared when full


def read_only(a: np.ndarray) -> np.ndarray:
    """`a`, made read-only: an array the tables share."""
    a.setflags(write=False)
    return a


class CovState:
    """One interned covariance: the read-only array, its P_vv as a float and the states
    a step leads to: `predicted` by F and Q's bytes (a coasting step), `stepped` by
    (F and Q's bytes or b"" for no predict, r) -> (the updated state, K as floats)."""

    __slots__ = ("cov", "var_v", "predicted", "stepped")

    def __init__(self, cov: np.ndarray):
        self.cov = read_only(cov)
        self.var_v = float(cov[0, 0])
        self.predicted: dict[bytes, CovState] = {}
        self.stepped: dict[tuple[bytes, float], tuple[CovState, tuple]] = {}


_STATES: dict[bytes, CovState] = {}  # a covariance's bytes -> its state
MADE = {"predicted": 0, "stepped": 0}  # steps made (not looked up), for the tests


def state_of(cov: np.ndarray) -> CovState:
    """The interned state of a covariance [3, 3] (made, from a copy, on first sight)."""
    cov = np.ascontiguousarray(cov, dtype=np.float64)
    key = cov.tobytes()
    state = _STATES.get(key)
    if state is None:
        if len(_STATES) >= _MAX_STATES:
            _STATES.clear()  # live filters keep theirs; new ones are interned afresh
        state = _STATES[key] = CovState(cov.copy())
    return state


def _predicted(state: CovState, fq: tuple) -> CovState:
    """F P F^T + Q of the state (SpeedFilter.predict's product), looked up or made."""
    f, q, key, _ = fq
    out = state.predicted.get(key)
    if out is None:
        if len(state.predicted) >= _MAX_STEPS:
            state.predicted.clear()
        out = state.predicted[key] = state_of(f @ state.cov @ f.T + q)
        MADE["predicted"] += 1
    return out


def _stepped(state: CovState, fq: tuple | None, r: float) -> tuple[CovState, tuple]:
    """(P'', K as floats) of the state's predict (none where fq is None) and update."""
    key = (b"" if fq is None else fq[2], r)
    out = state.stepped.get(key)
    if out is None:
        cov = state.cov if fq is None else _predicted(state, fq).cov
        s = H @ cov @ H + r
        gain = cov @ H / s
        i_kh = EYE - gain[:, None] * H  # np.outer(gain, H), the same product
        updated = i_kh @ cov @ i_kh.T + r * (gain[:, None] * gain)  # Joseph form
        if len(state.stepped) >= _MAX_STEPS:
            state.stepped.clear()
        out = state.stepped[key] = (state_of(updated), tuple(gain.tolist()))
        MADE["stepped"] += 1
    return out


def predicted_mean(mean: tuple, fq: tuple) -> tuple[float, float, float]:
    """F x in floats, each row's products summed left to right (numpy's bits)."""
    v, a, b = mean
    f00, f01, f02, f10, f11, f12, f20, f21, f22 = fq[3]
    return (
        f00 * v + f01 * a + f02 * b,
        f10 * v + f11 * a + f12 * b,
        f20 * v + f21 * a + f22 * b,
    )


def predict_many(filters: list[SpeedFilter], dts: list[float]) -> None:
    """`flt.predict(dt)` of each pair (dt <= 0: nothing)."""
    for flt, dt in zip(filters, dts):
        if dt > 0:
            fq = flt._fq(dt)
            flt._m = predicted_mean(flt._m, fq)
            flt._state = _predicted(flt._state, fq)
            flt.age_s += dt


def step_many(filters: list[SpeedFilter], dts: list[float], z_mps: list[float]) -> None:
    """`flt.predict(dt)` then `flt.update(z)` of each triple (dt <= 0: the update alone)."""
    for flt, dt, z in zip(filters, dts, z_mps):
        fq = flt._fq(dt) if dt > 0 else None
        flt._state, (k_v, k_a, k_b) = _stepped(flt._state, fq, flt.r)
        v, a, b = flt._m if fq is None else predicted_mean(flt._m, fq)
        innovation = z - (v + b)
        flt._m = (v + k_v * innovation, a + k_a * innovation, b + k_b * innovation)
        if dt > 0:
            flt.age_s += dt
