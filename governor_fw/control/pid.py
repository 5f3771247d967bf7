"""Digital PID kernels of the governor, double precision (seed 000, 调节算法).

Three forms, each with the seed's trapezoidal integral (e(-1) = 0):

* positional (位置型)::

      Y0(k) = Kp e(k) + KI sum_{j=0..k} [e(j) + e(j-1)] + KD [e(k) - e(k-1)]

* incremental (增量型)::

      dY0(k) = Kp de(k) + KI [e(k) + e(k-1)] + KD [de(k) - de(k-1)]

  The kernel owns the accumulator (中间接力器, intermediate servomotor) that
  integrates dY0; the law uses ``accumulator`` as the stroke command.

* pseudo-incremental (仿增量型)::

      dY0'(k) = Y0(k) - Y(k),   Y = measured servomotor stroke

  drives a digital electro-hydraulic servo loop.

with KI = Kp T / (2 T_I) and KD = Kp T_D / T.

Units: e and all outputs in per-unit (pu) of stroke/speed, T_I, T_D and the
control period T in seconds, ``rate_max`` in pu/s.  With no limits
configured, and without track()/set_gains()/faults, the outputs equal the
equations above to round-off (the integral is accumulated as
I(k) = I(k-1) + KI [e(k) + e(k-1)], which differs from KI * sum only by
round-off).

The arithmetic is written in exactly the order of the C reference
(``governor_fw/c/governor_pid.c``); with ``-ffp-contract=off`` both give the
same bits.  Do not "simplify" an expression here without changing the C code
the same way (the golden vectors in ``tests/golden`` catch it).

Firmware semantics beyond the bare equations (all keyword-only, defaults =
no limit):

* ``out_min``/``out_max`` (pu): output limits.  Positional/pseudo: limits on
  Y0.  Incremental: limits on the accumulator; the increment is trimmed so
  the accumulator lands exactly on the limit.
* ``rate_max`` (pu/s): slew limit of Y0 (positional, pseudo) or of the
  accumulator (incremental), i.e. at most ``rate_max * T`` per step.
* anti-windup, per form:

  - positional/pseudo: conditional integration with back-calculation.  When
    the unlimited sum P + I + D exceeds the active upper limit (absolute or
    slew), the integral may still decrease, but it may increase only up to
    the value that puts the sum on the limit, never beyond, and never below
    its previous value (frozen when P + D alone exceed the limit).  Mirror
    image at the lower limit.  So the integral never winds up, however long
    the saturation lasts.
  - incremental: the accumulator is the only integrator and it is clamped;
    the increment is trimmed at the limit, nothing can wind up.
  - pseudo-incremental: in addition, the integral stops (in the direction of
    the lag) while the measured stroke lags the command by more than
    ``follow_band`` pu, i.e. while the servomotor cannot follow (rate limit,
    end stop, jam).  Default ``follow_band = inf`` (never); the law should
    configure it.

* ``set_gains(kp, ti, td)``: bumpless gain change.  Positional/pseudo: the
  integral is re-based so that the unlimited sum at the last sample is the
  same with the new gains; from there on the output moves by exactly the
  incremental law with the new gains.  Incremental: bumpless by construction.
* ``track(y)``: bumpless take-over from the actual stroke ``y`` (pu): the
  kernel forgets its history; the next ``step(e)`` treats e(k-1) = e(k) and
  de(k-1) = 0 and continues from ``y``: Y0 = y + 2 KI e (positional, pseudo
  command), accumulator = y + 2 KI e (incremental).  ``y`` is clamped to the
  output limits.  Used on manual->auto, mode changes and form switches.
* ``fault``: set by a non-finite e (or y).  The kernel then holds its command
  and does not touch its state: positional returns the last Y0; incremental
  returns 0.0 (the accumulator holds); pseudo returns Y0_held - y while y is
  finite, else 0.0 (servo valve at null, the stroke holds).  The flag clears
  on the next step whose inputs are all finite; that step resumes
  bumplessly from the held command exactly as after ``track()`` (a stale
  e(k-1) from before the fault would kick the P and D terms).  A non-finite
  ``y`` given to ``track()`` also sets ``fault`` and changes nothing else.

* derivative on measurement (``derivative_filter=N``, keyword-only; default
  ``None`` = derivative on the error, the equations above): the D term acts
  on a separate input m(k), the measurement with the sign of the error
  (``-X`` for speed), passed to ``step(e, m=...)`` (pseudo: ``step(e, y, m)``),
  through a first-order filter T_f = T_D / N (backward Euler)::

      D(k) = a D(k-1) + (1 - a) KD [m(k) - m(k-1)],   a = T_f / (T_f + T)

  so neither a set-point step nor the stroke-droop feedback b_p [Yc - Y]
  (which feeds the last command back into e) reaches the derivative.
  Positional/pseudo use D(k) in place of KD de(k), incremental D(k) - D(k-1)
  in place of KD [de(k) - de(k-1)]; track()/a fault resume with m(k-1) = m(k)
  and D = 0, set_gains() rescales D(k-1) to the new KD (bumpless).  In the double
  C reference (``gpid_*_init_dm`` / ``gpid_*_step_dm``, bit for bit); not in the
  float32 or fixed-point kernels (pid_float32.py, pid_fixed.py) yet.

Configuration errors raise ``ValueError`` naming the parameter.  ``step()``
allocates nothing beyond CPython's float temporaries (recycled from the
float free list; benchmarks/bench_pid.py measures it with tracemalloc).
"""

