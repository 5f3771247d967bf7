"""A/D and D/A converter drivers: counts <-> per-unit, NAMUR NE 43 checks.

Board convention (docs/DESIGN.md): 16-bit converters, 0..65535 counts =
0..24 mA; 4-20 mA transducers (4 mA = low end of the span, 20 mA = high end).
NAMUR NE 43 on the A/D side:

=============== ============ ==========================================
current          status       action
=============== ============ ==========================================
<= 3.6 mA        OPEN         open circuit / transducer fault: invalid
3.6 .. 3.8 mA    WARNING      clamped to the low end, flagged
3.8 .. 20.5 mA   OK           measurement (clamped to the span)
20.5 .. 21 mA    WARNING      clamped to the high end, flagged
>= 21.0 mA       OVERRANGE    short / beyond the span: invalid
=============== ============ ==========================================

Thresholds are integer counts computed once at init (as the C port will):
the count nearest to each NAMUR current, so a board that encodes exactly
3.6 mA or 21.0 mA is classified as a fault.
An invalid sample leaves ``value`` at the last good value (hold).
"""
from __future__ import annotations

import math

ADC_FULL_SCALE = 65535
MA_FULL_SCALE = 24.0
COUNTS_PER_MA = ADC_FULL_SCALE / MA_FULL_SCALE

AI_OK = 0
AI_WARNING = 1
AI_OPEN = 2
AI_OVERRANGE = 3
AI_STATUS_NAMES = ("ok", "warning", "open_circuit", "overrange")


def ma_to_count(ma: float) -> int:
    """mA -> nearest converter count, halves rounded up as in C (saturated 0..65535)."""
    c = int(math.floor(ma * COUNTS_PER_MA + 0.5))
    return 0 if c < 0 else ADC_FULL_SCALE if c > ADC_FULL_SCALE else c


def count_to_ma(count: int) -> float:
    return count * (MA_FULL_SCALE / ADC_FULL_SCALE)


def _check_span(name: str, lo: float, hi: float) -> None:
    """Refuses a span the drivers cannot scale: not finite, empty, or so wide (hi - lo beyond the
    double range) or so narrow (|hi - lo| below ~2.4e-304: counts per pu beyond it) that a
    scale factor would be inf or 0 and a sample NaN."""
    ok = math.isfinite(lo) and math.isfinite(hi) and hi != lo
    if ok:
        ok = math.isfinite(hi - lo) and math.isfinite(16.0 * COUNTS_PER_MA / (hi - lo))
    if not ok:
        raise ValueError(f"{name}: span must be finite with the 4 mA and 20 mA values different "
                         f"(and hi - lo a finite number of counts per pu), got {lo!r}..{hi!r}")


class AnalogInput:
    """One 4-20 mA A/D channel. ``update(count)`` returns its status code.

    ``lo_pu`` is the value at 4 mA, ``hi_pu`` at 20 mA (hi < lo for a
    reverse-acting transducer)."""

    __slots__ = ("name", "lo_pu", "hi_pu", "value", "valid", "status", "count",
                 "_open_max", "_warn_lo", "_c4", "_c20", "_warn_hi", "_short_min", "_pu_per_count")

    def __init__(self, name: str, lo_pu: float, hi_pu: float, initial: float | None = None) -> None:
        _check_span(name, lo_pu, hi_pu)
        self.name = name
        self.lo_pu = float(lo_pu)
        self.hi_pu = float(hi_pu)
        self.value = self.lo_pu if initial is None else float(initial)
        self.valid = False
        self.status = AI_OPEN
        self.count = 0
        # band limits = the count nearest to the NAMUR current (what an I/O board
        # or cantools produces when it encodes that current)
        self._open_max = ma_to_count(3.6)      # <= : open circuit
        self._warn_lo = ma_to_count(3.8)       # < : warning band (low)
        self._c4 = 4.0 * COUNTS_PER_MA
        self._c20 = 20.0 * COUNTS_PER_MA
        self._warn_hi = ma_to_count(20.5)      # > : warning band (high)
        self._short_min = ma_to_count(21.0)    # >= : short / overrange
        self._pu_per_count = (self.hi_pu - self.lo_pu) / (self._c20 - self._c4)

    def update(self, count: int) -> int:
        self.count = count
        if count <= self._open_max:
            self.status = AI_OPEN
            self.valid = False
            return AI_OPEN
        if count >= self._short_min:
            self.status = AI_OVERRANGE
            self.valid = False
            return AI_OVERRANGE
        status = AI_WARNING if (count < self._warn_lo or count > self._warn_hi) else AI_OK
        c = float(count)
        if c < self._c4:
            c = self._c4
        elif c > self._c20:
            c = self._c20
        self.value = self.lo_pu + (c - self._c4) * self._pu_per_count
        self.valid = True
        self.status = status
        return status


class AnalogOutput:
    """One 4-20 mA D/A channel: stroke command (pu) -> count, saturated.

    ``lo_pu`` is the value at 4 mA, ``hi_pu`` at 20 mA (a reverse-acting
    servo valve has hi < lo)."""

    __slots__ = ("name", "lo_pu", "hi_pu", "count", "_c4", "_counts_per_pu", "_min", "_max")

    def __init__(self, name: str, lo_pu: float = 0.0, hi_pu: float = 1.0) -> None:
        _check_span(name, lo_pu, hi_pu)
        self.name = name
        self.lo_pu = float(lo_pu)
        self.hi_pu = float(hi_pu)
        self._c4 = 4.0 * COUNTS_PER_MA
        self._counts_per_pu = 16.0 * COUNTS_PER_MA / (self.hi_pu - self.lo_pu)
        self._min = min(self.lo_pu, self.hi_pu)
        self._max = max(self.lo_pu, self.hi_pu)
        self.count = int(self._c4 + 0.5)    # 4 mA

    def write(self, value_pu: float) -> int:
        """Set the output; a non-finite command holds the last count."""
        if value_pu != value_pu or value_pu in (math.inf, -math.inf):
            return self.count
        if value_pu < self._min:
            value_pu = self._min
        elif value_pu > self._max:
            value_pu = self._max
        c = int(self._c4 + (value_pu - self.lo_pu) * self._counts_per_pu + 0.5)
        self.count = 0 if c < 0 else ADC_FULL_SCALE if c > ADC_FULL_SCALE else c
        return self.count

    def to_pu(self, count: int) -> float:
        """Inverse mapping (for tests and the trace): count -> pu."""
        return self.lo_pu + (count - self._c4) / self._counts_per_pu
