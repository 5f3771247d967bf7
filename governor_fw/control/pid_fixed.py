"""Fixed-point PID kernels (int32, Q2.29): the three forms of :mod:`pid`.

Number formats (identical in ``governor_fw/c/governor_pid.c``):

* Signals and states (e, y, integral, output, accumulator, limits, slew per
  step): int32 **Q2.29**, value = q / 2^29, range [-4, 4) pu, LSB
  2^-29 = 1.86e-9 pu.  Per-unit governor signals live in [-1, 1] (stroke
  0..1, speed error a few %), so Q2.29 leaves 2 bits of headroom for sums
  like P + I + D and e(k) + e(k-1), and the fine LSB keeps the integral
  moving: with Kp = 2, T = 20 ms, T_I = 10 s an error of 1e-5 pu still adds
  ~20 LSB per step to the integral (in Q16.16 it would add nothing).
* Saturation is symmetric, to +/-Q_MAX = +/-(2^31 - 1).  INT32_MIN
  (``Q_INVALID``) is reserved to mean "no valid sample", the fixed-point
  NaN: an input equal to it sets ``fault`` exactly as a NaN does in the
  double kernels.  :func:`to_q` maps non-finite floats to it.
* Coefficients Kp, KI = Kp T/(2 T_I), KD = Kp T_D/T: computed once in double
  at configuration (exactly as the double kernels do), then stored as an
  int32 mantissa m with its own right shift s, c = m 2^-s (format
  Q(31-s).s), normalised so 2^29 <= |m| <= 2^30 (30 significant bits,
  relative error <= 2^-30) with 0 <= s <= 62 (coefficients below 2^-33 keep
  fewer bits; |c| >= 2^30 is refused).  One format for all three would not
  do: KI spans ~1e-5..1 and KD ~0..5000 for Kp up to ~20, T = 10..20 ms.
* Product (C: ``gpid_mulq``): ``sat32(((int64)m * x + 2^(s-1)) >> s)``; the
  int64 product is below 2^62 so nothing overflows; Python's ``>>`` on ints
  is a floor shift and the C floors with unsigned shifts (``floor_shift``),
  so rounding is half up (towards +inf) in both.  Sums are formed in int64 (Python int) and
  saturated to int32 where C stores them in int32.
* Float -> Q conversion (configuration only): ``floor(x * 2^29 + 0.5)`` in
  double, saturated; non-finite -> Q_INVALID.  The C kernels
  (``governor_pid_q.c``) are integer-only: this module computes their whole
  configuration offline (``python -m tests.golden.qconfig`` emits it as a
  ``const gpid_config_q_t``).

Semantics (limits, slew, anti-windup, ``set_gains``, ``track``, ``fault``)
are those of the double kernels in :mod:`governor_fw.control.pid`; the
constructors take the same float arguments (pu, s, pu/s) and refuse what the
format cannot hold: finite limits outside (-4, 4), a slew below 1 LSB per
step, a follow band below 1 LSB, a coefficient >= 2^30.  ``step()`` takes
and returns Q2.29 ints; ``accumulator``, ``output``, ``command`` and
``integral`` are Q2.29 ints.

Quantization: with inputs already in Q2.29 the fixed kernels track the
double kernels within (per step) 0.5 LSB per product plus 2^-30 relative
coefficient error; errors add (clamps do not amplify them).  The tests
check the bound stated in ``tests/test_pid_fixed.py``.
"""

from __future__ import annotations

import math

from governor_fw.control.pid import (
    _check_gains,
    _check_limits,
    _check_period,
    _num,
    pid_coefficients,
)

__all__ = [
    "Q_FRAC", "Q_ONE", "Q_MAX", "Q_INVALID", "LSB",
    "sat32", "mulq", "to_q", "from_q", "coef_q",
    "PositionalPIDFixed", "IncrementalPIDFixed", "PseudoIncrementalPIDFixed",
]

Q_FRAC = 29
Q_ONE = 1 << Q_FRAC            # 1.0 pu
Q_MAX = (1 << 31) - 1          # INT32_MAX
Q_INVALID = -(1 << 31)         # INT32_MIN: no valid sample
LSB = 2.0 ** -Q_FRAC           # pu


def sat32(x: int) -> int:
    """Saturate an int64 value to the symmetric int32 range [-Q_MAX, Q_MAX] (C: gpid_sat32)."""
    if x > Q_MAX:
        return Q_MAX
    if x < -Q_MAX:
        return -Q_MAX
    return x


