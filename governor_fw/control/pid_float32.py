"""Single-precision PID kernels (IEEE-754 binary32): the three forms of :mod:`pid`.

The porting reference and test oracle of the float32 build of the C kernels
(``governor_fw/c/governor_pid_f32.c``, for MCUs with a single-precision FPU
such as the Cortex-M4F): every operation of :mod:`governor_fw.control.pid`
in the same order, each rounded to binary32 (numpy ``float32`` scalars), so a
C build with ``-ffp-contract=off`` and ``FLT_EVAL_METHOD == 0`` gives the
same bits.  The golden vectors ``tests/golden/pid_<form>_float32.json`` come
from this module.

Parameters are rounded to float32 first (the C API takes ``float``), then
checked exactly as the double kernels check them; the coefficients
KI = Kp T/(2 T_I) and KD = Kp T_D/T and the slew per step rate_max T are
computed in float32 (a KI or KD that overflows float32 is refused).
Signals, states and return values are ``numpy.float32``.

Not a drop-in for the double kernels: with 24 significant bits the
integral near 0.5 pu moves in steps of 3e-8 pu, so an increment
KI (e(k) + e(k-1)) below half of that is lost and larger ones are rounded
(a 1e-5 pu error with KI = 4e-3 integrates visibly too fast or too slow).
The float32 build is for loops whose integral increments stay well above
that; the fixed-point build (:mod:`pid_fixed`, Q2.29) keeps 1.9e-9 pu.

Semantics (limits, slew, anti-windup, ``set_gains``, ``track``, ``fault``)
are those of :mod:`governor_fw.control.pid`; configuration errors raise
``ValueError`` naming the parameter.
"""

from __future__ import annotations

import math

import numpy as np

from governor_fw.control.pid import _check_gains, _check_limits, _check_period, _num

__all__ = [
    "f32",
    "pid_coefficients_f32",
    "PositionalPIDFloat32",
    "IncrementalPIDFloat32",
    "PseudoIncrementalPIDFloat32",
]

_F = np.float32
_ZERO = _F(0.0)
_TWO = _F(2.0)
_INF32 = _F(math.inf)


def f32(x) -> np.float32:
    """x rounded to binary32 (C: the implicit double -> float conversion, round to nearest)."""
    with np.errstate(over="ignore"):
        return _F(x)


def _isfinite(x: np.float32) -> bool:
    return bool(np.isfinite(x))


def pid_coefficients_f32(kp: np.float32, ti: np.float32, td: np.float32,
                         period: np.float32) -> tuple[np.float32, np.float32, np.float32]:
    """(Kp, KI, KD) in float32: KI = Kp T/(2 T_I) (0 when T_I = inf), KD = Kp T_D/T.

    Same operation order as :func:`governor_fw.control.pid.pid_coefficients`
    (C: ``coefficients_f``).
    """
    with np.errstate(over="ignore", invalid="ignore"):
        ki = _ZERO if ti == _INF32 else kp * period / (_TWO * ti)
        kd = kp * td / period
    return kp, ki, kd


def _checked_params(owner: str, kp, ti, td, period, out_min, out_max, rate_max):
    """Every parameter rounded to float32, then checked like the double kernels."""
    period = _F(_check_period(owner, float(f32(_num(owner, "period", period)))))
    kp, ti, td = (_F(v) for v in _check_gains(owner, float(f32(_num(owner, "kp", kp))),
                                              float(f32(_num(owner, "ti", ti))),
                                              float(f32(_num(owner, "td", td)))))
    lims = _check_limits(owner, float(f32(_num(owner, "out_min", out_min))),
                         float(f32(_num(owner, "out_max", out_max))),
                         float(f32(_num(owner, "rate_max", rate_max))))
    out_min, out_max, rate_max = (_F(v) for v in lims)
    return kp, ti, td, period, out_min, out_max, rate_max


def _checked_gains(owner: str, kp, ti, td) -> tuple[np.float32, np.float32, np.float32]:
    return tuple(_F(v) for v in _check_gains(owner, float(f32(_num(owner, "kp", kp))),
                                             float(f32(_num(owner, "ti", ti))),
                                             float(f32(_num(owner, "td", td)))))


