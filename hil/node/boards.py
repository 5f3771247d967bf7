"""The node's I/O boards: per-unit readings -> converter counts, D/A command counts -> pu
(docs/DESIGN.md "I/O board conventions").

The 4-20 mA mapping is the plant's transducers' own (hil/plant/transducers.py: each channel's
``[io.<channel>].range``, pu at 4 mA and at 20 mA); the DBC scale turns mA into A/D counts
(saturated at the converter's ends). Frequency captures count ``[io].counter_clock_hz`` over one
period of the unit's pulse train (``pulses_per_revolution`` at ``unit.rated_speed_rpm``) or of
the grid PT (``pulses_per_cycle`` at ``grid.rated_frequency_hz``); 0 when no zero crossing comes
within the capture window (``CAPTURE_WINDOW`` s).
"""
from __future__ import annotations

import math

from hil.node.frames import ANALOG_SIGNALS, TPDO_NAMES
from hil.plant.transducers import pu_at_ma

CAPTURE_WINDOW = 0.5   # s: no zero crossing within this window -> 0 counts
NO_SIGNAL_MA = 4.0     # mA an analog input without a transducer reads (the channel's low end)


class IoBoards:
    """A/D inputs, frequency captures and D/A commands of the node, in the DBC's physical units
    (mA, counts)."""

    def __init__(self, transducers, db) -> None:
        ch = transducers.channels
        self.analog = {name: ch[name] for name in ANALOG_SIGNALS if name in ch}
        self.has_blade = "blade" in ch           # no blade transducer: its channel reads 4 mA
        self.clock_hz = float(transducers.counter_clock_hz)
        self.pulse_hz = {name: ch[name].pulse_hz_at_rated for name in ("unit_freq", "grid_freq")}
        sig = db.get_message_by_name(TPDO_NAMES[0]).get_signal_by_name("GateStroke")
        self.ma_min = float(sig.minimum if sig.minimum is not None else 0.0)
        self.ma_max = float(sig.maximum if sig.maximum is not None else 24.0)
        self.ma_per_count = float(sig.scale)
        self.adc_max_counts = (1 << sig.length) - 1
        cap = db.get_message_by_name(TPDO_NAMES[1]).get_signal_by_name("UnitFreqCount")
        self.capture_max = (1 << cap.length) - 1

    def to_ma(self, name: str, pu: float) -> float:
        """A/D input current (mA) of analog channel ``name`` reading ``pu``, within the A/D range."""
        if name == "blade" and not self.has_blade:
            return NO_SIGNAL_MA
        return self.clamp_ma(self.analog[name].current_ma(pu))

    def clamp_ma(self, ma: float) -> float:
        """``ma`` saturated at the A/D's ends (non-finite: the top)."""
        if not math.isfinite(ma):
            return self.ma_max
        return self.ma_min if ma < self.ma_min else (self.ma_max if ma > self.ma_max else ma)

    def capture(self, name: str, pu: float) -> int:
        """Counter counts over one period of frequency channel ``name`` at ``pu`` (0: no zero
        crossing within CAPTURE_WINDOW, or more counts than the capture register holds)."""
        f = pu * self.pulse_hz[name]
        if not math.isfinite(f) or f * CAPTURE_WINDOW < 1.0:
            return 0
        counts = int(round(self.clock_hz / f))
        return counts if counts <= self.capture_max else 0

    @staticmethod
    def cmd_to_pu(ma: float) -> float:
        """D/A command mA -> stroke command pu (4 mA = 0, 20 mA = 1; below 4 mA: 0)."""
        pu = pu_at_ma(ma, 0.0, 1.0)
        return 0.0 if pu < 0.0 else (1.0 if pu > 1.0 else pu)
