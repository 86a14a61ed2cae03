"""Risk measures over the weighted per-sample Q values of one action (the `risk` setting).

Q_i = Q_MDP(x_i, a) are rewards (negative costs) of the samples x_i with weights W_i
(sum 1). Each measure maps them to the score that the decision maximises:

- "mean-variance" (the paper's eq. 1, default): Q_hat - alpha sigma^2, with
  Q_hat = sum W_i Q_i and sigma^2 = sum W_i (Q_i - Q_hat)^2 (eq. 3-4).
- "cvar": CVaR_beta, the mean of the worst beta share of the weighted distribution
  (Rockafellar and Uryasev, "Optimization of conditional value-at-risk", 2000; for a
  discrete distribution the beta-tail takes whole samples from the worst up and a part
  of the one that crosses beta):
  CVaR_beta = (1 / beta) [sum_{i < k} W_(i) Q_(i) + (beta - sum_{i < k} W_(i)) Q_(k)],
  with Q_(1) <= Q_(2) <= ... sorted and k the first index whose cumulative weight
  reaches beta. beta = 1 gives Q_hat; beta -> 0 gives the worst sample, min_i Q_i.
- "lcb": a lower confidence bound, Q_hat - kappa sigma (the standard deviation, in the
  units of Q: kappa is unit-free, unlike alpha).
"""

from __future__ import annotations

import numpy as np

from ..params import RISK_MEASURES


def cvar(q: np.ndarray, weights: np.ndarray, beta: float) -> float:
    """CVaR_beta of rewards q [S] with weights [S] (sum 1): the mean of the worst beta."""
    order = np.argsort(q, kind="stable")
    qs, ws = q[order], weights[order]
    if beta <= 0.0:
        return float(qs[0])
    total, taken = 0.0, 0.0
    for qi, wi in zip(qs, ws):
        part = min(wi, beta - taken)
        if part <= 0.0:
            break
        total += part * qi
        taken += part
    return float(total / taken)


def risk_scores(
    q_samples: np.ndarray,
    weights: np.ndarray,
    q_mean: np.ndarray,
    q_var: np.ndarray,
    measure: str = "mean-variance",
    alpha: float = 0.0,
    beta: float = 1.0,
    kappa: float = 0.0,
) -> np.ndarray:
    """The score of each action [A] under `measure` (see the module docstring).

    q_samples [S, A]; q_mean, q_var [A] (eq. 3-4). An action with a NaN Q somewhere
    (untried in a sample's tree) scores NaN.
    """
    if measure == "mean-variance":
        return q_mean - alpha * q_var
    if measure == "lcb":
        return q_mean - kappa * np.sqrt(np.maximum(q_var, 0.0))
    if measure == "cvar":
        out = np.empty(q_samples.shape[1])
        for a in range(q_samples.shape[1]):
            col = q_samples[:, a]
            out[a] = np.nan if np.isnan(col).any() else cvar(col, weights, beta)
        return out
    raise ValueError(f"risk = {measure!r}: must be one of {', '.join(RISK_MEASURES)}")
