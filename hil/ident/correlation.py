r"""Correlation analysis (COR) and the two-step COR-LS (seed 001 ch. 2 sec. 4, ch. 4 sec. 4).

With the M-sequence input u (amplitude a, N bits per period, clock dt) and
the output y sampled once per bit, in the periodic steady state

    R_uy(j) = (1/N) sum_k u(k - j) y(k) = sum_i R_uu(j - i) g(i)
            = a^2 (N + 1)/N g(j) - a^2/N sum_i g(i)      (+ an offset term)

so the pulse response of the clock-rate system is

    g(j) = N / ((N + 1) a^2) [R_uy(j) - R_uy(tail)]

with R_uy(tail) the level of R_uy where g has died out (the constant and
the operating-point offset cancel in the difference; the period must be
longer than the settling time, otherwise g aliases).  The first period of
the record is the transient and is not used; the remaining whole periods
are averaged, and their spread gives the standard error of g(j).

COR-LS (seed ch. 4 sec. 4): the difference equation A y = B u holds for the
correlation functions too, R_uy(k) + sum a_i R_uy(k-i) = sum b_j R_uu(k-j),
and LS on these equations (k = 1 .. M) gives a, b with the noise averaged
out in the correlation step.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from hil.ident.prbs import autocorrelation, period_bits

__all__ = ["CorResult", "cor_impulse", "cor_ls", "cross_correlation"]


@dataclass
class CorResult:
    g: np.ndarray          # pulse response g(0) .. g(N-1) at the clock rate
    stderr: np.ndarray     # standard error of each g(j) from the spread over periods (nan with one period)
    r_uy: np.ndarray       # averaged periodic cross-correlation R_uy(j)
    dt: float              # clock period, s
    periods: int           # periods averaged
    tail: float            # R_uy level subtracted

    @property
    def step(self) -> np.ndarray:
        """Step response of the clock-rate system (cumulative sum of g)."""
        return np.cumsum(self.g)


def cross_correlation(u: np.ndarray, y: np.ndarray, N: int) -> np.ndarray:
    """Periodic R_uy(j) = (1/N) sum_k u(k - j) y(k) over one period (u, y of length N), by FFT."""
    U = np.fft.rfft(u, N)
    Y = np.fft.rfft(y, N)
    return np.fft.irfft(np.conj(U) * Y, N) / N


def cor_impulse(u_bits: np.ndarray, y_bits: np.ndarray, n: int, amplitude: float, dt: float,
                skip_periods: int = 1, tail_fraction: float = 0.25) -> CorResult:
    """Pulse response by correlation with the M-sequence.

    u_bits: the test signal, one sample per bit (+-amplitude); y_bits: the output sampled at
    the end of each bit (y of bit k reflects inputs up to bit k-1 ... so g(0) ~ 0 for a strictly
    proper plant); both start at the first bit of the test.  ValueError if fewer than
    skip_periods + 1 whole periods are recorded."""
    N = period_bits(n)
    P = min(u_bits.size, y_bits.size) // N - skip_periods
    if P < 1:
        raise ValueError(f"correlation analysis needs {skip_periods + 1} whole PRBS periods "
                         f"({(skip_periods + 1) * N} bits); the record holds {min(u_bits.size, y_bits.size)}")
    rs = []
    for p in range(skip_periods, skip_periods + P):
        sl = slice(p * N, (p + 1) * N)
        rs.append(cross_correlation(u_bits[sl], y_bits[sl], N))
    rs = np.array(rs)
    r = rs.mean(axis=0)
    ntail = max(1, int(N * tail_fraction))
    scale = N / ((N + 1) * amplitude ** 2)
    tails = rs[:, N - ntail:].mean(axis=1)
    g_each = (rs - tails[:, None]) * scale
    g = g_each.mean(axis=0)
    stderr = g_each.std(axis=0, ddof=1) / np.sqrt(P) if P > 1 else np.full(N, np.nan)
    return CorResult(g, stderr, r, dt, P, float(tails.mean()))


def cor_ls(cor: CorResult, n_bits: int, amplitude: float, na: int, nb: int, lags: int | None = None):
    """COR-LS: a (length na+1, a[0] = 1) and b (length nb+1, b[0] = 0: one-bit delay) of the
    clock-rate difference equation, by LS on the correlation equations k = 1 .. lags."""
    N = period_bits(n_bits)
    r_uu = autocorrelation(n_bits, amplitude)
    r = cor.r_uy - cor.tail            # the constant drops out of the equations as it does from g
    r_uu = r_uu - r_uu[N // 2]         # same reference for the input side
    L = lags or N // 2
    rows, rhs = [], []
    for k in range(1, L):          # the correlation functions are periodic: r(-i) = r(N - i)
        rows.append(np.r_[[-r[(k - i) % N] for i in range(1, na + 1)], [r_uu[(k - j) % N] for j in range(1, nb + 1)]])
        rhs.append(r[k])
    theta, *_ = np.linalg.lstsq(np.array(rows), np.array(rhs), rcond=None)
    return np.r_[1.0, theta[:na]], np.r_[0.0, theta[na:]]