def mulq(m: int, s: int, x: int) -> int:
    """Coefficient (m, s) times Q2.29 x, rounded half up, saturated (C: gpid_mulq)."""
    p = m * x
    if s > 0:
        p = (p + (1 << (s - 1))) >> s
    return sat32(p)


def to_q(x: float) -> int:
    """pu float -> Q2.29 int: floor(x 2^29 + 0.5), saturated; non-finite -> Q_INVALID."""
    if not math.isfinite(x):
        return Q_INVALID
    v = x * 536870912.0 + 0.5
    # C: floor(v) >= 2147483647.0 / floor(v) <= -2147483647.0, tested before
    # floor() here because Python's floor() of an infinite product raises
    if v >= 2147483647.0:
        return Q_MAX
    if v < -2147483646.0:
        return -Q_MAX
    return math.floor(v)


def from_q(q: int) -> float:
    """Q2.29 int -> pu float (exact); Q_INVALID -> NaN."""
    if q == Q_INVALID:
        return math.nan
    return q * LSB


def coef_q(c: float) -> tuple[int, int]:
    """Coefficient -> (mantissa m, right shift s), c ~ m 2^-s (C: gpid_coef_q_t, made offline).

    Raises ValueError when |c| >= 2^30 or c is not finite.
    """
    if not math.isfinite(c):
        raise ValueError(f"coefficient {c!r} is not finite")
    if c == 0.0:
        return 0, 0
    f, ex = math.frexp(c)
    s = 30 - ex
    if s < 0:
        raise ValueError(f"coefficient {c!r} too large for the fixed-point format (|c| >= 2^30)")
    if s > 62:
        return math.floor(math.ldexp(c, 62) + 0.5), 62
    return math.floor(math.ldexp(f, 30) + 0.5), s


def _limit_q(owner: str, name: str, x: float) -> int:
    if x == math.inf:
        return Q_MAX
    if x == -math.inf:
        return -Q_MAX
    if not (-4.0 < x < 4.0):
        raise ValueError(f"{owner}: {name}={x!r} pu outside the Q2.29 range (-4, 4)")
    return to_q(x)


def _slew_q(owner: str, rate_max: float, period: float) -> int:
    if rate_max == math.inf:
        return Q_MAX
    q = to_q(rate_max * period)
    if q < 1:
        raise ValueError(
            f"{owner}: rate_max*period = {rate_max * period!r} pu is below 1 LSB of Q2.29"
        )
    return q


class _FixedCore:
    """Configuration shared by the three fixed-point forms."""

    __slots__ = (
        "kp_m", "kp_s", "kp_r",      # Kp mantissa, shift, rounding constant 2^(s-1) (0 if s = 0)
        "ki_m", "ki_s", "ki_r",
        "kd_m", "kd_s", "kd_r",
        "period",                    # s
        "out_min", "out_max",        # Q2.29
        "dmax",                      # Q2.29 per step, Q_MAX = no limit
        "e_prev", "de_prev",         # Q2.29
        "fault", "fresh",
    )

    def _configure(self, kp, ti, td, period, out_min, out_max, rate_max) -> None:
        owner = type(self).__name__
        period = _check_period(owner, period)
        kp, ti, td = _check_gains(owner, kp, ti, td)
        out_min, out_max, rate_max = _check_limits(owner, out_min, out_max, rate_max)
        qmin = _limit_q(owner, "out_min", out_min)
        qmax = _limit_q(owner, "out_max", out_max)
        dmax = _slew_q(owner, rate_max, period)
        coefs = self._coefs(owner, kp, ti, td, period)
        self.period = period
        self.out_min = qmin
        self.out_max = qmax
        self.dmax = dmax
        self._set_coefs(coefs)
        self._forget()

    @staticmethod
    def _coefs(owner, kp, ti, td, period):
        kp, ki, kd = pid_coefficients(kp, ti, td, period)
        try:
            return coef_q(kp), coef_q(ki), coef_q(kd)
        except ValueError as exc:
            raise ValueError(f"{owner}: {exc} (kp={kp!r}, ki={ki!r}, kd={kd!r})") from None

    def _set_coefs(self, coefs) -> None:
        (self.kp_m, self.kp_s), (self.ki_m, self.ki_s), (self.kd_m, self.kd_s) = coefs
        self.kp_r = (1 << (self.kp_s - 1)) if self.kp_s > 0 else 0
        self.ki_r = (1 << (self.ki_s - 1)) if self.ki_s > 0 else 0
        self.kd_r = (1 << (self.kd_s - 1)) if self.kd_s > 0 else 0

    def _new_coefs(self, kp, ti, td):
        owner = type(self).__name__
        kp, ti, td = _check_gains(owner, kp, ti, td)
        return self._coefs(owner, kp, ti, td, self.period)

    def _forget(self) -> None:
        """Seed's initial history: e(-1) = e(-2) = 0, no fault."""
        self.e_prev = 0
        self.de_prev = 0
        self.fault = False
        self.fresh = False

    def _clamp_track(self, y: int) -> int:
        if y > self.out_max:
            y = self.out_max
        if y < self.out_min:
            y = self.out_min
        return y

    def _initial(self) -> int:
        return self._clamp_track(0)