from __future__ import annotations

import math

__all__ = [
    "PositionalPID",
    "IncrementalPID",
    "PseudoIncrementalPID",
    "pid_coefficients",
]

_INF = math.inf
_isfinite = math.isfinite


def _num(owner: str, name: str, value) -> float:
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{owner}: {name} must be a number (got {value!r})") from None
    if math.isnan(x):
        raise ValueError(f"{owner}: {name} is NaN")
    return x


def _check_gains(owner: str, kp, ti, td) -> tuple[float, float, float]:
    kp = _num(owner, "kp", kp)
    ti = _num(owner, "ti", ti)
    td = _num(owner, "td", td)
    if math.isinf(kp):
        raise ValueError(f"{owner}: kp must be finite (got {kp!r})")
    if not ti > 0.0:
        raise ValueError(
            f"{owner}: ti must be > 0 s (got {ti!r}); use math.inf to disable the integral term"
        )
    if not (math.isfinite(td) and td >= 0.0):
        raise ValueError(f"{owner}: td must be finite and >= 0 s (got {td!r}); td=0 disables D")
    return kp, ti, td


def _check_period(owner: str, period) -> float:
    period = _num(owner, "period", period)
    if not (math.isfinite(period) and period > 0.0):
        raise ValueError(f"{owner}: period must be finite and > 0 s (got {period!r})")
    return period


def _check_limits(owner: str, out_min, out_max, rate_max) -> tuple[float, float, float]:
    out_min = _num(owner, "out_min", out_min)
    out_max = _num(owner, "out_max", out_max)
    rate_max = _num(owner, "rate_max", rate_max)
    if out_min == _INF:
        raise ValueError(f"{owner}: out_min must be < inf")
    if out_max == -_INF:
        raise ValueError(f"{owner}: out_max must be > -inf")
    if out_min > out_max:
        raise ValueError(f"{owner}: out_min ({out_min!r}) > out_max ({out_max!r})")
    if not rate_max > 0.0:
        raise ValueError(f"{owner}: rate_max must be > 0 pu/s (got {rate_max!r}); inf = no limit")
    return out_min, out_max, rate_max


def _check_filter(owner: str, n) -> float:
    """derivative_filter N (> 0, finite), or 0.0 for None (derivative on the error)."""
    if n is None:
        return 0.0
    n = _num(owner, "derivative_filter", n)
    if not (math.isfinite(n) and n > 0.0):
        raise ValueError(f"{owner}: derivative_filter N must be finite and > 0 (got {n!r}); "
                         "None = derivative on the error")
    return n


def pid_coefficients(kp: float, ti: float, td: float, period: float) -> tuple[float, float, float]:
    """(Kp, KI, KD) of the seed: KI = Kp T/(2 T_I) (0 when T_I = inf), KD = Kp T_D/T.

    Same operation order as ``coefficients_d`` in the C reference (``coefficients_f`` in float32).
    """
    ki = 0.0 if ti == _INF else kp * period / (2.0 * ti)
    kd = kp * td / period
    return kp, ki, kd


