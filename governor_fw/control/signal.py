"""Blocks of the error signal and the gate command: input hold, dead bands, limiters,
set-point ramps (seed 000, 002).  The law forms the error itself (governor.py ``_error_signal``).

Everything is per-unit: speed/frequency X (1.0 = rated), power P (pu of
rated), stroke Y (0..1 of full stroke).  The blocks are state records with
``__slots__``; their ``step``/``apply`` methods allocate nothing.

Error signal (seed 000), as the law forms it::

    e(k) = [X0(k) - X(k)] + e_p [Pc(k) - P(k)]      power droop e_p
    e(k) = [X0(k) - X(k)] + b_p [Yc(k) - Y(k)]      permanent droop on stroke b_p

Two different dead bands (seed 002, ch. 5 sec. 3, "人工失灵区"):

* :class:`FrequencyDeadBand` -- a *measurement* dead band around the
  frequency set point: a measured X within +-width of X0 is taken as X0
  (masks the frequency-measurement resolution and noise); outside the band
  the measurement passes unchanged.
* :class:`ArtificialDeadBand` -- an *intentional* dead band on the frequency
  part of the error, used by a unit in grid operation so that it does not
  hunt on small grid-frequency fluctuations and keeps its load share; outside
  the band the error is reduced by the band (continuous characteristic
  e' = e - sign(e) * width), so the unit's droop line starts at the band edge.
"""

from __future__ import annotations

import math

__all__ = [
    "SignalHold",
    "FrequencyDeadBand",
    "ArtificialDeadBand",
    "Limiter",
    "RateLimiter",
    "OpeningLimit",
]


def _check_nonneg(name: str, value: float) -> float:
    value = float(value)
    if not math.isfinite(value) or value < 0.0:
        raise ValueError(f"{name} must be a finite number >= 0, got {value!r}")
    return value


class SignalHold:
    """Last-good hold of one analog input (pu).

    ``update(x, valid)`` takes a finite, valid sample as the new ``value``;
    otherwise the last good value is held and the signal counts as *lost*
    once ``hold_ticks`` bad samples in a row have passed.  ``ok``: this
    tick's sample was good; ``nan``: it was flagged valid but not finite.
    Starts lost, at ``initial``.
    """

    __slots__ = ("value", "ok", "lost", "nan", "hold_ticks", "_miss")

    def __init__(self, initial: float, hold_ticks: int) -> None:
        self.value = initial
        self.ok = False
        self.lost = True
        self.nan = False
        self.hold_ticks = hold_ticks
        self._miss = hold_ticks

    def update(self, x: float, valid: bool) -> float:
        if valid and x - x == 0.0:      # finite
            self.value = x
            self.ok = True
            self.lost = False
            self.nan = False
            self._miss = 0
        else:
            self.ok = False
            self.nan = valid            # flagged valid but not finite
            if self._miss < self.hold_ticks:
                self._miss += 1
                self.lost = False
            else:
                self.lost = True
        return self.value


class FrequencyDeadBand:
    """Measurement dead band around the set point (pu).

    ``apply(x0, x)`` returns x0 when |x - x0| <= width, else x unchanged.
    width = 0 disables it.
    """

    __slots__ = ("width",)

    def __init__(self, width: float = 0.0) -> None:
        self.width = _check_nonneg("frequency_dead_band", width)

    def apply(self, setpoint: float, measured: float) -> float:
        if -self.width <= measured - setpoint <= self.width:
            return setpoint
        return measured


class ArtificialDeadBand:
    """Intentional dead band on the frequency error (人工失灵区), pu.

    ``apply(ef)`` -> 0 inside +-width, ef -/+ width outside (continuous).
    Meant for the grid-connected modes only; the law applies it in opening
    and power control and nowhere else.
    """

    __slots__ = ("width",)

    def __init__(self, width: float = 0.0) -> None:
        self.width = _check_nonneg("artificial_dead_band", width)

    def apply(self, freq_error: float) -> float:
        w = self.width
        if freq_error > w:
            return freq_error - w
        if freq_error < -w:
            return freq_error + w
        if freq_error != freq_error:  # NaN passes through; the caller flags it
            return freq_error
        return 0.0


