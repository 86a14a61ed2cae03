"""The tracker's Kalman steps over many speed filters at once (raqmdp.perception.tracker):
each frame's coasting predicts (`predict_many`) and measured predicts and updates
(`step_many`), bit for bit what `SpeedFilter.predict` and `update` give one filter at a
time (tests/cosim/test_truth.py), with every covariance made once per input."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from .tracker import SpeedFilter

H = np.array([1.0, 0.0, 1.0])  # z = v + b + w
EYE = np.eye(3)
STACK_FROM = 8  # fewer filters than this: their means one product each (cheaper than
# stacking them; np.matmul of a stack runs the same kernel per slice, the same bits)


def read_only(a: np.ndarray) -> np.ndarray:
    """`a`, made read-only: an array the tables share."""
    a.setflags(write=False)
    return a


# A filter's covariance path is a function of its inputs' bits alone (P' = F P F^T + Q; K
# and P'' of P' and r), and every filter of a sensor starts from the same P0 and is mostly
# measured at the same dt, so most steps repeat one already made: stationary-object's
# filters cycle among 17 covariances after 13 frames, dense-highway's settle within 259,
# and each new filter retraces the first one's. Looked up by the bytes of the inputs and
# made once (read-only, shared): the arrays the products give, without the ~20 numpy calls.
_PREDICTED: dict[tuple[bytes, bytes], np.ndarray] = {}  # (P, F and Q) -> P' (a coasting step)
# (P, F and Q or b"" for no predict, r) -> (P'', K as floats): a measured step, predict and
# update, in one look-up
_STEPPED: dict[tuple[bytes, bytes, float], tuple[np.ndarray, tuple]] = {}
_MAX_MEMO = 16384  # entries per table (~10 MB), cleared when full


def _predicted_covs(covs: list, fq: list) -> list:
    """F P F^T + Q of each (P, (F, Q)): SpeedFilter.predict's product, stacked when several."""
    if len(covs) == 1:
        (f, q), cov = fq[0], covs[0]
        return [read_only(f @ cov @ f.T + q)]
    f = np.array([a for a, _ in fq])
    out = np.matmul(np.matmul(f, np.array(covs)), f.transpose(0, 2, 1)) + np.array(
        [b for _, b in fq]
    )
    return list(read_only(out))


def _updated_covs(covs: list, rs: list) -> list:
    """(K, P'') of each (P', r): SpeedFilter.update's products, stacked when several."""
    if len(covs) == 1:
        cov, r = covs[0], rs[0]
        s = H @ cov @ H + r
        gain = cov @ H / s
        i_kh = EYE - gain[:, None] * H  # np.outer(gain, H), the same product
        return [(gain, read_only(i_kh @ cov @ i_kh.T + r * (gain[:, None] * gain)))]
    cov, r = np.array(covs), np.array(rs)
    s = np.matmul(np.matmul(H, cov), H) + r
    gain = np.matmul(cov, H) / s[:, None]
    i_kh = EYE - gain[:, :, None] * H
    cov = np.matmul(np.matmul(i_kh, cov), i_kh.transpose(0, 2, 1)) + r[:, None, None] * (
        gain[:, :, None] * gain[:, None, :]
    )
    return list(zip(gain, read_only(cov)))


def _predicted_means(filters: list[SpeedFilter], fq: list) -> list:
    """F x of each filter with an (F, Q, bytes) (its mean where None): one product each or,
    from STACK_FROM on, one stacked product (the same kernel per slice, the same bits)."""
    moved = [i for i, t in enumerate(fq) if t is not None]
    means = [flt.mean for flt in filters]
    if len(moved) < STACK_FROM:
        for i in moved:
            means[i] = fq[i][0] @ means[i]
        return means
    f = np.array([fq[i][0] for i in moved])
    stacked = np.matmul(f, np.array([means[i] for i in moved])[:, :, None])[:, :, 0]
    for i, mean in zip(moved, stacked):
        means[i] = mean
    return means


def predict_many(filters: list[SpeedFilter], dts: list[float]) -> None:
    """`flt.predict(dt)` of each pair (the same bits): each covariance from _PREDICTED or,
    made once, from `_predicted_covs`; the means by `_predicted_means`."""
    pairs = [(flt, dt) for flt, dt in zip(filters, dts) if dt > 0]
    if not pairs:
        return
    fq = [flt._fq(dt) for flt, dt in pairs]
    keys = [(flt.cov.tobytes(), fq_bytes) for (flt, _), (_, _, fq_bytes) in zip(pairs, fq)]
    covs: list[np.ndarray | None] = [_PREDICTED.get(key) for key in keys]
    missing = [i for i, cov in enumerate(covs) if cov is None]
    if missing:
        if len(_PREDICTED) + len(missing) > _MAX_MEMO:
            _PREDICTED.clear()
        made = _predicted_covs([pairs[i][0].cov for i in missing], [fq[i][:2] for i in missing])
        for i, cov in zip(missing, made):
            covs[i] = _PREDICTED[keys[i]] = cov
    means = _predicted_means([flt for flt, _ in pairs], fq)
    for (flt, dt), mean, cov in zip(pairs, means, covs):
        assert cov is not None  # every one found or made above
        flt.mean, flt.cov = mean, cov
        flt.age_s += dt


def _stepped_covs(filters: list[SpeedFilter], fq: list) -> list:
    """(P'', K as floats) of each filter's predict (none where fq is None) and update."""
    moved = [i for i, t in enumerate(fq) if t is not None]
    covs = [flt.cov for flt in filters]
    if moved:  # dt <= 0 (a frame at the same time): no predict, the update alone
        predicted = _predicted_covs([covs[i] for i in moved], [fq[i][:2] for i in moved])
        for i, cov in zip(moved, predicted):
            covs[i] = cov
    updated = _updated_covs(covs, [flt.r for flt in filters])
    return [(cov, tuple(gain.tolist())) for gain, cov in updated]


def step_many(filters: list[SpeedFilter], dts: list[float], z_mps: list[float]) -> None:
    """`flt.predict(dt)` then `flt.update(z)` of each triple (the same bits): the covariance
    and gain from _STEPPED or, made once, from `_stepped_covs`; the predicted means by
    `_predicted_means`, the updated ones in floats, element by element as numpy's
    x + K (z - H x) makes them. H x = 1 v + 0 a + 1 b: its products are exact, so the sum
    is v + b whatever order or fused multiply-add a kernel uses."""
    if not filters:
        return
    fq = [flt._fq(dt) if dt > 0 else None for flt, dt in zip(filters, dts)]
    keys = [(flt.cov.tobytes(), b"" if t is None else t[2], flt.r) for flt, t in zip(filters, fq)]
    found = [_STEPPED.get(key) for key in keys]
    missing = [i for i, m in enumerate(found) if m is None]
    if missing:
        if len(_STEPPED) + len(missing) > _MAX_MEMO:
            _STEPPED.clear()
        made = _stepped_covs([filters[i] for i in missing], [fq[i] for i in missing])
        for i, m in zip(missing, made):
            found[i] = _STEPPED[keys[i]] = m
    means = _predicted_means(filters, fq)
    for flt, dt, z, mean, step in zip(filters, dts, z_mps, means, found):
        assert step is not None  # every one found or made above
        cov, (k_v, k_a, k_b) = step
        v, a, b = mean.tolist()
        innovation = z - (v + b)
        flt.mean = np.array([v + k_v * innovation, a + k_a * innovation, b + k_b * innovation])
        flt.cov = cov
        if dt > 0:
            flt.age_s += dt
