r"""Model-structure (order) tests and residual whiteness (seed 001 ch. 7).

* Loss function V(n) = e^T e / N of the order-n fit; F-test between orders
  n1 < n2 with p1 < p2 parameters:

      t = (V(n1) - V(n2)) / V(n2) * (N - p2) / (p2 - p1)  ~  F(p2 - p1, N - p2)

  the higher order is accepted when t exceeds the F quantile at the risk
  ``alpha`` (scipy.stats.f).
* AIC(n) = N ln V(n) + 2 p (Akaike): the order with the smallest AIC.
* Whiteness: normalized residual autocorrelation r(tau) = R_ee(tau)/R_ee(0),
  tau = 1 .. L; for white residuals r(tau) ~ N(0, 1/N), so |r(tau)| < z/sqrt(N)
  (z the normal quantile of the band) for all but a fraction alpha of lags.

``select_order`` applies the seed's procedure: raise the order while the
F-test says the loss fell significantly, and report AIC's choice beside it.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import stats

__all__ = ["f_test", "aic", "OrderTable", "select_order", "whiteness"]


def f_test(loss1: float, p1: int, loss2: float, p2: int, N: int, alpha: float = 0.05) -> tuple[float, float, bool]:
    """(t, F quantile, significant) of the step from p1 to p2 parameters."""
    if p2 <= p1:
        raise ValueError("f_test: p2 must exceed p1")
    dof = max(1, N - p2)
    t = (loss1 - loss2) / loss2 * dof / (p2 - p1) if loss2 > 0 else math.inf
    crit = float(stats.f.ppf(1.0 - alpha, p2 - p1, dof))
    return float(t), crit, bool(t > crit)


def aic(loss: float, p: int, N: int) -> float:
    """Akaike's information criterion N ln V + 2 p."""
    return float(N * math.log(max(loss, 1e-300)) + 2 * p)


@dataclass
class OrderTable:
    orders: list[int]
    losses: list[float]
    params: list[int]
    aics: list[float]
    f_stats: list[float | None]
    f_crit: list[float | None]
    chosen_f: int
    chosen_aic: int
    N: int

    def rows(self) -> list[dict]:
        return [{"order": n, "loss": V, "params": p, "aic": a, "F": f, "F_crit": c}
                for n, V, p, a, f, c in zip(self.orders, self.losses, self.params, self.aics, self.f_stats, self.f_crit)]


def select_order(fits: dict[int, object], N: int, alpha: float = 0.05) -> OrderTable:
    """fits: order -> Fit (with .loss and .n_params) on the same rows; returns the table and choices."""
    orders = sorted(fits)
    losses = [fits[n].loss for n in orders]
    params = [fits[n].n_params for n in orders]
    aics = [aic(V, p, N) for V, p in zip(losses, params)]
    fs: list[float | None] = [None]
    crits: list[float | None] = [None]
    chosen = orders[0]
    still = True
    for i in range(1, len(orders)):
        t, crit, sig = f_test(losses[i - 1], params[i - 1], losses[i], params[i], N, alpha)
        fs.append(t)
        crits.append(crit)
        if still and sig:
            chosen = orders[i]
        else:
            still = False
    return OrderTable(orders, losses, params, aics, fs, crits, chosen, orders[int(np.argmin(aics))], N)


def whiteness(e: np.ndarray, lags: int = 30, confidence: float = 0.99) -> dict:
    """Normalized autocorrelation of the residuals, its band and the fraction of lags outside it."""
    x = np.asarray(e, float) - np.mean(e)
    N = x.size
    r0 = x @ x
    lags = min(lags, N - 1)
    r = np.array([x[:N - k] @ x[k:] / r0 for k in range(1, lags + 1)]) if r0 > 0 else np.zeros(lags)
    band = float(stats.norm.ppf(0.5 + confidence / 2.0) / math.sqrt(N))
    outside = float(np.mean(np.abs(r) > band)) if lags else 0.0
    return {"lags": list(range(1, lags + 1)), "r": r.tolist(), "band": band, "fraction_outside": outside,
            "confidence": confidence}
