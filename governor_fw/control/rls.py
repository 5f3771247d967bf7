"""Recursive least squares with a forgetting factor (seed 001: RLS, real-time identification).

The estimator of the self-tuning governor (selftune.py).  For the linear
regression y(k) = phi(k)^T theta + e(k) with n <= RLS_N_MAX parameters, one
step with the forgetting factor lambda (0 < lambda <= 1) is

    eps(k)   = y(k) - phi(k)^T theta(k-1)                 prediction error
    P phi    = P(k-1) phi(k)
    K(k)     = P phi / (lambda + phi^T P phi)             gain vector
    theta(k) = theta(k-1) + K(k) eps(k)
    P(k)     = [P(k-1) - K(k) (P phi)^T] / lambda         covariance

Old data are weighted lambda^j (memory about 1/(1 - lambda) samples), so the
estimate tracks a plant whose parameters change.  Two safeguards keep it
usable when the data carry no information (the unit sits at a steady
operating point):

* covariance bound: when trace(P) would exceed ``trace_max`` the division by
  lambda is skipped (no forgetting at the bound), so P cannot wind up;
* the caller decides whether a sample is exciting enough to be used at all
  (selftune.py's excitation check); a step that is skipped changes nothing.

``rls_step`` also keeps sigma2, the mean of eps^2 (the plain mean over the
first 1/(1 - lambda) steps, then exponentially weighted with 1 - lambda): the
noise variance estimate, so sigma2 * P(i, i) is the variance of theta_i.  P is kept symmetric by using only its upper triangle's update and
mirroring it (the way the C port writes it).

C equivalent: ``typedef struct { uint8_t n; double theta[4], P[4][4], pphi[4],
lambda, p0, trace_max, sigma2, eps; uint32_t updates; } rls_t;`` with
``rls_init`` / ``rls_reset`` / ``rls_step``; all arrays are in the record, the
step allocates nothing and has a fixed cost (n^2 multiply-adds), and it never
raises: a non-finite input or a non-positive denominator leaves the record as
it was and returns 0 (only the work vector pphi may have changed).  The C port:
governor_fw/c/gfw_rls.{h,c}.
"""

from __future__ import annotations

__all__ = ["RlsState", "RLS_N_MAX", "rls_check", "rls_init", "rls_reset", "rls_step", "rls_trace"]

RLS_N_MAX = 4
_U32 = 0xFFFFFFFF


class RlsState:
    """State record of one RLS estimator (see the module docstring)."""

    __slots__ = ("n", "theta", "P", "phi", "pphi", "forgetting", "p0", "trace_max", "sigma2",
                 "eps", "updates")

    def __init__(self) -> None:
        self.n = RLS_N_MAX                                   # number of parameters in use
        self.theta = [0.0] * RLS_N_MAX                       # estimate theta
        self.P = [[0.0] * RLS_N_MAX for _ in range(RLS_N_MAX)]   # covariance (scaled by sigma^2)
        self.phi = [0.0] * RLS_N_MAX                         # regressor of the next step (the caller fills it)
        self.pphi = [0.0] * RLS_N_MAX                        # work vector P phi
        self.forgetting = 1.0                                # lambda
        self.p0 = 1.0e3                                      # initial covariance P(0) = p0 I
        self.trace_max = 4.0e3                               # covariance bound on trace(P)
        self.sigma2 = 0.0                                    # EW mean of eps^2 (noise variance), units of y^2
        self.eps = 0.0                                       # last prediction error, units of y
        self.updates = 0                                     # steps taken since the reset (uint32, wraps)


