r"""Maximum likelihood for white measurement noise: the output-error model (seed 001 ch. 5).

    y(k) = B(q^-1)/A(q^-1) u(k) + c/A(1) + v(k),   v white, Gaussian

With a noise-free (known) input the likelihood is maximal where the
simulated output fits y in least squares, so the estimate minimizes
sum (y(k) - y_model(k))^2 over (a, b, c) and the initial state; this is the
prediction-error method whose predictor is the simulation (seed ch. 5 sec. 3).
scipy.optimize.least_squares does the minimization, started from an LS or IV
estimate; the covariance is sigma^2 (J^T J)^-1 with J the Jacobian of the
simulated output at the optimum (exact asymptotically for white v).

It is consistent in closed loop too when the input of tick k depends on the
noise only up to tick k-1 (the simulated output of tick k then does not
react to v(k)), which holds for the governor's command one tick before the
plant acts on it.
"""
from __future__ import annotations

import numpy as np
from scipy import optimize
from scipy.signal import lfilter, lfiltic

from hil.ident.least_squares import Fit

__all__ = ["output_error"]


def _simulate(theta: np.ndarray, u: np.ndarray, na: int, nb: int, nk: int) -> np.ndarray:
    a = np.r_[1.0, theta[:na]]
    b = np.r_[np.zeros(nk), theta[na:na + nb]]
    c = theta[na + nb]
    y0 = theta[na + nb + 1]                   # the output before the record (initial state)
    steady = (c + np.sum(b) * u[0]) / np.sum(a)
    zi = lfiltic(b, a, np.full(na, y0 - steady), np.full(nb + nk, 0.0))
    return lfilter(b, a, u - u[0], zi=zi)[0] + steady


def output_error(y: np.ndarray, u: np.ndarray, na: int, nb: int, nk: int, theta0: np.ndarray,
                 first: int = 0, input_sources=()) -> Fit:
    """OE fit of y on the input u; theta0 = [a_1..a_na, b_0..b_nb-1, c] (an LS / IV start).

    The Fit's theta is [a, b, c] (the initial state in extra['y0']); residuals from row `first`.
    input_sources = [(P_c, var_c), ...]: u is measured with noise sum_c P_c(q^-1) v_c (white v_c):
    the covariance then adds each source's effect through the model, (J^T J)^-1 J^T G_c v_c, and
    the output noise variance is taken from the residual's first difference (the filtered input
    noise is slow) -- without sources it is sigma^2 (J^T J)^-1."""
    y = np.asarray(y, float)
    u = np.asarray(u, float)
    start = np.r_[np.asarray(theta0, float)[:na + nb + 1], y[0]]
    roots = np.roots(np.r_[1.0, start[:na]])
    if np.any(np.abs(roots) >= 1.0):
        # an unstable start has no simulation: its poles pulled inside the unit circle
        roots = np.where(np.abs(roots) >= 1.0, 0.99 * roots / np.abs(roots), roots)
        start[:na] = np.real(np.poly(roots))[1:]
    big = 1e3 * (np.std(y) + 1.0)

    def resid(th):
        r = (y - _simulate(th, u, na, nb, nk))[first:]
        return r if np.all(np.isfinite(r)) else np.full(r.size, big)   # an unstable trial point

    res = optimize.least_squares(resid, start, method="lm", x_scale="jac")
    e = res.fun
    J = -res.jac                              # d y_model / d theta
    dof = max(1, e.size - J.shape[1])
    M = np.linalg.pinv(J.T @ J)
    if not input_sources:
        sigma2 = float(e @ e / dof)
        cov_full = sigma2 * M
    else:
        sigma2 = float(np.var(np.diff(e)) / 2.0)
        S = sigma2 * (J.T @ J)
        a = np.r_[1.0, res.x[:na]]
        b = np.r_[np.zeros(nk), res.x[na:na + nb]]
        for P, var in input_sources:
            # the model's response to the input noise: y_n = (B/A) P v; J^T y_n = sum_k v(k) g(k) with
            # g the time-reversed filtering of J by (B P)/A
            g = lfilter(np.convolve(b, np.atleast_1d(P)), a, J[::-1], axis=0)[::-1]
            S += var * (g.T @ g)
        cov_full = M @ S @ M
    names = [f"a{i}" for i in range(1, na + 1)] + [f"b0_{i}" for i in range(nb)] + ["c0"]
    fit = Fit(res.x[:na + nb + 1], cov_full[:na + nb + 1, :na + nb + 1], e, names, na, (nb,), (nk,), 0, True, "oe")
    fit.extra.update({"y0": float(res.x[-1]), "sim": _simulate(res.x, u, na, nb, nk), "sigma2": sigma2,
                      "converged": bool(res.success), "nfev": int(res.nfev)})
    return fit
