"""Analog-governor parameters and the analog-equivalent regulation structure.

Seed 000.  A commissioning engineer sets an electro-hydraulic (analog) PID
governor with b_t (temporary droop), T_d (dashpot time), T_n (derivative /
acceleration time) and b_p (permanent droop).  Neglecting T_y and b_p::

    G(s) = (T_n s + 1)(T_d s + 1) / (b_t T_d s)
         = T_n/b_t * s + (T_d + T_n)/(b_t T_d) + 1/(b_t T_d s)
    Kp = (T_d + T_n)/(b_t T_d),  Ki = 1/(b_t T_d),  Kd = T_n/b_t
    T_I = Kp/Ki = T_d + T_n,     T_D = Kd/Kp = T_n T_d/(T_d + T_n)

The analog-equivalent structure (:class:`AnalogPID`) keeps T_y and b_p::

    G_PID(s) = Y1(s)/alpha1(s)
             = -(T_d s + 1)(T_n s + 1) / (T_AL T_d s^2 + T_ALP s + b_p)
    T_AL = b_lambda T_y,  T_ALP = T_AL + (b_p + b_t) T_d

i.e. the PID governor differential equation
T_d T_AL y'' + T_ALP y' + b_p (y - 1) + (alpha - 1) + T_nd alpha' + T_n T_d alpha'' = 0,
T_nd = T_n + T_d.  Here the input is the error e (pu, e = -alpha1 for
X0 = 1) and the droop reference is the stroke set point Yc instead of the
full stroke, so ``y - 1`` becomes ``y - Yc``.

The kernel integrates that equation with the trapezoidal rule, as the seed's
difference form does; the trapezoidal rule gives the same input/output
difference equation (the Tustin image of G_PID) on any state realization, so
it is written on the physical states of the analog governor -- main
servomotor stroke y (with its end stops and rate limit, as the real
servomotor) and the dashpot (transient feedback) -- which keeps the state
consistent when a limit is hit and makes bumpless take-over simple.

Seed note: the seed's printed difference form has ``(y - y_0 - 2)/2`` and
``(alpha - alpha_0 - 2)/2`` for the trapezoidal integrals of (y - 1) and
(alpha - 1); the trapezoid is ``(y + y_0 - 2)/2`` (resp. alpha).  The test
``tests/test_law_analog.py`` runs the corrected seed scheme against this
kernel.
"""

from __future__ import annotations

import math

__all__ = ["analog_to_pid", "pid_to_analog", "AnalogPID", "AnalogParameterError"]


class AnalogParameterError(ValueError):
    """A setting this module refuses: ``parameter`` names it (for analog_to_pid
    "temporary_droop", "dashpot_time" or "derivative_time"), so a caller maps it to its own
    field without reading the message."""

    def __init__(self, parameter: str, reason: str) -> None:
        super().__init__(f"{parameter} {reason}")
        self.parameter = parameter


def _finite(name: str, v: float) -> float:
    try:
        v = float(v)
    except (TypeError, ValueError):
        raise AnalogParameterError(name, f"must be a number, got {v!r}") from None
    if not math.isfinite(v):
        raise AnalogParameterError(name, f"must be finite, got {v!r}")
    return v


def analog_to_pid(temporary_droop: float, dashpot_time: float,
                  derivative_time: float = 0.0) -> tuple[float, float, float]:
    """(b_t, T_d [s], T_n [s]) -> (Kp, T_I [s], T_D [s]).

    ValueError when b_t <= 0, T_d <= 0 or T_n < 0 (no analog governor has
    them), or when b_t T_d underflows to 0.  T_n = 0 gives T_D = 0 (PI governor).
    """
    bt = _finite("temporary_droop", temporary_droop)
    td = _finite("dashpot_time", dashpot_time)
    tn = _finite("derivative_time", derivative_time)
    if bt <= 0.0:
        raise AnalogParameterError("temporary_droop", f"b_t must be > 0, got {bt!r}")
    if td <= 0.0:
        raise AnalogParameterError("dashpot_time", f"T_d must be > 0 s, got {td!r}")
    if tn < 0.0:
        raise AnalogParameterError("derivative_time", f"T_n must be >= 0 s, got {tn!r}")
    if bt * td == 0.0:
        raise AnalogParameterError("temporary_droop", f"b_t * dashpot_time T_d = {bt!r} * {td!r} underflows to 0")
    kp = (td + tn) / (bt * td)
    ti = td + tn
    t_d = tn * td / (td + tn)
    # extreme values overflow (T_I = T_d + T_n overflowing makes Kp overflow too): no kernel
    # takes infinite gains
    if not kp < math.inf:
        raise AnalogParameterError("temporary_droop", f"b_t = {bt!r} with dashpot_time T_d = {td!r} s: "
                         f"Kp = (T_d + T_n)/(b_t T_d) overflows")
    if not t_d < math.inf:
        raise AnalogParameterError("derivative_time", f"T_n = {tn!r} s with dashpot_time T_d = {td!r} s: "
                         f"T_D = T_n T_d/(T_d + T_n) overflows")
    return kp, ti, t_d