class _Y0LawFixed(_FixedCore):
    """Y0(k) of the positional law in Q2.29, with its limits and anti-windup.

    One law for :class:`PositionalPIDFixed` (``output``) and
    :class:`PseudoIncrementalPIDFixed` (``command``, plus the follow-band
    integral stop), as :class:`governor_fw.control.pid._Y0Law` in double.
    """

    __slots__ = ("integral",)          # Q2.29

    def set_gains(self, kp: float, ti: float, td: float) -> None:
        """New Kp, T_I (s), T_D (s); the integral keeps P + I + D at the last sample."""
        coefs = self._new_coefs(kp, ti, td)
        (pm, ps), _, (dm, ds) = coefs
        e1 = self.e_prev
        de1 = self.de_prev
        self.integral = sat32(self.integral
                              + mulq(self.kp_m, self.kp_s, e1) + mulq(self.kd_m, self.kd_s, de1)
                              - mulq(pm, ps, e1) - mulq(dm, ds, de1))
        self._set_coefs(coefs)

    def _law(self, e: int, yp: int, stop: int) -> int:
        """Y0(k) (Q2.29) for a valid e(k), given Y0(k-1) = yp; updates the history.

        ``stop``: 0 integrate freely; +1 the integral may not rise, -1 it may
        not fall (pseudo-incremental follow band).
        """
        kp_m = self.kp_m
        kp_s = self.kp_s
        kp_r = self.kp_r
        if self.fault or self.fresh:        # bumpless resume from the held command
            e1 = e
            integ = sat32(yp - sat32((kp_m * e + kp_r) >> kp_s))
            self.fault = False
            self.fresh = False
        else:
            e1 = self.e_prev
            integ = self.integral
        de = sat32(e - e1)
        p = sat32((kp_m * e + kp_r) >> kp_s)
        d = sat32((self.kd_m * de + self.kd_r) >> self.kd_s)
        ic = sat32(integ + sat32((self.ki_m * sat32(e + e1) + self.ki_r) >> self.ki_s))
        if stop:                            # follow band: no integration one way
            if stop > 0:
                if ic > integ:
                    ic = integ
            elif ic < integ:
                ic = integ
        u = p + ic + d                      # int64 in C
        # limit and anti-windup (see pid.py)
        dmax = self.dmax
        hi = sat32(yp + dmax)
        if hi > self.out_max:
            hi = self.out_max
        lo = sat32(yp - dmax)
        if lo < self.out_min:
            lo = self.out_min
        if u > hi:
            lim = sat32(hi - p - d)
            m = lim if lim > integ else integ
            if m < ic:
                ic = m
            u = hi
        elif u < lo:
            lim = sat32(lo - p - d)
            m = lim if lim < integ else integ
            if m > ic:
                ic = m
            u = lo
        self.integral = ic
        self.e_prev = e
        self.de_prev = de
        return u


class PositionalPIDFixed(_Y0LawFixed):
    """Positional PID in Q2.29: ``step(e_q) -> Y0_q`` (see :class:`pid.PositionalPID`)."""

    __slots__ = ("output",)            # Y0(k-1), Q2.29

    def __init__(self, kp: float, ti: float, td: float, period: float, *,
                 out_min: float = -math.inf, out_max: float = math.inf,
                 rate_max: float = math.inf) -> None:
        self._configure(kp, ti, td, period, out_min, out_max, rate_max)
        self.reset()

    def reset(self) -> None:
        self._forget()
        self.integral = 0
        self.output = self._initial()

    def track(self, y: int) -> None:
        if y == Q_INVALID:
            self.fault = True
            return
        self.output = self._clamp_track(y)
        self.fresh = True

    def step(self, e: int) -> int:
        """e(k) in Q2.29 -> Y0(k) in Q2.29 (held, with ``fault`` set, if e is Q_INVALID)."""
        if e < -Q_MAX or e > Q_MAX:          # int32: only Q_INVALID can be out of range
            self.fault = True
            return self.output
        u = self._law(e, self.output, 0)
        self.output = u
        return u


