r"""Model conversions of seed 001 ch. 1 sec. 2, discrete -> continuous.

* ``zoh_to_continuous``: the inverse of the zero-order-hold discretization
  (eq. 1-2-13, A = e^{F T}, B = int_0^T e^{F t} dt G).  The pulse transfer
  function B(z^-1)/A(z^-1) is realized in controllable canonical form
  (eq. 1-2-18, scipy.signal.tf2ss), and the block matrix
  [[A, B], [0, I]] = exp([[F, G], [0, 0]] T) is inverted with the principal
  matrix logarithm (scipy.linalg.logm); (F, G, C, D) -> G(s) by
  scipy.signal.ss2tf.  Exact for a plant driven through a ZOH (the governor's
  D/A holds the command over each period).  A discrete pole on the
  negative real axis (or at 0) has no real logarithm: the discrete model
  has no continuous ZOH equivalent -- a non-physical fit.
* ``tustin_to_continuous``: the bilinear inverse z^-1 = (2 - T s)/(2 + T s)
  (eq. 1-2-4) of a discrete model whose input enters as the trapezoid
  (u(k) + u(k-1))/2, i.e. a smooth, measured input rather than a held one.
* ``hankel_realization``: the pulse transfer function (eq. 1-2-24) from the
  pulse response g(1) .. g(2n) by the Hankel equations 1-2-26 and 1-2-27.
* ``propagate``: the delta method, value and covariance of f(theta) from
  theta's covariance with a numerical Jacobian (central differences).
"""
from __future__ import annotations

import numpy as np
from numpy.polynomial import polynomial as P
from scipy import linalg, signal

__all__ = ["NonPhysicalFit", "zoh_to_continuous", "tustin_to_continuous", "hankel_realization",
           "continuous_to_zoh", "propagate", "normalize"]


class NonPhysicalFit(ValueError):
    """A discrete model with no physical continuous counterpart (pole on the negative real axis,
    unstable, a negative time constant ...); the message says which and what to change."""