def pid_to_analog(kp: float, ti: float, td: float = 0.0) -> tuple[float, float, float]:
    """(Kp, T_I [s], T_D [s]) -> (b_t, T_d [s], T_n [s]).

    T_d and T_n are the roots of s^2 - T_I s + T_I T_D = 0; T_d takes the
    larger root (the dashpot is the slow element, T_n is the derivative
    lead).  ValueError when Kp <= 0, T_I is not finite and > 0 (an analog PID
    governor always integrates), T_D < 0, or T_I < 4 T_D (complex roots: no
    series (T_n s + 1)(T_d s + 1) realises it).
    """
    kp = _finite("kp", kp)
    ti = _finite("ti", ti)
    td = _finite("td", td)
    if kp <= 0.0:
        raise ValueError(f"kp must be > 0, got {kp!r}")
    if ti <= 0.0:
        raise ValueError(f"ti must be > 0 s, got {ti!r}")
    if td < 0.0:
        raise ValueError(f"td must be >= 0 s, got {td!r}")
    disc = ti * ti - 4.0 * ti * td
    if disc < 0.0:
        raise ValueError(
            f"ti = {ti!r} s < 4 td = {4.0 * td!r} s: no analog (b_t, T_d, T_n) realises these gains")
    root = math.sqrt(disc)
    dashpot = 0.5 * (ti + root)
    deriv = ti - dashpot if td > 0.0 else 0.0
    if deriv < 0.0:
        deriv = 0.0
    if not dashpot < math.inf:
        raise ValueError(f"ti = {ti!r} s: T_I^2 overflows, no analog (b_t, T_d, T_n) realises it")
    den = kp * dashpot
    bt = ti / den if 0.0 < den < math.inf else 0.0
    if not 0.0 < bt < math.inf:
        raise ValueError(f"kp = {kp!r} with ti = {ti!r} s: b_t = T_I/(Kp T_d) is out of range")
    return bt, dashpot, deriv


def _overflow(period: float, bp: float, bt: float, tdash: float, tal: float) -> str:
    """The parameter whose value makes a coefficient of the difference equation overflow
    ("" for none; finite, in-range values given): extreme values are refused at set-up, not
    found as NaN in the tick."""
    g = 0.5 * period / tdash
    c = 1.0 / tal
    if not g < math.inf:
        return "dashpot_time"
    if not c < math.inf:
        return "servo_time"
    h = 0.5 * period
    a11 = 1.0 + h * (bp + bt) * c
    a21 = -g * bt * c
    det = a11 * (1.0 + g) + h * a21     # > 0 in exact arithmetic; cancellation when huge
    if not (math.isfinite(a11) and math.isfinite(a21) and math.isfinite(det) and det > 0.0):
        return "temporary_droop"
    return ""


