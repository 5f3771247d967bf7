"""Injected faults, all in one place: on a reading (pu), on its converter value (mA, counts) and
on the TPDO frames (docs/DESIGN.md "Scenario files", action ``fault``; docs/FAULTS.md).

``fault`` on ``gate``/``blade``/``power``/``head``/``unit_freq``/``grid_freq``:

=============  =========================================================
ok             healthy again
off            transducer unpowered: 0 mA (capture: 0 counts)
open_circuit   loop broken: ``value`` mA (default 0.0; capture: 0 counts)
stuck          frozen at the reading of the fault's first tick
garbage        uniform random converter counts over the full range (seeded)
bias           reading + ``value`` pu
noise          reading + N(0, ``value``) pu (seeded)
drop           the frame carrying the signal is not sent (``value`` =
               probability per tick, default 1)
delay          the reading is ``value`` ticks old
=============  =========================================================

and on ``input_frames``: ``off`` (no TPDO at all), ``drop`` (all TPDOs of a tick dropped with
probability ``value``, default 1), ``delay`` (``value`` ticks: the TPDOs sent are those of tick
k - value, tags included, i.e. stale), ``stuck`` (the TPDOs of the fault's first tick, repeated),
``garbage`` (random payload bytes and length), ``ok``.

Every random draw comes from the one seeded generator the node hands in, in a fixed order per
tick (readings, A/D garbage, capture garbage, drops, frame garbage), so a run repeats bit for bit.
The values of a scenario's faults are checked by hil/scenario.py (shared with the bench).
"""
from __future__ import annotations

import collections

import numpy as np

from hil.node.frames import ANALOG_SIGNALS, CAPTURE_SIGNALS, TPDO_NAMES
from hil.scenario import FAULT_SIGNALS

N_FRAMES = len(TPDO_NAMES)


class SignalFault:
    """The fault on one signal: its kind, value, and the reading/frames frozen by ``stuck``."""

    __slots__ = ("kind", "value", "frozen", "onset")

    def __init__(self) -> None:
        self.kind = "ok"
        self.value = None
        self.frozen = None
        self.onset = True


class FaultInjector:
    """Fault state per signal; the history needed by ``delay`` is preallocated."""

    def __init__(self, rng: np.random.Generator, max_delay: int, boards, counters) -> None:
        self.rng = rng
        self.boards = boards            # IoBoards: the converter ranges garbage and open circuits use
        self.counters = counters        # the node's Counters (tpdo_garbage)
        self.faults = {name: SignalFault() for name in FAULT_SIGNALS}
        self.history = {name: collections.deque(maxlen=max_delay + 1)
                        for name in FAULT_SIGNALS if name != "input_frames"}
        self.frame_history: collections.deque = collections.deque(maxlen=max_delay + 1)
        # which TPDO carries each signal, for ``drop`` (the DBC's layout)
        self._frame_of = tuple((name, idx) for name, (idx, _) in {**ANALOG_SIGNALS, **CAPTURE_SIGNALS}.items())
        self._drop = [False] * N_FRAMES

    def set(self, signal_name: str, kind: str, value) -> None:
        f = self.faults[signal_name]
        f.kind = kind
        f.value = value
        f.frozen = None
        f.onset = True

    # -- on the reading (pu) -------------------------------------------------
    def reading(self, name: str, pu: float) -> float:
        """The reading (pu) of signal ``name`` sent on, from the healthy one ``pu``; the healthy
        one is kept for ``delay``."""
        self.history[name].append(pu)
        f = self.faults[name]
        kind = f.kind
        if kind == "ok":
            return pu
        if kind == "stuck":
            if f.frozen is None:
                f.frozen = pu
            return f.frozen
        if kind == "bias":
            return pu + f.value
        if kind == "noise":
            return pu + float(self.rng.normal(0.0, f.value)) if f.value > 0 else pu
        if kind == "delay":
            hist = self.history[name]
            d = int(f.value)
            return hist[-1 - d] if len(hist) > d else hist[0]
        return pu

    # -- on the converter value (mA, counts) ----------------------------------
    def analog_ma(self, name: str, pu: float) -> float:
        """A/D input (mA) of analog signal ``name`` whose reading is ``pu``."""
        f = self.faults[name]
        kind = f.kind
        io = self.boards
        if kind == "off":
            return 0.0
        if kind == "open_circuit":
            return io.clamp_ma(0.0 if f.value is None else float(f.value))
        if kind == "garbage":
            return int(self.rng.integers(0, io.adc_max_counts + 1)) * io.ma_per_count
        return io.to_ma(name, pu)

    def capture_counts(self, name: str, pu: float) -> int:
        """Frequency-capture counts of signal ``name`` whose reading is ``pu``."""
        kind = self.faults[name].kind
        io = self.boards
        if kind in ("off", "open_circuit"):
            return 0
        if kind == "garbage":
            return int(self.rng.integers(0, io.capture_max + 1))
        return io.capture(name, pu)

    # -- on the frames --------------------------------------------------------
    def drops(self, name: str) -> bool:
        """A ``drop`` fault on ``name`` withholds its frame this tick (one draw unless p >= 1)."""
        f = self.faults[name]
        if f.kind != "drop":
            return False
        p = 1.0 if f.value is None else f.value
        return p >= 1.0 or float(self.rng.random()) < p

    def frames(self, frames: list) -> list:
        """The TPDO payloads sent this tick (None: not sent), from the healthy ``frames``."""
        faults = self.faults
        drop = self._drop
        for i in range(N_FRAMES):
            drop[i] = False
        for name, idx in self._frame_of:
            if faults[name].kind == "drop" and self.drops(name):
                drop[idx] = True
        f = faults["input_frames"]
        self.frame_history.append(frames)
        kind = f.kind
        if kind == "off" or (kind == "drop" and self.drops("input_frames")):
            return [None] * N_FRAMES
        if kind == "delay":
            hist = self.frame_history
            d = int(f.value)
            frames = hist[-1 - d] if len(hist) > d else [None] * N_FRAMES
        elif kind == "stuck":
            if f.frozen is None:
                f.frozen = frames
            frames = f.frozen
        elif kind == "garbage":
            self.counters.tpdo_garbage += N_FRAMES
            frames = [bytes(self.rng.integers(0, 256, int(self.rng.integers(0, 9)), dtype=np.uint8))
                      for _ in frames]
        return [None if drop[i] else data for i, data in enumerate(frames)]