class Limiter:
    """Plain output limiter: clamp to [lo, hi].

    ``active`` is set when the last value was clipped; a NaN input returns
    the last output and sets ``fault`` (no NaN ever leaves the limiter).
    """

    __slots__ = ("lo", "hi", "active", "fault", "last")

    def __init__(self, lo: float = 0.0, hi: float = 1.0) -> None:
        lo = float(lo)
        hi = float(hi)
        if not (math.isfinite(lo) and math.isfinite(hi)) or lo > hi:
            raise ValueError(f"limiter bounds must be finite with lo <= hi, got [{lo!r}, {hi!r}]")
        self.lo = lo
        self.hi = hi
        self.active = False
        self.fault = False
        self.last = lo

    def apply(self, x: float) -> float:
        if x != x:
            self.fault = True
            self.active = False
            return self.last
        self.fault = False
        if x > self.hi:
            x = self.hi
            self.active = True
        elif x < self.lo:
            x = self.lo
            self.active = True
        else:
            self.active = False
        self.last = x
        return x


class RateLimiter:
    """Ramp toward a target at a bounded rate (pu/s), e.g. the power set point.

    ``rate_up``/``rate_down`` are the magnitudes of the allowed rise/fall rates
    (math.inf: no limit).  ``step(target)`` advances one period and returns
    the ramped value; a non-finite target (NaN, +-inf) holds the value, and so does
    ``reset`` with a non-finite value: the ramp never leaves the finite numbers (with an
    infinite rate an infinite target would otherwise become the value).
    """

    __slots__ = ("_up", "_down", "value", "period")

    def __init__(self, rate_up: float, rate_down: float, period: float,
                 initial: float = 0.0) -> None:
        period = float(period)
        if not math.isfinite(period) or period <= 0.0:
            raise ValueError(f"period must be > 0, got {period!r}")
        rate_up = float(rate_up)
        rate_down = float(rate_down)
        for name, r in (("rate_up", rate_up), ("rate_down", rate_down)):
            if r != r or r <= 0.0:
                raise ValueError(f"{name} must be > 0 (math.inf = no limit), got {r!r}")
        initial = float(initial)
        if not math.isfinite(initial):
            raise ValueError(f"initial must be finite, got {initial!r}")
        self.period = period
        self._up = rate_up * period
        self._down = rate_down * period
        self.value = initial

    def reset(self, value: float) -> None:
        value = float(value)
        if value - value == 0.0:        # finite
            self.value = value

    def step(self, target: float) -> float:
        v = self.value
        if target - target != 0.0:      # NaN or +-inf
            return v
        d = target - v
        if d > self._up:
            v += self._up
        elif d < -self._down:
            v -= self._down
        else:
            v = target
        self.value = v
        return v


class OpeningLimit:
    """Opening limit (开度限制): an upper bound on the gate command.

    The limit itself moves toward its target at ``rate`` pu/s (the limit
    motor of a mechanical governor); ``apply(y)`` clips y to the current
    limit and sets ``active`` when it clips.  A NaN y is returned as it is with
    ``fault`` set (the stroke limiter after it holds its last output).
    """

    __slots__ = ("_ramp", "active", "fault")

    def __init__(self, limit: float, rate: float, period: float) -> None:
        limit = float(limit)
        if not (0.0 <= limit <= 1.0):
            raise ValueError(f"opening_limit must be in [0, 1], got {limit!r}")
        self._ramp = RateLimiter(rate, rate, period, limit)
        self.active = False
        self.fault = False

    @property
    def value(self) -> float:
        return self._ramp.value

    def reset(self, limit: float) -> None:
        self._ramp.reset(limit)

    def step(self, target: float) -> float:
        """Move the limit one period toward ``target`` (clamped to 0..1)."""
        if target > 1.0:
            target = 1.0
        elif target < 0.0:
            target = 0.0
        return self._ramp.step(target)

    def apply(self, y: float) -> float:
        lim = self._ramp.value
        self.fault = y != y
        if y > lim:
            self.active = True
            return lim
        self.active = False
        return y
