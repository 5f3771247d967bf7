"""Frequency-capture driver (测频): period counts -> per-unit frequency.

A ``clock_hz`` counter (10 MHz) gated by one period of the residual-voltage /
PT signal: f = clock_hz / count, per-unit = f / rated_hz (rated 50 Hz ->
200000 counts). Count 0 = no zero crossing in the board's window (signal
lost, or standstill). A count giving more than ``max_pu`` is implausible
(garbage). An invalid sample leaves ``value`` at the last good value.
"""
from __future__ import annotations

import math

FC_OK = 0
FC_NO_SIGNAL = 1
FC_IMPLAUSIBLE = 2
FC_STATUS_NAMES = ("ok", "no_signal", "implausible")


class FrequencyCapture:
    __slots__ = ("name", "clock_hz", "rated_hz", "max_pu", "value", "valid", "status",
                 "count", "_num", "_min_count")

    def __init__(self, name: str, clock_hz: float = 10e6, rated_hz: float = 50.0,
                 max_pu: float = 2.0, initial: float = 0.0) -> None:
        for key, v in (("clock_hz", clock_hz), ("rated_hz", rated_hz), ("max_pu", max_pu)):
            if not (math.isfinite(v) and v > 0.0):
                raise ValueError(f"{name}.{key}: must be a finite number > 0, got {v!r}")
        if not math.isfinite(float(clock_hz) / float(rated_hz) / float(max_pu)):
            # the fewest plausible counts per period: beyond the double range it cannot be compared
            raise ValueError(f"{name}.clock_hz: clock_hz / rated_hz / max_pu must be finite, "
                             f"got {clock_hz!r} / {rated_hz!r} / {max_pu!r}")
        self.name = name
        self.clock_hz = float(clock_hz)
        self.rated_hz = float(rated_hz)
        self.max_pu = float(max_pu)
        self.value = float(initial)
        self.valid = False
        self.status = FC_NO_SIGNAL
        self.count = 0
        self._num = self.clock_hz / self.rated_hz                 # counts per period at 1 pu
        self._min_count = int(math.ceil(self._num / self.max_pu))  # below: implausible

    def update(self, count: int) -> int:
        self.count = count
        if count == 0:
            self.status = FC_NO_SIGNAL
            self.valid = False
            return FC_NO_SIGNAL
        if count < self._min_count:
            self.status = FC_IMPLAUSIBLE
            self.valid = False
            return FC_IMPLAUSIBLE
        self.value = self._num / count
        self.valid = True
        self.status = FC_OK
        return FC_OK

    def pu_to_count(self, pu: float) -> int:
        """Inverse (fake I/O node, tests): per-unit frequency -> capture count (0 if pu <= 0)."""
        if not pu > 0.0:
            return 0
        c = int(round(self._num / pu))
        return 0xFFFFFFFF if c > 0xFFFFFFFF else c