class IncrementalPIDFixed(_FixedCore):
    """Incremental PID in Q2.29: ``step(e_q) -> dY0_q``; ``accumulator`` is Q2.29."""

    __slots__ = ("accumulator",)

    def __init__(self, kp: float, ti: float, td: float, period: float, *,
                 out_min: float = -math.inf, out_max: float = math.inf,
                 rate_max: float = math.inf) -> None:
        self._configure(kp, ti, td, period, out_min, out_max, rate_max)
        self.reset()

    def reset(self) -> None:
        self._forget()
        self.accumulator = self._initial()

    def set_gains(self, kp: float, ti: float, td: float) -> None:
        self._set_coefs(self._new_coefs(kp, ti, td))

    def track(self, y: int) -> None:
        if y == Q_INVALID:
            self.fault = True
            return
        self.accumulator = self._clamp_track(y)
        self.fresh = True

    def step(self, e: int) -> int:
        """e(k) in Q2.29 -> trimmed increment of the accumulator in Q2.29 (0 on fault)."""
        if e < -Q_MAX or e > Q_MAX:
            self.fault = True
            return 0
        if self.fault or self.fresh:
            e1 = e
            de1 = 0
            self.fault = False
            self.fresh = False
        else:
            e1 = self.e_prev
            de1 = self.de_prev
        de = sat32(e - e1)
        dy = (sat32((self.kp_m * de + self.kp_r) >> self.kp_s)
              + sat32((self.ki_m * sat32(e + e1) + self.ki_r) >> self.ki_s)
              + sat32((self.kd_m * sat32(de - de1) + self.kd_r) >> self.kd_s))
        # the accumulator is the only integrator: it lands on the limit
        acc = self.accumulator
        target = acc + dy                   # int64 in C
        hi = sat32(acc + self.dmax)
        if hi > self.out_max:
            hi = self.out_max
        if target > hi:
            target = hi
        else:
            lo = sat32(acc - self.dmax)
            if lo < self.out_min:
                lo = self.out_min
            if target < lo:
                target = lo
        self.accumulator = target
        self.e_prev = e
        self.de_prev = de
        return sat32(target - acc)


class PseudoIncrementalPIDFixed(_Y0LawFixed):
    """Pseudo-incremental PID in Q2.29: ``step(e_q, y_q) -> dY0'_q = Y0_q - y_q``."""

    __slots__ = ("command", "follow_band")     # Y0(k-1), band: Q2.29

    def __init__(self, kp: float, ti: float, td: float, period: float, *,
                 out_min: float = -math.inf, out_max: float = math.inf,
                 rate_max: float = math.inf, follow_band: float = math.inf) -> None:
        self._configure(kp, ti, td, period, out_min, out_max, rate_max)
        owner = type(self).__name__
        band = _num(owner, "follow_band", follow_band)
        if not band > 0.0:
            raise ValueError(f"{owner}: follow_band must be > 0 pu (got {band!r}); inf = never freeze")
        if band == math.inf:
            qband = Q_MAX
        else:
            qband = to_q(band)
            if qband < 1:
                raise ValueError(f"{owner}: follow_band={band!r} pu is below 1 LSB of Q2.29")
        self.follow_band = qband
        self.reset()

    def reset(self) -> None:
        self._forget()
        self.integral = 0
        self.command = self._initial()

    def track(self, y: int) -> None:
        if y == Q_INVALID:
            self.fault = True
            return
        self.command = self._clamp_track(y)
        self.fresh = True

    def step(self, e: int, y: int) -> int:
        """e(k), measured stroke y(k) in Q2.29 -> dY0'(k) in Q2.29."""
        yp = self.command
        if y < -Q_MAX or y > Q_MAX:
            self.fault = True
            return 0
        if e < -Q_MAX or e > Q_MAX:
            self.fault = True
            return sat32(yp - y)
        # the stroke cannot follow: no integration in the direction of the lag
        lag = sat32(yp - y)
        band = self.follow_band
        if lag > band:
            stop = 1
        elif lag < -band:
            stop = -1
        else:
            stop = 0
        u = self._law(e, yp, stop)
        self.command = u
        return sat32(u - y)