def _checked_coefficients(owner: str, kp: float, ti: float, td: float,
                          period: float) -> tuple[float, float, float]:
    """pid_coefficients(), refusing a gain set whose KI or KD overflows (C: coefficients_d)."""
    kp, ki, kd = pid_coefficients(kp, ti, td, period)
    if not _isfinite(ki):
        raise ValueError(f"{owner}: KI = kp*period/(2*ti) overflows (kp={kp!r}, ti={ti!r}, period={period!r})")
    if not _isfinite(kd):
        raise ValueError(f"{owner}: KD = kp*td/period overflows (kp={kp!r}, td={td!r}, period={period!r})")
    return kp, ki, kd


def _clamp_initial(out_min: float, out_max: float) -> float:
    y = 0.0
    if y > out_max:
        y = out_max
    if y < out_min:
        y = out_min
    return y


class _PIDCore:
    """Configuration and coefficients shared by the three forms."""

    __slots__ = (
        "kp", "ki", "kd",            # Kp, KI, KD (pu/pu per sample)
        "ti", "td", "period",        # T_I, T_D, T (s)
        "out_min", "out_max",        # pu
        "rate_max", "dmax",          # pu/s, pu per sample
        "e_prev", "de_prev",         # e(k-1), de(k-1) (pu)
        "fault",                     # True after a non-finite input
        "fresh",                     # no history: next step continues from the held command
        "d_filter",                  # N of the derivative on measurement (0.0: on the error)
        "d_pole", "d_gain",          # a = T_f/(T_f + T), (1 - a) KD
        "m_prev", "d_state",         # m(k-1) (pu), D(k-1) (pu)
    )

    def _configure(self, kp, ti, td, period, out_min, out_max, rate_max, d_filter=None) -> None:
        owner = type(self).__name__
        self.period = _check_period(owner, period)
        kp, ti, td = _check_gains(owner, kp, ti, td)
        self.out_min, self.out_max, self.rate_max = _check_limits(owner, out_min, out_max, rate_max)
        self.d_filter = _check_filter(owner, d_filter)
        self.dmax = self.rate_max * self.period
        self.kp, self.ki, self.kd = _checked_coefficients(owner, kp, ti, td, self.period)
        self.ti = ti
        self.td = td
        self._derivative_filter(self.kd)
        self._forget()

    def _derivative_filter(self, kd: float) -> None:
        """a and (1 - a) KD of the filtered derivative on measurement for T_D (s) and KD."""
        if self.d_filter == 0.0:
            self.d_pole = 0.0
            self.d_gain = 0.0
            return
        tf = self.td / self.d_filter
        self.d_pole = tf / (tf + self.period)
        self.d_gain = (1.0 - self.d_pole) * kd

    def _new_gains(self, kp, ti, td) -> tuple[float, float, float]:
        owner = type(self).__name__
        kp, ti, td = _check_gains(owner, kp, ti, td)
        coefs = _checked_coefficients(owner, kp, ti, td, self.period)
        self.ti = ti
        self.td = td
        return coefs

    def _rescale_derivative(self, kd: float) -> float:
        """D(k-1) under the new KD (derivative on measurement; bumpless set_gains); sets a, (1 - a) KD."""
        d = self.d_state * (kd / self.kd) if self.kd != 0.0 else 0.0
        self.d_state = d
        self._derivative_filter(kd)
        return d

    def _filtered_derivative(self, m: float, restart: bool) -> float:
        """D(k) (pu) of the derivative on measurement for m(k); updates m(k-1), D(k-1)."""
        if restart:
            d = 0.0
        else:
            d = self.d_pole * self.d_state + self.d_gain * (m - self.m_prev)
        self.m_prev = m
        self.d_state = d
        return d

    def _forget(self) -> None:
        """Seed's initial history: e(-1) = e(-2) = 0, no fault."""
        self.e_prev = 0.0
        self.de_prev = 0.0
        self.m_prev = 0.0
        self.d_state = 0.0
        self.fault = False
        self.fresh = False

    def _clamp_out(self, y: float) -> float:
        """y (pu) clamped to the output limits (track())."""
        if y > self.out_max:
            y = self.out_max
        if y < self.out_min:
            y = self.out_min
        return y


