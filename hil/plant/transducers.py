"""Transducers carried by the I/O boards: stroke (gate, blade), power, head,
unit and grid frequency.

Each channel turns the true value v (pu) into a reading (pu):

    reading = quantize(v + offset + noise_std * N(0, 1), resolution)

then, for the 4-20 mA channels, saturates at the transducer's output limits
(NAMUR NE 43: 3.8 mA .. 20.5 mA, i.e. the pu values at those currents of the
channel's linear range [pu at 4 mA, pu at 20 mA]); frequency channels are
clipped at >= 0. `resolution` = 0 means no quantization (the A/D or the
frequency counter of the I/O node quantizes anyway).

Noise is deterministic: a numpy Generator seeded with `[io] seed`, restarted
by every `plant.reset(...)`, draws standard normals in blocks (no per-step
numpy allocation) consumed in a fixed channel order, so a run is
reproducible bit for bit.

Conversion to converter counts is the I/O node's job (hil/node/boards.py); it
uses `Transducer.current_ma` (the 4-20 mA mapping, `ma_at_pu`/`pu_at_ma`, which
also serves its D/A commands) and, for the frequency channels,
`counter_clock_hz` and `pulse_hz_at_rated` (pulses per second at 1 pu), so that
count = counter_clock_hz / (reading * pulse_hz_at_rated).
"""
from __future__ import annotations

import numpy as np

from hil.plant.records import Readings

NAMUR_LOW_MA = 3.8
NAMUR_HIGH_MA = 20.5
_BLOCK = 4096


def ma_at_pu(pu: float, lo: float, hi: float) -> float:
    """Loop current (mA) of a 4-20 mA channel whose linear range is lo (pu at 4 mA) .. hi (pu at 20 mA)."""
    return 4.0 + 16.0 * (pu - lo) / (hi - lo)


def pu_at_ma(ma: float, lo: float, hi: float) -> float:
    """pu value a 4-20 mA channel of linear range lo (4 mA) .. hi (20 mA) stands for at ``ma`` mA."""
    return lo + (ma - 4.0) / 16.0 * (hi - lo)


class Transducer:
    """One channel. Analog: `range_lo` (pu at 4 mA), `range_hi` (pu at 20 mA)."""

    __slots__ = ("name", "analog", "range_lo", "range_hi", "resolution", "offset", "noise_std",
                 "clip_lo", "clip_hi", "counter_clock_hz", "pulse_hz_at_rated")

    def __init__(self, name, cfg, analog, counter_clock_hz=0.0, pulse_hz_at_rated=0.0):
        self.name = name
        self.analog = analog
        self.resolution = cfg["resolution"]
        self.offset = cfg["offset"]
        self.noise_std = cfg["noise_std"]
        self.counter_clock_hz = counter_clock_hz
        self.pulse_hz_at_rated = pulse_hz_at_rated
        if analog:
            self.range_lo, self.range_hi = cfg["range"]
            a = self.pu_at_ma(NAMUR_LOW_MA)
            b = self.pu_at_ma(NAMUR_HIGH_MA)
            self.clip_lo, self.clip_hi = min(a, b), max(a, b)
        else:
            self.range_lo, self.range_hi = 0.0, float("inf")
            self.clip_lo, self.clip_hi = 0.0, float("inf")

    def pu_at_ma(self, ma: float) -> float:
        """pu value the transducer reports as `ma` milliamperes (linear range)."""
        return pu_at_ma(ma, self.range_lo, self.range_hi)

    def current_ma(self, reading: float) -> float:
        """Loop current (mA) for a reading (pu) of this analog channel."""
        return ma_at_pu(reading, self.range_lo, self.range_hi)

    def convert(self, value: float, z: float) -> float:
        v = value + self.offset + self.noise_std * z
        r = self.resolution
        if r > 0.0:
            v = round(v / r) * r
        if v < self.clip_lo:
            v = self.clip_lo
        elif v > self.clip_hi:
            v = self.clip_hi
        return v


class TransducerSet:
    """All channels of one plant; `measure(state)` -> Readings."""

    def __init__(self, cfg):
        io = cfg.sections["io"]
        self.seed = io["seed"]
        self.counter_clock_hz = io["counter_clock_hz"]
        rpm = cfg.sections["unit"]["rated_speed_rpm"]
        f_rated = cfg.sections["grid"]["rated_frequency_hz"]
        uf = cfg.sections["io.unit_freq"]
        gf = cfg.sections["io.grid_freq"]
        self.channels = {
            "gate": Transducer("gate", cfg.sections["io.gate"], True),
            "power": Transducer("power", cfg.sections["io.power"], True),
            "head": Transducer("head", cfg.sections["io.head"], True),
            "unit_freq": Transducer("unit_freq", uf, False, self.counter_clock_hz,
                                    rpm / 60.0 * uf["pulses_per_revolution"]),
            "grid_freq": Transducer("grid_freq", gf, False, self.counter_clock_hz,
                                    f_rated * gf["pulses_per_cycle"]),
        }
        if "io.blade" in cfg.sections:
            self.channels["blade"] = Transducer("blade", cfg.sections["io.blade"], True)
        self._gate = self.channels["gate"]
        self._power = self.channels["power"]
        self._head = self.channels["head"]
        self._uf = self.channels["unit_freq"]
        self._gf = self.channels["grid_freq"]
        self._blade = self.channels.get("blade")
        self.reset()

    def reset(self) -> None:
        self._rng = np.random.default_rng(self.seed)
        self._refill()

    def _refill(self) -> None:
        self._z = self._rng.standard_normal(_BLOCK).tolist()
        self._i = 0

    def _next(self) -> float:
        i = self._i
        if i >= _BLOCK:
            self._refill()
            i = 0
        self._i = i + 1
        return self._z[i]

    def measure(self, state) -> Readings:
        """Transducer outputs (pu) for a State; six noise draws per call, fixed order."""
        if self._i + 6 > _BLOCK:
            self._refill()
        z = self._z
        i = self._i
        self._i = i + 6
        r = Readings()
        r.t = state.t
        r.gate = self._gate.convert(state.gate, z[i])
        r.power = self._power.convert(state.power, z[i + 1])
        r.head = self._head.convert(state.head, z[i + 2])
        r.unit_freq = self._uf.convert(state.speed, z[i + 3])
        r.grid_freq = self._gf.convert(state.grid_freq, z[i + 4])
        r.blade = self._blade.convert(state.blade, z[i + 5]) if self._blade is not None else 0.0
        return r