def _checked_coefficients(owner: str, kp, ti, td, period):
    """pid_coefficients_f32(), refusing a gain set whose KI or KD overflows float32."""
    kp, ki, kd = pid_coefficients_f32(kp, ti, td, period)
    if not _isfinite(ki):
        raise ValueError(f"{owner}: KI = kp*period/(2*ti) overflows float32 "
                         f"(kp={float(kp)!r}, ti={float(ti)!r}, period={float(period)!r})")
    if not _isfinite(kd):
        raise ValueError(f"{owner}: KD = kp*td/period overflows float32 "
                         f"(kp={float(kp)!r}, td={float(td)!r}, period={float(period)!r})")
    return kp, ki, kd


def _clamp_initial(out_min: np.float32, out_max: np.float32) -> np.float32:
    y = _ZERO
    if y > out_max:
        y = out_max
    if y < out_min:
        y = out_min
    return y


class _PIDCoreF32:
    """Configuration and coefficients shared by the three float32 forms."""

    __slots__ = (
        "kp", "ki", "kd",            # Kp, KI, KD (float32)
        "period",                    # T (s)
        "out_min", "out_max",        # pu
        "dmax",                      # rate_max * T, pu per sample
        "e_prev", "de_prev",         # e(k-1), de(k-1) (pu)
        "fault",                     # True after a non-finite input
        "fresh",                     # no history: next step continues from the held command
    )

    def _configure(self, kp, ti, td, period, out_min, out_max, rate_max) -> None:
        owner = type(self).__name__
        kp, ti, td, period, out_min, out_max, rate_max = _checked_params(
            owner, kp, ti, td, period, out_min, out_max, rate_max)
        coefs = _checked_coefficients(owner, kp, ti, td, period)
        self.period = period
        self.out_min = out_min
        self.out_max = out_max
        with np.errstate(over="ignore"):
            self.dmax = rate_max * period
        self.kp, self.ki, self.kd = coefs
        self._forget()

    def _new_gains(self, kp, ti, td):
        owner = type(self).__name__
        kp, ti, td = _checked_gains(owner, kp, ti, td)
        return _checked_coefficients(owner, kp, ti, td, self.period)

    def _forget(self) -> None:
        self.e_prev = _ZERO
        self.de_prev = _ZERO
        self.fault = False
        self.fresh = False

    def _clamp_out(self, y: np.float32) -> np.float32:
        if y > self.out_max:
            y = self.out_max
        if y < self.out_min:
            y = self.out_min
        return y


class _Y0LawF32(_PIDCoreF32):
    """Y0(k) of the positional law in float32 (see ``pid._Y0Law``)."""

    __slots__ = ("integral",)          # KI * sum, pu

    def set_gains(self, kp: float, ti: float, td: float) -> None:
        """Change Kp, T_I (s), T_D (s) bumplessly (float32 arithmetic)."""
        kp, ki, kd = self._new_gains(kp, ti, td)
        e1 = self.e_prev
        de1 = self.de_prev
        with np.errstate(over="ignore", invalid="ignore"):
            self.integral = self.integral + (self.kp * e1 + self.kd * de1) - (kp * e1 + kd * de1)
        self.kp = kp
        self.ki = ki
        self.kd = kd

    def _law(self, e: np.float32, yp: np.float32, stop: int) -> np.float32:
        kp = self.kp
        with np.errstate(over="ignore", invalid="ignore"):
            if self.fault or self.fresh:
                e1 = e
                integ = yp - kp * e
                self.fault = False
                self.fresh = False
            else:
                e1 = self.e_prev
                integ = self.integral
            de = e - e1
            p = kp * e
            d = self.kd * de
            ic = integ + self.ki * (e + e1)
            if stop:
                if stop > 0:
                    if ic > integ:
                        ic = integ
                elif ic < integ:
                    ic = integ
            u = p + ic + d
            dmax = self.dmax
            hi = yp + dmax
            if hi > self.out_max:
                hi = self.out_max
            lo = yp - dmax
            if lo < self.out_min:
                lo = self.out_min
            if u > hi:
                lim = hi - p - d
                m = lim if lim > integ else integ
                if m < ic:
                    ic = m
                u = hi
            elif u < lo:
                lim = lo - p - d
                m = lim if lim < integ else integ
                if m > ic:
                    ic = m
                u = lo
        self.integral = ic
        self.e_prev = e
        self.de_prev = de
        return u