class AnalogPID:
    """Analog-equivalent PID governor kernel (fourth regulation structure).

    Parameters (seed symbols): ``permanent_droop`` b_p, ``temporary_droop``
    b_t, ``dashpot_time`` T_d [s], ``derivative_time`` T_n [s],
    ``servo_time`` T_AL = b_lambda T_y [s] (> 0), ``period`` T [s].
    Keyword limits as the PID kernels: ``out_min``, ``out_max`` (pu stroke;
    the servomotor end stops) and ``rate_max`` (pu/s; servomotor speed).

    ``step(e)`` takes the error e (pu, positive opens) and returns the stroke
    command y(k).  ``stroke_setpoint`` (Yc) is the droop reference (the
    analog governor's load changer).  ``track(y)`` takes over from the actual
    stroke y, dashpot at rest; ``set_gains`` / ``set_analog`` change the
    parameters with the stroke and the dashpot displacement continuous.
    ``fault`` is set after a non-finite input, or a finite one so large that the
    difference equation overflows (output held, state kept).
    """

    __slots__ = (
        "period", "out_min", "out_max", "rate_max", "_dy_max",
        "permanent_droop", "temporary_droop", "dashpot_time", "derivative_time",
        "servo_time", "stroke_setpoint",
        # coefficients
        "_h", "_g", "_c", "_a11", "_a12", "_a21", "_a22", "_det",
        # state
        "_w", "_q", "_y", "_e", "_f", "fault", "_fresh",
    )

    def __init__(self, permanent_droop: float = 0.0, temporary_droop: float = 0.4,
                 dashpot_time: float = 5.0, derivative_time: float = 0.0,
                 servo_time: float = 0.1, period: float = 0.02, *,
                 out_min: float = -math.inf, out_max: float = math.inf,
                 rate_max: float = math.inf) -> None:
        period = _finite("period", period)
        if period <= 0.0:
            raise ValueError(f"period must be > 0 s, got {period!r}")
        out_min = float(out_min)
        out_max = float(out_max)
        rate_max = float(rate_max)
        if out_min != out_min or out_max != out_max or out_min > out_max:
            raise ValueError(f"out_min/out_max must satisfy out_min <= out_max, got {out_min!r}, {out_max!r}")
        if rate_max != rate_max or rate_max <= 0.0:
            raise ValueError(f"rate_max must be > 0 pu/s, got {rate_max!r}")
        self.period = period
        self.out_min = out_min
        self.out_max = out_max
        self.rate_max = rate_max
        self._dy_max = rate_max * period
        self.stroke_setpoint = 0.0
        self._w = 0.0
        self._q = 0.0
        self._y = 0.0
        self._e = 0.0
        self._f = 0.0
        self.fault = False
        self._fresh = False
        self._set(permanent_droop, temporary_droop, dashpot_time, derivative_time, servo_time)
        self.reset()

    # -- parameters -------------------------------------------------------
    def _set(self, bp: float, bt: float, tdash: float, tn: float, tal: float) -> None:
        bp = _finite("permanent_droop", bp)
        bt = _finite("temporary_droop", bt)
        tdash = _finite("dashpot_time", tdash)
        tn = _finite("derivative_time", tn)
        tal = _finite("servo_time", tal)
        if bp < 0.0:
            raise ValueError(f"permanent_droop b_p must be >= 0, got {bp!r}")
        if bt <= 0.0:
            raise ValueError(f"temporary_droop b_t must be > 0, got {bt!r}")
        if tdash <= 0.0:
            raise ValueError(f"dashpot_time T_d must be > 0 s, got {tdash!r}")
        if tn < 0.0:
            raise ValueError(f"derivative_time T_n must be >= 0 s, got {tn!r}")
        if tal <= 0.0:
            raise ValueError(f"servo_time T_AL = b_lambda T_y must be > 0 s, got {tal!r}")
        bad = _overflow(self.period, bp, bt, tdash, tal)
        if bad:
            raise ValueError(f"{bad}: b_p {bp!r}, b_t {bt!r}, T_d {tdash!r} s, T_AL {tal!r} s with "
                             f"T {self.period!r} s overflow the difference equation")
        self.permanent_droop = bp
        self.temporary_droop = bt
        self.dashpot_time = tdash
        self.derivative_time = tn
        self.servo_time = tal
        # States: w = T_AL y - T_n e (servomotor integrator), q = b_t y - z
        # (dashpot low-pass, z the transient feedback).  Continuous:
        #   w' = e - (b_p + b_t) y + b_p Yc + q,  T_d q' = b_t y - q,
        #   y  = (w + T_n e) / T_AL.
        h = 0.5 * self.period
        g = 0.5 * self.period / tdash
        c = 1.0 / tal
        delta = bp + bt
        self._h = h
        self._g = g
        self._c = c
        self._a11 = 1.0 + h * delta * c
        self._a12 = -h
        self._a21 = -g * bt * c
        self._a22 = 1.0 + g
        self._det = self._a11 * self._a22 - self._a12 * self._a21

    def set_analog(self, temporary_droop: float, dashpot_time: float,
                   derivative_time: float, permanent_droop: float | None = None,
                   servo_time: float | None = None) -> None:
        """Change b_t, T_d, T_n (and optionally b_p, T_AL) bumplessly."""
        y = self._y
        z = self.temporary_droop * y - self._q  # dashpot displacement, kept
        self._set(self.permanent_droop if permanent_droop is None else permanent_droop,
                  temporary_droop, dashpot_time, derivative_time,
                  self.servo_time if servo_time is None else servo_time)
        self._q = self.temporary_droop * y - z
        self._w = self.servo_time * y - self.derivative_time * self._e
        self._f = self._rate_term(self._e, y, self._q)

    def set_gains(self, kp: float, ti: float, td: float) -> bool:
        """Apply PID gains through :func:`pid_to_analog`; bumpless.

        Returns False (and changes nothing) when the gains have no analog
        realisation (see :func:`pid_to_analog`), so a gain table meant for
        the digital forms cannot break this kernel in the tick.
        """
        if not (kp > 0.0 and ti > 0.0 and td >= 0.0) or ti == math.inf or kp == math.inf \
                or td == math.inf or ti < 4.0 * td:
            return False
        root = math.sqrt(ti * ti - 4.0 * ti * td)
        dashpot = 0.5 * (ti + root)
        deriv = ti - dashpot if td > 0.0 else 0.0
        if deriv < 0.0:
            deriv = 0.0
        # an extreme gain table: T_I^2 or 1/Kp overflow (as pid_to_analog refuses them)
        den = kp * dashpot
        if not (dashpot < math.inf and 0.0 < den < math.inf):
            return False
        bt = ti / den
        if not 0.0 < bt < math.inf or _overflow(self.period, self.permanent_droop, bt, dashpot,
                                                 self.servo_time):
            return False
        self.set_analog(bt, dashpot, deriv)
        return True

    # -- kernel -----------------------------------------------------------
    def _rate_term(self, e: float, y: float, q: float) -> float:
        return e - (self.permanent_droop + self.temporary_droop) * y \
            + self.permanent_droop * self.stroke_setpoint + q

    def reset(self) -> None:
        """Zero state (stroke 0, dashpot at rest, e = 0)."""
        self.fault = False
        self._fresh = False
        self._e = 0.0
        y = 0.0 if self.out_min <= 0.0 <= self.out_max else self.out_min
        self._y = y
        self._q = self.temporary_droop * y
        self._w = self.servo_time * y
        self._f = self._rate_term(0.0, y, self._q)

    def track(self, y: float) -> None:
        """Take over from the actual stroke y: next output continues from y.

        The next ``step(e)`` takes e(k-1) = e(k) and pre-charges the dashpot
        so that the servomotor starts at rest (transient feedback balancing
        e): no proportional or derivative kick, the stroke moves off y by the
        integral action only, as the PID kernels' ``track``.
        """
        if y != y or y in (math.inf, -math.inf):
            self.fault = True
            return
        if y > self.out_max:
            y = self.out_max
        elif y < self.out_min:
            y = self.out_min
        self._y = y
        self._q = self.temporary_droop * y          # dashpot at rest, z = 0
        self._w = self.servo_time * y - self.derivative_time * self._e
        self._f = self._rate_term(self._e, y, self._q)
        self._fresh = True

    @property
    def output(self) -> float:
        return self._y

    def step(self, e: float) -> float:
        """One period: error e (pu) -> stroke command y(k) (pu)."""
        if e != e or e == math.inf or e == -math.inf:
            self.fault = True
            return self._y
        if self.fault or self._fresh:
            # resume from the held stroke with e(k-1) = e(k) (as the PID kernels)
            self.fault = False
            self._fresh = False
            # dashpot pre-charged so the servomotor starts at rest: the
            # output continues from y with the integral action only
            y = self._y
            z = e - self.permanent_droop * (y - self.stroke_setpoint)
            self._q = self.temporary_droop * y - z
            self._e = e
            self._w = self.servo_time * y - self.derivative_time * e
            self._f = self._rate_term(e, y, self._q)
        h = self._h
        g = self._g
        c = self._c
        tn = self.derivative_time
        bt = self.temporary_droop
        y_prev = self._y
        q_prev = self._q
        # trapezoid: w_k - h f_k = w_{k-1} + h f_{k-1};
        #            (1+g) q_k - g b_t y_k = q_{k-1} + g (b_t y_{k-1} - q_{k-1})
        r1 = self._w + h * self._f + h * e \
            - h * (self.permanent_droop + bt) * c * tn * e \
            + h * self.permanent_droop * self.stroke_setpoint
        r2q = q_prev + g * (bt * y_prev - q_prev)
        r2 = r2q + g * bt * c * tn * e
        det = self._det
        w = (r1 * self._a22 - self._a12 * r2) / det
        q = (self._a11 * r2 - self._a21 * r1) / det
        y = c * (w + tn * e)
        # servomotor speed and end stops: the stroke stops, the integrator
        # holds the stroke (no wind-up), the dashpot follows the real stroke
        lim = False
        dy = y - y_prev
        if dy > self._dy_max:
            y = y_prev + self._dy_max
            lim = True
        elif dy < -self._dy_max:
            y = y_prev - self._dy_max
            lim = True
        if y > self.out_max:
            y = self.out_max
            lim = True
        elif y < self.out_min:
            y = self.out_min
            lim = True
        if lim:
            w = self.servo_time * y - tn * e
            q = (r2q + g * bt * y) / (1.0 + g)
        f = self._rate_term(e, y, q)
        if not (math.isfinite(y) and math.isfinite(w) and math.isfinite(q) and math.isfinite(f)):
            # a finite but extreme input (|e| ~ 1e308, a huge set point) overflowed: hold the
            # stroke as for a non-finite input, never hand out NaN or inf
            self.fault = True
            return self._y
        self._w = w
        self._q = q
        self._y = y
        self._e = e
        self._f = f
        return y