def normalize(num: np.ndarray, den: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Strip leading zeros and make the denominator's trailing (s^0) coefficient 1 if non-zero, else
    its leading one."""
    num = np.trim_zeros(np.atleast_1d(np.asarray(num, float)), "f")
    den = np.trim_zeros(np.atleast_1d(np.asarray(den, float)), "f")
    if num.size == 0:
        num = np.zeros(1)
    k = den[-1] if abs(den[-1]) > 1e-14 * np.max(np.abs(den)) else den[0]
    return num / k, den / k


def _zpoly(c_qinv: np.ndarray, n: int) -> np.ndarray:
    """Coefficients in q^-1 (c0 + c1 q^-1 + ...) -> polynomial in z of degree n (highest first)."""
    out = np.zeros(n + 1)
    out[:c_qinv.size] = c_qinv
    return out


def zoh_to_continuous(a: np.ndarray, b: np.ndarray, T: float) -> tuple[np.ndarray, np.ndarray, float]:
    """(num, den, dead time) of the continuous G(s) whose ZOH discretization at T is b(q^-1)/a(q^-1).

    a = [1, a_1 .. a_n], b = [b_0, b_1, ..]: leading zeros of b beyond the first are whole-sample
    dead time (returned in s).  NonPhysicalFit for poles with no real logarithm or |z| >= 1."""
    a = np.asarray(a, float)
    b = np.asarray(b, float)
    n = a.size - 1
    if n < 1:
        raise ValueError("zoh_to_continuous: the model needs at least one pole")
    # whole-sample delays beyond the ZOH's own one: dead time
    lead = 0
    while lead < b.size - 1 and b[lead] == 0.0:
        lead += 1
    extra = max(0, lead - 1)
    bb = b[extra:]
    if bb.size > n + 1:
        raise ValueError("zoh_to_continuous: more numerator than denominator coefficients (improper)")
    poles = np.roots(a)
    for z in poles:
        if abs(z) >= 1.0:
            raise NonPhysicalFit(f"discrete pole {z:.4g} is on or outside the unit circle (unstable fit)")
        if abs(z.imag) < 1e-12 and z.real <= 0.0:
            raise NonPhysicalFit(f"discrete pole {z.real:.4g} is on the negative real axis: no continuous "
                                 "ZOH equivalent (a sampled lag has 0 < z < 1)")
    numz = np.trim_zeros(_zpoly(bb, n), "f")
    Ad, Bd, Cd, Dd = signal.tf2ss(numz if numz.size else np.zeros(1), _zpoly(a, n))
    m = Bd.shape[1]
    M = np.zeros((n + m, n + m))
    M[:n, :n] = Ad
    M[:n, n:] = Bd
    M[n:, n:] = np.eye(m)
    L = linalg.logm(M) / T
    if np.max(np.abs(L.imag)) > 1e-8 * max(1.0, np.max(np.abs(L.real))):
        raise NonPhysicalFit("the ZOH inverse (matrix logarithm) is not real: no continuous equivalent")
    L = L.real
    F, G = L[:n, :n], L[:n, n:]
    num, den = signal.ss2tf(F, G, Cd, Dd)
    num, den = normalize(num[0], den)
    return num, den, extra * T


def continuous_to_zoh(num, den, T: float) -> tuple[np.ndarray, np.ndarray]:
    """ZOH discretization (scipy.signal.cont2discrete) -> (a, b) in powers of q^-1, a[0] = 1."""
    numd, dend, _ = signal.cont2discrete((np.atleast_1d(num), np.atleast_1d(den)), T, method="zoh")
    numd = np.atleast_2d(numd)[0]
    n = dend.size - 1
    b = np.zeros(n + 1)
    b[n + 1 - numd.size:] = numd
    return dend / dend[0], b / dend[0]


def tustin_to_continuous(a: np.ndarray, b: np.ndarray, T: float) -> tuple[np.ndarray, np.ndarray]:
    """(num, den) of G(s) from the discrete b(q^-1)/a(q^-1) by z^-1 = (2 - T s)/(2 + T s)."""
    a = np.asarray(a, float)
    b = np.asarray(b, float)
    n = max(a.size, b.size) - 1
    lo = np.array([2.0, -T])   # 2 - T s (ascending powers of s)
    hi = np.array([2.0, T])    # 2 + T s

    def sub(c):
        acc = np.zeros(1)
        for i, ci in enumerate(c):
            term = ci * P.polymul(P.polypow(lo, i), P.polypow(hi, n - i))
            acc = P.polyadd(acc, term)
        return acc[::-1]       # highest power first

    return normalize(sub(b), sub(a))


def hankel_realization(g: np.ndarray, n: int) -> tuple[np.ndarray, np.ndarray]:
    """(a, b) of G(z) = (b_1 z^-1 + .. + b_n z^-n)/(1 + a_1 z^-1 + .. + a_n z^-n) from g(1) .. g(2n)
    (g[0] is g(0) and must be ~0: a strictly proper pulse transfer function), seed eqs. 1-2-26/27."""
    g = np.asarray(g, float)
    if g.size < 2 * n + 1:
        raise ValueError(f"hankel_realization: order {n} needs g(1) .. g({2 * n})")
    H = linalg.hankel(g[1:n + 1], g[n:2 * n])
    rhs = -g[n + 1:2 * n + 1]
    a_rev = np.linalg.solve(H, rhs)     # [a_n, .., a_1]
    a = np.r_[1.0, a_rev[::-1]]
    Lo = linalg.toeplitz(a[:n], np.r_[1.0, np.zeros(n - 1)])
    bvec = Lo @ g[1:n + 1]
    return a, np.r_[0.0, bvec]


def propagate(f, theta: np.ndarray, cov: np.ndarray, rel_step: float = 1e-6) -> tuple[np.ndarray, np.ndarray]:
    """Delta method: (f(theta), J cov J^T) with J the central-difference Jacobian of f."""
    theta = np.asarray(theta, float)
    y0 = np.atleast_1d(np.asarray(f(theta), float))
    J = np.zeros((y0.size, theta.size))
    for i in range(theta.size):
        h = rel_step * max(abs(theta[i]), 1e-3)
        tp = theta.copy()
        tm = theta.copy()
        tp[i] += h
        tm[i] -= h
        J[:, i] = (np.atleast_1d(f(tp)) - np.atleast_1d(f(tm))) / (2.0 * h)
    return y0, J @ cov @ J.T
