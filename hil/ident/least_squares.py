r"""Least-squares identification of difference-equation models (seed 001 ch. 3, 4).

Model class (multi-input ARX, seed 001 eq. 1-2-1 with several inputs):

    A(q^-1) y(k) = sum_j B_j(q^-1) u_j(k - nk_j) + c + e(k)
    A = 1 + a_1 q^-1 + ... + a_na q^-na,   B_j = b_j0 + b_j1 q^-1 + ... + b_j,nb_j-1 q^-(nb_j-1)

written as the linear regression y(k) = phi(k)^T theta + e(k) with
phi(k) = [-y(k-1) .. -y(k-na), u_1(k-nk_1) .., 1].  Estimators:

* ``ls``   -- batch least squares, theta = (Phi^T Phi)^-1 Phi^T Y (numpy.linalg.lstsq).
* ``rls``  -- recursive least squares with forgetting factor lambda (the same
  estimate as ``ls`` for lambda = 1 and a large P(0)); returns the trajectory.
* ``els``  -- extended least squares for ARMAX, A y = B u + C e: the regressor
  is extended with the past residuals -e(k-1) .. -e(k-nc) and the
  estimate iterated (pseudo-linear regression, seed ch. 4 sec. 1); the
  noise model C absorbs coloured equation error (white measurement noise
  on y gives C = A).
* ``iv``   -- instrumental variables (seed ch. 4 sec. 2): theta =
  (Z^T Phi)^-1 Z^T Y with instruments Z built from noise-free signals (the
  outputs of an auxiliary model driven by the known command), consistent
  when the regressors themselves are measured with noise.
* ``cor_ls`` (correlation.py) -- the two-step COR-LS.

Covariance of theta: ``sigma^2 (Phi^T Phi)^-1`` for white residuals, and the
heteroskedasticity-and-autocorrelation-consistent sandwich of Newey and
West with ``lags`` (the MA order of the equation error: a measured regressor
with white noise makes it MA(1)) for IV and LS on measured signals.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

__all__ = ["Regression", "Fit", "regression", "ls", "rls", "els", "iv", "hac_covariance", "source_covariance",
           "simulate"]


@dataclass
class Regression:
    """Y = Phi theta + e over rows k = first .. last (indices into the signals)."""

    Y: np.ndarray
    Phi: np.ndarray
    rows: np.ndarray           # sample index k of each row
    names: list[str]           # one per column of Phi
    na: int
    nb: tuple[int, ...]
    nk: tuple[int, ...]
    offset: bool


@dataclass
class Fit:
    """An estimated difference equation: theta, its covariance, residuals and loss."""

    theta: np.ndarray
    cov: np.ndarray
    residuals: np.ndarray
    names: list[str]
    na: int
    nb: tuple[int, ...]
    nk: tuple[int, ...]
    nc: int = 0
    offset: bool = False
    method: str = "ls"
    extra: dict = field(default_factory=dict)

    @property
    def loss(self) -> float:
        """V = e^T e / N (the seed's loss function)."""
        return float(self.residuals @ self.residuals / max(1, self.residuals.size))

    @property
    def n_params(self) -> int:
        return int(self.theta.size)

    @property
    def a(self) -> np.ndarray:
        """A(q^-1) coefficients [1, a_1 .. a_na]."""
        return np.r_[1.0, self.theta[:self.na]]

    def b(self, j: int = 0) -> np.ndarray:
        """B_j coefficients as a polynomial in q^-1 including the delay: [0]*nk_j + [b_j0 ..]."""
        start = self.na + sum(self.nb[:j])
        return np.r_[np.zeros(self.nk[j]), self.theta[start:start + self.nb[j]]]

    @property
    def c(self) -> np.ndarray:
        """C(q^-1) of an ARMAX fit [1, c_1 .. c_nc]."""
        start = self.na + sum(self.nb)
        return np.r_[1.0, self.theta[start:start + self.nc]]

    @property
    def constant(self) -> float:
        return float(self.theta[-1]) if self.offset else 0.0

    def std(self) -> np.ndarray:
        return np.sqrt(np.maximum(np.diag(self.cov), 0.0))


def regression(y: np.ndarray, inputs: list[np.ndarray] | np.ndarray, na: int, nb, nk, *,
               offset: bool = False, first: int | None = None) -> Regression:
    """Build the ARX regression of y on the inputs (one array or a list), orders na, nb_j, delays nk_j."""
    us = [np.asarray(inputs, float)] if isinstance(inputs, np.ndarray) and np.ndim(inputs) == 1 else \
        [np.asarray(u, float) for u in inputs]
    nb = (nb,) * len(us) if np.isscalar(nb) else tuple(nb)
    nk = (nk,) * len(us) if np.isscalar(nk) else tuple(nk)
    y = np.asarray(y, float)
    N = y.size
    if any(u.size != N for u in us):
        raise ValueError("regression: the input and output records differ in length")
    start = max([na] + [nk[j] + nb[j] - 1 for j in range(len(us))] + [0])
    if first is not None:
        start = max(start, first)
    rows = np.arange(start, N)
    cols = [-y[rows - i] for i in range(1, na + 1)]
    names = [f"a{i}" for i in range(1, na + 1)]
    for j, u in enumerate(us):
        for i in range(nb[j]):
            cols.append(u[rows - nk[j] - i])
            names.append(f"b{j}_{i}")
    if offset:
        cols.append(np.ones(rows.size))
        names.append("c0")
    Phi = np.column_stack(cols) if cols else np.zeros((rows.size, 0))
    return Regression(y[rows], Phi, rows, names, na, nb, nk, offset)


def hac_covariance(Phi: np.ndarray, Z: np.ndarray, e: np.ndarray, lags: int) -> np.ndarray:
    """Newey-West sandwich (Z^T Phi)^-1 S (Phi^T Z)^-1, S = sum_|l|<=L w_l sum_k z_k e_k e_k+l z_k+l^T."""
    ze = Z * e[:, None]
    S = ze.T @ ze
    for lag in range(1, lags + 1):
        w = 1.0 - lag / (lags + 1.0)
        G = ze[lag:].T @ ze[:-lag]
        S += w * (G + G.T)
    M = np.linalg.inv(Z.T @ Phi)
    return M @ S @ M.T


def _white_cov(Phi: np.ndarray, e: np.ndarray) -> np.ndarray:
    dof = max(1, e.size - Phi.shape[1])
    return (e @ e / dof) * np.linalg.inv(Phi.T @ Phi)


def ls(reg: Regression, *, lags: int = 0) -> Fit:
    """Batch least squares; covariance white (lags = 0) or Newey-West with `lags`."""
    theta = _lstsq(reg.Phi, reg.Y)
    e = reg.Y - reg.Phi @ theta
    cov = _white_cov(reg.Phi, e) if lags == 0 else hac_covariance(reg.Phi, reg.Phi, e, lags)
    return Fit(theta, cov, e, reg.names, reg.na, reg.nb, reg.nk, 0, reg.offset, "ls")


def rls(reg: Regression, *, lam: float = 1.0, p0: float = 1e6, theta0: np.ndarray | None = None) -> Fit:
    """Recursive least squares (forgetting factor lam in (0, 1]); extra['trajectory'] = theta(k)."""
    if not 0.0 < lam <= 1.0:
        raise ValueError(f"rls: forgetting factor must be in (0, 1], got {lam}")
    n = reg.Phi.shape[1]
    th = np.zeros(n) if theta0 is None else np.array(theta0, float)
    P = np.eye(n) * p0
    traj = np.empty((reg.Y.size, n))
    for i in range(reg.Y.size):
        phi = reg.Phi[i]
        Pphi = P @ phi
        k = Pphi / (lam + phi @ Pphi)
        th = th + k * (reg.Y[i] - phi @ th)
        P = (P - np.outer(k, Pphi)) / lam
        traj[i] = th
    e = reg.Y - reg.Phi @ th
    fit = Fit(th, _white_cov(reg.Phi, e), e, reg.names, reg.na, reg.nb, reg.nk, 0, reg.offset, "rls")
    fit.extra["trajectory"] = traj
    fit.extra["lambda"] = lam
    return fit


def _lstsq(A: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Least-squares solution by complete orthogonal factorization (LAPACK gelsy: QR with pivoting)."""
    from scipy.linalg import lstsq
    return lstsq(A, b, lapack_driver="gelsy", check_finite=False)[0]


def els(y: np.ndarray, inputs, na: int, nb, nk, nc: int, *, offset: bool = False, iterations: int = 10,
        tol: float = 1e-8, first: int = 0) -> Fit:
    """ARMAX A y = B u + C e by extended least squares (iterated pseudo-linear regression);
    rows from `first` (or the first row the orders allow)."""
    reg = regression(y, inputs, na, nb, nk, offset=offset, first=max(nc, first))
    theta = _lstsq(reg.Phi, reg.Y)
    e_full = np.zeros(np.asarray(y).size)
    e_full[reg.rows] = reg.Y - reg.Phi @ theta
    Phi_x = reg.Phi
    th_prev = None
    for _ in range(iterations):
        # past residuals e(k-i): the (C - 1) e part of A y = B u + C e, coefficient c_i
        E = np.column_stack([e_full[reg.rows - i] for i in range(1, nc + 1)]) if nc else np.zeros((reg.rows.size, 0))
        Phi_x = np.column_stack([reg.Phi[:, :reg.Phi.shape[1] - (1 if offset else 0)], E]
                                + ([np.ones(reg.rows.size)] if offset else []))
        th = _lstsq(Phi_x, reg.Y)
        e_full[:] = 0.0
        e_full[reg.rows] = reg.Y - Phi_x @ th
        if th_prev is not None and np.max(np.abs(th - th_prev)) < tol * max(1.0, np.max(np.abs(th))):
            break
        th_prev = th
    e = reg.Y - Phi_x @ th
    names = reg.names[:len(reg.names) - (1 if offset else 0)] + [f"c{i}" for i in range(1, nc + 1)] \
        + (["c0"] if offset else [])
    # covariance of the prediction-error estimate: sigma^2 (Psi^T Psi)^-1 with the gradient
    # Psi = the regressors filtered by 1/C(q^-1) (the pseudo-linear regressors themselves underweight
    # the low frequencies where C's zeros lie)
    c_poly = np.r_[1.0, th[na + sum(reg.nb):na + sum(reg.nb) + nc]]
    if nc and np.all(np.abs(np.roots(c_poly)) < 1.0):
        from scipy.signal import lfilter
        Psi = lfilter([1.0], c_poly, Phi_x, axis=0)
        cov = (e @ e / max(1, e.size - Phi_x.shape[1])) * np.linalg.inv(Psi.T @ Psi)
    else:
        cov = _white_cov(Phi_x, e)
    return Fit(th, cov, e, names, na, reg.nb, reg.nk, nc, offset, "els")


def source_covariance(Phi: np.ndarray, Z: np.ndarray, sources) -> np.ndarray:
    """Covariance of an IV estimate whose equation error is e(k) = sum_s F_s(q^-1) v_s(k) with white,
    independent sources v_s of variance sigma_s^2 (sources = [(F_s coefficients, sigma_s^2), ...]):
    Z^T e = sum_s sum_k v_s(k) g_s(k), g_s(k) = sum_j F_s,j z(k + j)."""
    S = np.zeros((Z.shape[1], Z.shape[1]))
    for F, var in sources:
        F = np.atleast_1d(np.asarray(F, float))
        G = np.zeros_like(Z)
        for j, f in enumerate(F):
            if j == 0:
                G += f * Z
            else:
                G[:-j] += f * Z[j:]
        S += var * (G.T @ G)
    M = np.linalg.inv(Z.T @ Phi)
    return M @ S @ M.T


def iv(reg: Regression, Z: np.ndarray, *, lags: int = 1, sources=None) -> Fit:
    """Instrumental-variable estimate with instruments Z (same shape as reg.Phi).

    Covariance: from the equation error's known noise sources (``sources``, see
    source_covariance) when given, else Newey-West with ``lags``."""
    if Z.shape != reg.Phi.shape:
        raise ValueError("iv: the instruments must have one column per regressor")
    theta = np.linalg.solve(Z.T @ reg.Phi, Z.T @ reg.Y)
    e = reg.Y - reg.Phi @ theta
    cov = source_covariance(reg.Phi, Z, sources) if sources else hac_covariance(reg.Phi, Z, e, lags)
    return Fit(theta, cov, e, reg.names, reg.na, reg.nb, reg.nk, 0, reg.offset, "iv")


def simulate(a: np.ndarray, bs: list[np.ndarray], inputs: list[np.ndarray], constant: float = 0.0,
             y0: float | None = None) -> np.ndarray:
    """Noise-free output of A y = sum B_j u_j + c (scipy.signal.lfilter), started at rest at y0
    (default: the steady state of the first input sample)."""
    from scipy.signal import lfilter
    a = np.asarray(a, float)
    out = np.zeros(np.asarray(inputs[0]).size)
    gain_sum = 0.0
    for b, u in zip(bs, inputs):
        u = np.asarray(u, float)
        out += lfilter(b, a, u - u[0])
        gain_sum += np.sum(b) / np.sum(a) * u[0]
    steady = gain_sum + constant / np.sum(a)
    out += steady if y0 is None else y0
    return out