def rls_check(n: int, forgetting: float, p0: float, trace_max: float) -> None:
    """The checks of :func:`rls_init`, in its order, writing nothing (ValueError names the
    argument): n: parameters, 1..RLS_N_MAX; forgetting lambda in [0.5, 1]; p0 > 0 (P(0) = p0 I);
    trace_max >= n p0 (the covariance bound); all finite."""
    if isinstance(n, bool) or not isinstance(n, int) or not 1 <= n <= RLS_N_MAX:
        raise ValueError(f"rls n: must be an integer 1..{RLS_N_MAX}, got {n!r}")
    for name, v in (("forgetting", forgetting), ("p0", p0), ("trace_max", trace_max)):
        if isinstance(v, bool) or not isinstance(v, (int, float)) or v - v != 0.0:
            raise ValueError(f"rls {name}: must be a finite number, got {v!r}")
    if not 0.5 <= forgetting <= 1.0:
        raise ValueError(f"rls forgetting: must be in [0.5, 1], got {forgetting!r}")
    if not p0 > 0.0:
        raise ValueError(f"rls p0: must be > 0, got {p0!r}")
    if trace_max < n * p0:
        raise ValueError(f"rls trace_max: must be >= n p0 = {n * p0!r} (the initial trace), got {trace_max!r}")


def rls_init(st: RlsState, n: int, forgetting: float, p0: float, trace_max: float,
             theta0=None) -> None:
    """Configure ``st`` and reset it.  Outside the tick: it validates first (:func:`rls_check`,
    ValueError naming the argument; a refusal writes nothing).  theta0: initial estimate
    (default zeros)."""
    rls_check(n, forgetting, p0, trace_max)
    st.n = n
    st.forgetting = float(forgetting)
    st.p0 = float(p0)
    st.trace_max = float(trace_max)
    rls_reset(st, theta0)


def rls_reset(st: RlsState, theta0=None) -> None:
    """theta = theta0 (or 0), P = p0 I, sigma2 = 0, no updates.  theta0 is read, not kept."""
    n = st.n
    P = st.P
    for i in range(RLS_N_MAX):
        st.theta[i] = float(theta0[i]) if theta0 is not None and i < n else 0.0
        st.phi[i] = 0.0
        st.pphi[i] = 0.0
        row = P[i]
        for j in range(RLS_N_MAX):
            row[j] = st.p0 if (i == j and i < n) else 0.0
    st.sigma2 = 0.0
    st.eps = 0.0
    st.updates = 0


def rls_trace(st: RlsState) -> float:
    """trace(P)."""
    P = st.P
    s = 0.0
    for i in range(st.n):
        s += P[i][i]
    return s


def rls_step(st: RlsState, y: float) -> int:
    """One RLS step with the regressor in ``st.phi[:n]`` and the measurement ``y``.

    Returns 1 when the estimate was updated, 0 when the step was refused (a
    non-finite input, or a denominator lambda + phi^T P phi that is not
    positive): the record is then unchanged.
    """
    n = st.n
    phi = st.phi
    P = st.P
    pphi = st.pphi
    theta = st.theta
    lam = st.forgetting
    # prediction error and P phi
    yhat = 0.0
    for i in range(n):
        yhat += phi[i] * theta[i]
    eps = y - yhat
    if eps - eps != 0.0:
        return 0
    den = lam
    for i in range(n):
        row = P[i]
        s = 0.0
        for j in range(n):
            s += row[j] * phi[j]
        pphi[i] = s
        den += phi[i] * s
    if not den > 0.0 or den - den != 0.0:
        return 0
    inv = 1.0 / den
    # theta += K eps, K = P phi / den
    for i in range(n):
        theta[i] += pphi[i] * inv * eps
    # P = (P - P phi phi^T P / den) / lambda, upper triangle then mirrored; no forgetting at the bound
    tr = 0.0
    for i in range(n):
        tr += P[i][i] - pphi[i] * pphi[i] * inv
    scale = 1.0 / lam if tr / lam <= st.trace_max else 1.0
    for i in range(n):
        row = P[i]
        ki = pphi[i] * inv
        for j in range(i, n):
            v = (row[j] - ki * pphi[j]) * scale
            row[j] = v
            P[j][i] = v
    st.eps = eps
    st.updates = (st.updates + 1) & _U32
    # sigma2: the mean of eps^2 over the first steps, then EW with the weight 1 - lambda
    w = 1.0 - lam
    if st.updates > 0 and st.updates * w < 1.0:
        w = 1.0 / st.updates
    st.sigma2 += w * (eps * eps - st.sigma2)
    return 1