class _Y0Law(_PIDCore):
    """Y0(k) of the positional law with its limits and anti-windup.

    One law for two forms: Y0 is :class:`PositionalPID`'s output and
    :class:`PseudoIncrementalPID`'s command (the pseudo form only adds the
    follow-band integral stop).  Each form keeps Y0(k-1) in its own
    attribute (``output``, ``command``) and hands it to :meth:`_law`.
    """

    __slots__ = ("integral",)          # KI * sum, pu

    def set_gains(self, kp: float, ti: float, td: float) -> None:
        """Change Kp, T_I (s), T_D (s) bumplessly (see module doc)."""
        kp, ki, kd = self._new_gains(kp, ti, td)
        e1 = self.e_prev
        if self.d_filter != 0.0:           # derivative on measurement: D(k-1) rescaled
            d1 = self.d_state
            self.integral = self.integral + (self.kp * e1 + d1) - (kp * e1 + self._rescale_derivative(kd))
        else:
            de1 = self.de_prev
            self.integral = self.integral + (self.kp * e1 + self.kd * de1) - (kp * e1 + kd * de1)
        self.kp = kp
        self.ki = ki
        self.kd = kd

    def _law(self, e: float, yp: float, stop: int, m: float) -> float:
        """Y0(k) in pu for a finite e(k) (pu), given Y0(k-1) = yp; updates the history.

        ``stop``: 0 integrate freely; +1 the integral may not rise, -1 it may
        not fall (pseudo-incremental follow band).  ``m``: the derivative's
        measurement (pu; used only with a derivative filter).
        """
        kp = self.kp
        restart = self.fault or self.fresh
        if restart:                         # bumpless resume from the held command
            e1 = e
            integ = yp - kp * e
            self.fault = False
            self.fresh = False
        else:
            e1 = self.e_prev
            integ = self.integral
        de = e - e1
        p = kp * e
        if self.d_filter != 0.0:
            d = self._filtered_derivative(m, restart)
        else:
            d = self.kd * de
        ic = integ + self.ki * (e + e1)
        if stop:                            # follow band: no integration one way
            if stop > 0:
                if ic > integ:
                    ic = integ
            elif ic < integ:
                ic = integ
        u = p + ic + d
        # limit and anti-windup: the integral may rise only up to the
        # limit, never below its old value (mirror image at the low side)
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


class PositionalPID(_Y0Law):
    """Positional (位置型) PID: ``step(e)`` returns the full output Y0(k) in pu.

    Args:
        kp: proportional gain Kp (pu/pu).
        ti: integral time T_I in s, ``math.inf`` disables the integral.
        td: derivative time T_D in s, 0 disables the derivative.
        period: control period T in s.
        out_min, out_max: limits of Y0 in pu (default unlimited).
        rate_max: slew limit of Y0 in pu/s (default unlimited).
    """

    __slots__ = ("output",)            # Y0(k-1), pu

    def __init__(self, kp: float, ti: float, td: float, period: float, *,
                 out_min: float = -_INF, out_max: float = _INF,
                 rate_max: float = _INF, derivative_filter: float | None = None) -> None:
        self._configure(kp, ti, td, period, out_min, out_max, rate_max, derivative_filter)
        self.reset()

    def reset(self) -> None:
        """Back to the seed's initial state: e(-1) = 0, empty sum, Y0 = 0 (clamped)."""
        self._forget()
        self.integral = 0.0
        self.output = _clamp_initial(self.out_min, self.out_max)

    def track(self, y: float) -> None:
        """Make the next output continue from the actual stroke y (pu)."""
        if not _isfinite(y):
            self.fault = True
            return
        self.output = self._clamp_out(y)
        self.fresh = True

    def step(self, e: float, m: float = 0.0) -> float:
        """One control period: error e(k) in pu (and the derivative's measurement m(k), pu,
        with a derivative filter) -> Y0(k) in pu."""
        if not _isfinite(e) or not _isfinite(m):
            self.fault = True
            return self.output
        u = self._law(e, self.output, 0, m)
        self.output = u
        return u