class PositionalPIDFloat32(_Y0LawF32):
    """Positional PID in float32: ``step(e) -> Y0(k)`` (see :class:`pid.PositionalPID`)."""

    __slots__ = ("output",)            # Y0(k-1), pu

    def __init__(self, kp: float, ti: float, td: float, period: float, *,
                 out_min: float = -math.inf, out_max: float = math.inf,
                 rate_max: float = math.inf) -> None:
        self._configure(kp, ti, td, period, out_min, out_max, rate_max)
        self.reset()

    def reset(self) -> None:
        self._forget()
        self.integral = _ZERO
        self.output = _clamp_initial(self.out_min, self.out_max)

    def track(self, y) -> None:
        y = f32(y)
        if not _isfinite(y):
            self.fault = True
            return
        self.output = self._clamp_out(y)
        self.fresh = True

    def step(self, e) -> np.float32:
        e = f32(e)
        if not _isfinite(e):
            self.fault = True
            return self.output
        u = self._law(e, self.output, 0)
        self.output = u
        return u


class IncrementalPIDFloat32(_PIDCoreF32):
    """Incremental PID in float32: ``step(e) -> dY0(k)``; ``accumulator`` (pu) is float32."""

    __slots__ = ("accumulator",)

    def __init__(self, kp: float, ti: float, td: float, period: float, *,
                 out_min: float = -math.inf, out_max: float = math.inf,
                 rate_max: float = math.inf) -> None:
        self._configure(kp, ti, td, period, out_min, out_max, rate_max)
        self.reset()

    def reset(self) -> None:
        self._forget()
        self.accumulator = _clamp_initial(self.out_min, self.out_max)

    def set_gains(self, kp: float, ti: float, td: float) -> None:
        self.kp, self.ki, self.kd = self._new_gains(kp, ti, td)

    def track(self, y) -> None:
        y = f32(y)
        if not _isfinite(y):
            self.fault = True
            return
        self.accumulator = self._clamp_out(y)
        self.fresh = True

    def step(self, e) -> np.float32:
        e = f32(e)
        if not _isfinite(e):
            self.fault = True
            return _ZERO
        if self.fault or self.fresh:
            e1 = e
            de1 = _ZERO
            self.fault = False
            self.fresh = False
        else:
            e1 = self.e_prev
            de1 = self.de_prev
        with np.errstate(over="ignore", invalid="ignore"):
            de = e - e1
            dy = self.kp * de + self.ki * (e + e1) + self.kd * (de - de1)
            acc = self.accumulator
            target = acc + dy
            hi = acc + self.dmax
            if hi > self.out_max:
                hi = self.out_max
            if target > hi:
                dy = hi - acc
                target = hi
            else:
                lo = acc - self.dmax
                if lo < self.out_min:
                    lo = self.out_min
                if target < lo:
                    dy = lo - acc
                    target = lo
        self.accumulator = target
        self.e_prev = e
        self.de_prev = de
        return dy


class PseudoIncrementalPIDFloat32(_Y0LawF32):
    """Pseudo-incremental PID in float32: ``step(e, y) -> Y0(k) - y(k)``; ``command`` is Y0."""

    __slots__ = ("command", "follow_band")

    def __init__(self, kp: float, ti: float, td: float, period: float, *,
                 out_min: float = -math.inf, out_max: float = math.inf,
                 rate_max: float = math.inf, follow_band: float = math.inf) -> None:
        self._configure(kp, ti, td, period, out_min, out_max, rate_max)
        owner = type(self).__name__
        band = f32(_num(owner, "follow_band", follow_band))
        if not band > _ZERO:
            raise ValueError(
                f"{owner}: follow_band must be > 0 pu (got {float(band)!r}); inf = never freeze")
        self.follow_band = band
        self.reset()

    def reset(self) -> None:
        self._forget()
        self.integral = _ZERO
        self.command = _clamp_initial(self.out_min, self.out_max)

    def track(self, y) -> None:
        y = f32(y)
        if not _isfinite(y):
            self.fault = True
            return
        self.command = self._clamp_out(y)
        self.fresh = True

    def step(self, e, y) -> np.float32:
        e = f32(e)
        y = f32(y)
        yp = self.command
        if not _isfinite(y):
            self.fault = True
            return _ZERO
        with np.errstate(over="ignore", invalid="ignore"):
            if not _isfinite(e):
                self.fault = True
                return yp - y
            lag = yp - y
            band = self.follow_band
            if lag > band:
                stop = 1
            elif lag < -band:
                stop = -1
            else:
                stop = 0
            u = self._law(e, yp, stop)
            self.command = u
            return u - y
