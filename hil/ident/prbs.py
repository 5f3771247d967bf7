r"""The test signal: binary M-sequence (PRBS) and its known autocorrelation (seed 001 ch. 2 sec. 3).

The firmware's identification test (governor_fw/control/prbs.py) runs the
recurrence of ``scipy.signal.max_len_seq`` with its default taps: bit j of
the register's initial value ``seed`` is ``state[j]``; each bit is held for
``clock`` control periods and emitted as +a (1) or -a (0).  The bench side
regenerates the same sequence here from the test's parameters (IDENT_N,
IDENT_CLOCK, IDENT_AMP, IDENT_SEED) -- the plant process and the firmware
never share code, they share this definition.

Properties used by the correlation analysis (N = 2^n - 1 bits, clock dt):
over one period the sequence holds 2^(n-1) ones and 2^(n-1) - 1 zeros, and
its periodic autocorrelation at the clock rate is

    R_uu(0) = a^2,   R_uu(j) = -a^2 / N   (j = 1 .. N - 1),

i.e. nearly a discrete impulse: the cross-correlation R_uy(j) is, to within
a constant, (N + 1) a^2 / N times the pulse response g(j).
"""
from __future__ import annotations

import numpy as np
from scipy.signal import max_len_seq

__all__ = ["period_bits", "bits", "signal", "autocorrelation", "excitation_order", "REGISTER_RANGE"]

REGISTER_RANGE = (3, 16)   # register lengths the firmware accepts (IDENT_N)


def period_bits(n: int) -> int:
    """Period N = 2^n - 1 of an n-bit M-sequence."""
    return (1 << n) - 1


def _state(n: int, seed: int) -> np.ndarray:
    if not REGISTER_RANGE[0] <= n <= REGISTER_RANGE[1]:
        raise ValueError(f"register length n must be {REGISTER_RANGE[0]}..{REGISTER_RANGE[1]}, got {n}")
    if not 1 <= seed <= period_bits(n):
        raise ValueError(f"seed must be 1..{period_bits(n)} for an {n}-bit register, got {seed}")
    return np.array([(seed >> j) & 1 for j in range(n)], dtype=np.int8)


def bits(n: int, seed: int, count: int) -> np.ndarray:
    """The first `count` bits (+1 / -1) of the M-sequence from register `seed`."""
    seq, _ = max_len_seq(n, state=_state(n, seed), length=count)
    return seq.astype(float) * 2.0 - 1.0


def signal(n: int, clock: int, amplitude: float, seed: int, ticks: int) -> np.ndarray:
    """Per-tick test signal (+-amplitude), each bit held `clock` ticks, from the first tick of the test."""
    count = -(-ticks // clock)
    return np.repeat(bits(n, seed, count) * amplitude, clock)[:ticks]


def autocorrelation(n: int, amplitude: float = 1.0) -> np.ndarray:
    """Periodic autocorrelation R_uu(j), j = 0 .. N-1, of the M-sequence at the clock rate."""
    N = period_bits(n)
    r = np.full(N, -amplitude ** 2 / N)
    r[0] = amplitude ** 2
    return r


def excitation_order(u: np.ndarray, max_order: int = 12, rcond: float = 1e-3) -> int:
    """Order of persistent excitation of u (seed 001 ch. 3 sec. 3): the largest n <= max_order for
    which the n x n autocovariance (Toeplitz) matrix of u is positive definite (smallest over largest
    eigenvalue above rcond: the sample autocovariance of a rank-deficient signal such as a sine keeps
    finite-sample eigenvalues of order 1/N, well under 1e-3).  0 for a constant signal."""
    x = np.asarray(u, float)
    x = x - x.mean()
    N = x.size
    if N < 2 or not np.any(np.abs(x) > 1e-12):
        return 0
    r = np.array([x[:N - k] @ x[k:] / N for k in range(max_order)])
    from scipy.linalg import toeplitz
    order = 0
    for n in range(1, max_order + 1):
        ev = np.linalg.eigvalsh(toeplitz(r[:n]))
        if ev[0] <= rcond * ev[-1]:
            break
        order = n
    return order