class IncrementalPID(_PIDCore):
    """Incremental (增量型) PID: ``step(e)`` returns the increment dY0(k) in pu.

    The kernel integrates the increments in ``accumulator`` (pu, the
    intermediate servomotor), which the law uses as the stroke command.  The
    limits apply to the accumulator; the returned increment is the trimmed
    one, so ``accumulator`` always equals the sum of the returned increments
    (to round-off) and cannot wind up.

    Args: as :class:`PositionalPID`; ``out_min``/``out_max`` limit the
    accumulator, ``rate_max`` (pu/s) its slew.
    """

    __slots__ = ("accumulator",)

    def __init__(self, kp: float, ti: float, td: float, period: float, *,
                 out_min: float = -_INF, out_max: float = _INF,
                 rate_max: float = _INF, derivative_filter: float | None = None) -> None:
        self._configure(kp, ti, td, period, out_min, out_max, rate_max, derivative_filter)
        self.reset()

    def reset(self) -> None:
        """e(-1) = e(-2) = 0, accumulator = 0 (clamped to the limits)."""
        self._forget()
        self.accumulator = _clamp_initial(self.out_min, self.out_max)

    def set_gains(self, kp: float, ti: float, td: float) -> None:
        """Change Kp, T_I (s), T_D (s); the increment form is bumpless by itself."""
        kp, ki, kd = self._new_gains(kp, ti, td)
        if self.d_filter != 0.0:
            self._rescale_derivative(kd)
        self.kp, self.ki, self.kd = kp, ki, kd

    def track(self, y: float) -> None:
        """Load the accumulator with the actual stroke y (pu), forget the e history."""
        if not _isfinite(y):
            self.fault = True
            return
        self.accumulator = self._clamp_out(y)
        self.fresh = True

    def step(self, e: float, m: float = 0.0) -> float:
        """One control period: error e(k) in pu (and the derivative's measurement m(k), pu,
        with a derivative filter) -> trimmed increment dY0(k) in pu."""
        if not _isfinite(e) or not _isfinite(m):
            self.fault = True
            return 0.0
        restart = self.fault or self.fresh
        if restart:
            e1 = e
            de1 = 0.0
            self.fault = False
            self.fresh = False
        else:
            e1 = self.e_prev
            de1 = self.de_prev
        de = e - e1
        if self.d_filter != 0.0:
            d1 = 0.0 if restart else self.d_state
            dd = self._filtered_derivative(m, restart) - d1
        else:
            dd = self.kd * (de - de1)
        dy = self.kp * de + self.ki * (e + e1) + dd
        # the accumulator is the only integrator: trim the increment so it
        # lands on the slew/absolute limit, nothing can wind up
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


class PseudoIncrementalPID(_Y0Law):
    """Pseudo-incremental (仿增量型) PID: ``step(e, y)`` returns dY0'(k) = Y0(k) - Y(k) in pu.

    Y0 is computed as by :class:`PositionalPID` (same limits, slew limit and
    anti-windup, all on Y0, exposed as ``command``); y is the measured
    servomotor stroke (pu).  The integral also stops, in the direction of
    the lag, while ``Y0(k-1) - y(k)`` exceeds ``follow_band`` (pu) in
    magnitude: the stroke cannot follow.

    Args: as :class:`PositionalPID`, plus ``follow_band`` (pu, > 0, default
    inf = never freeze).
    """

    __slots__ = ("command", "follow_band")     # Y0(k-1) (pu), pu

    def __init__(self, kp: float, ti: float, td: float, period: float, *,
                 out_min: float = -_INF, out_max: float = _INF,
                 rate_max: float = _INF, follow_band: float = _INF,
                 derivative_filter: float | None = None) -> None:
        self._configure(kp, ti, td, period, out_min, out_max, rate_max, derivative_filter)
        band = _num(type(self).__name__, "follow_band", follow_band)
        if not band > 0.0:
            raise ValueError(
                f"{type(self).__name__}: follow_band must be > 0 pu (got {band!r}); inf = never freeze"
            )
        self.follow_band = band
        self.reset()

    def reset(self) -> None:
        """e(-1) = 0, empty sum, command Y0 = 0 (clamped)."""
        self._forget()
        self.integral = 0.0
        self.command = _clamp_initial(self.out_min, self.out_max)

    def track(self, y: float) -> None:
        """Make the command Y0 continue from the actual stroke y (pu)."""
        if not _isfinite(y):
            self.fault = True
            return
        self.command = self._clamp_out(y)
        self.fresh = True

    def step(self, e: float, y: float, m: float = 0.0) -> float:
        """One control period: error e(k), measured stroke y(k) (pu) (and the derivative's
        measurement m(k), pu, with a derivative filter) -> dY0'(k) (pu)."""
        yp = self.command
        if not _isfinite(y):
            self.fault = True
            return 0.0
        if not _isfinite(e) or not _isfinite(m):
            self.fault = True
            return yp - y
        # the stroke cannot follow: no integration in the direction of the lag
        lag = yp - y
        band = self.follow_band
        if lag > band:
            stop = 1
        elif lag < -band:
            stop = -1
        else:
            stop = 0
        u = self._law(e, yp, stop, m)
        self.command = u
        return u - y
