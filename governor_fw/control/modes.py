"""Mode state machine of the governor (seed 002 chapter map; ARCHITECTURE).

Pure: :meth:`ModeMachine.step` takes this tick's DI bits, commands and the
already validated measurements, and leaves the mode, the grid control mode
and the event bits of this tick in the record.  What each mode does with the
gate is the control law's job (``governor.py``); the machine only decides
*which* mode applies.

Modes (the ``mode`` output of the law; the numbers are in ``codes.py``)::

    STOPPED          gate closed, waiting for a start request
    STARTING         start opening limit: gate opened to the start opening,
                     held until the speed reaches ``start_release_speed``
    NO_LOAD          speed control, no-load gains, frequency tracking and
                     synchronization permit
    GRID_OPENING     breaker closed, opening control (droop b_p on stroke)
    GRID_POWER       breaker closed, power control (droop e_p on power)
    GRID_FREQUENCY   breaker closed, frequency control (b_p, no artificial dead band)
    LOAD_REJECTION   breaker opened while loaded: no-load gains, regain speed
    NORMAL_STOP      gate closed at a controlled rate
    EMERGENCY_STOP   gate closed at maximum rate, shutdown solenoid energized

Transitions::

    any            --estop request / trip-->             EMERGENCY_STOP
    STOPPED        --start (edge), start allowed-->      STARTING
    STARTING       --speed >= start_release_speed-->     NO_LOAD
    STARTING       --start_timeout elapsed-->            NORMAL_STOP (EV_START_FAILED)
    NO_LOAD        --breaker closes-->                   GRID_<control mode>
    GRID_*         --breaker opens, loaded-->            LOAD_REJECTION
    GRID_*         --breaker opens, unloaded-->          NO_LOAD
    GRID_*         --control mode request-->             GRID_<requested>
    GRID_POWER     --power measurement lost-->           GRID_OPENING
    LOAD_REJECTION --|speed - X0| < band for settle time--> NO_LOAD
    STARTING, NO_LOAD, GRID_*, LOAD_REJECTION --stop (edge)--> NORMAL_STOP
    NORMAL_STOP    --gate command 0 and speed < stopped_speed--> STOPPED
    EMERGENCY_STOP --reset (edge), no estop, no trip, speed < stopped_speed
                     (or unknown)-->                     STOPPED

Start and stop requests act on their rising edge (the LCU pulses them);
the emergency stop request acts on its level and blocks the reset while it
is held.
"""

from __future__ import annotations

import math

from governor_fw.control.codes import (  # the numbers live in codes.py; re-exported here
    CONTROL_FREQUENCY, CONTROL_NONE, CONTROL_OPENING, CONTROL_POWER,
    EV_BREAKER_CLOSED, EV_BREAKER_OPENED, EV_CONTROL_MODE_CHANGE, EV_ESTOP, EV_ESTOP_RESET,
    EV_LOAD_REJECTION, EV_MODE_CHANGE, EV_REQUEST_IGNORED, EV_START, EV_START_FAILED, EV_STOP,
    MODE_EMERGENCY_STOP, MODE_GRID_FREQUENCY, MODE_GRID_OPENING, MODE_GRID_POWER,
    MODE_LOAD_REJECTION, MODE_NAMES, MODE_NO_LOAD, MODE_NORMAL_STOP, MODE_STARTING, MODE_STOPPED,
)

__all__ = [
    "MODE_STOPPED", "MODE_STARTING", "MODE_NO_LOAD", "MODE_GRID_OPENING",
    "MODE_GRID_POWER", "MODE_GRID_FREQUENCY", "MODE_LOAD_REJECTION",
    "MODE_NORMAL_STOP", "MODE_EMERGENCY_STOP", "MODE_NAMES",
    "CONTROL_NONE", "CONTROL_OPENING", "CONTROL_POWER", "CONTROL_FREQUENCY",
    "EV_MODE_CHANGE", "EV_START", "EV_STOP", "EV_ESTOP", "EV_BREAKER_CLOSED",
    "EV_BREAKER_OPENED", "EV_LOAD_REJECTION", "EV_START_FAILED",
    "EV_CONTROL_MODE_CHANGE", "EV_ESTOP_RESET", "EV_REQUEST_IGNORED",
    "ModeMachine", "is_grid_mode",
]


def is_grid_mode(mode: int) -> bool:
    return MODE_GRID_OPENING <= mode <= MODE_GRID_FREQUENCY


# The tick counters are 32-bit (the C port, gfw_modes.c): a timeout is at most this many
# periods (one more tick must still count), and the ticks-in-mode count saturates.
TICKS_MAX = 0xFFFFFFFE
_COUNT_MAX = 0xFFFFFFFF


def _ticks(name: str, t: float, period: float) -> int:
    """ceil(t / T) periods; ValueError beyond TICKS_MAX (t / T may overflow to inf)."""
    x = t / period
    if not x <= TICKS_MAX:
        raise ValueError(f"{name} must be at most {TICKS_MAX} periods of {period!r} s, got {t!r}")
    return int(math.ceil(x))


class ModeMachine:
    """Mode state record.

    Args (times in s, speeds/powers/strokes in pu):
        period: control period T.
        start_release_speed: speed at which STARTING hands over to NO_LOAD.
        start_timeout: longest STARTING before a start failure.
        stopped_speed: standstill speed (NORMAL_STOP -> STOPPED, estop reset).
        load_rejection_power: power above which a breaker opening is a load
            rejection (used when the power measurement is valid).
        load_rejection_gate: gate command above which it is a load rejection
            (used when the power measurement is not valid).
        load_rejection_band: |speed - X0| that ends a load rejection ...
        load_rejection_settle_time: ... when held this long.
        control_mode: initial grid control mode (CONTROL_OPENING/POWER/FREQUENCY).
    """

    __slots__ = (
        "mode", "control_mode", "events", "changed",
        "_start_prev", "_stop_prev", "_reset_prev", "_breaker_prev",
        "_ticks_in_mode", "_settle", "_start_ticks", "_settle_ticks",
        "start_release_speed", "stopped_speed", "load_rejection_power",
        "load_rejection_gate", "load_rejection_band", "_loaded",
    )

    def __init__(self, period: float, *, start_release_speed: float = 0.9,
                 start_timeout: float = 120.0, stopped_speed: float = 0.05,
                 load_rejection_power: float = 0.05, load_rejection_gate: float = 0.2,
                 load_rejection_band: float = 0.01, load_rejection_settle_time: float = 2.0,
                 control_mode: int = CONTROL_OPENING) -> None:
        for name, v in (("period", period), ("start_timeout", start_timeout),
                        ("load_rejection_band", load_rejection_band)):
            if not (math.isfinite(v) and v > 0.0):
                raise ValueError(f"{name} must be finite and > 0, got {v!r}")
        for name, v in (("start_release_speed", start_release_speed),
                        ("stopped_speed", stopped_speed),
                        ("load_rejection_power", load_rejection_power),
                        ("load_rejection_gate", load_rejection_gate),
                        ("load_rejection_settle_time", load_rejection_settle_time)):
            if not (math.isfinite(v) and v >= 0.0):
                raise ValueError(f"{name} must be finite and >= 0, got {v!r}")
        start_ticks = _ticks("start_timeout", start_timeout, period)
        settle_ticks = _ticks("load_rejection_settle_time", load_rejection_settle_time, period)
        if control_mode not in (CONTROL_OPENING, CONTROL_POWER, CONTROL_FREQUENCY):
            raise ValueError(f"control_mode must be 1 (opening), 2 (power) or 3 (frequency), got {control_mode!r}")
        self.start_release_speed = float(start_release_speed)
        self.stopped_speed = float(stopped_speed)
        self.load_rejection_power = float(load_rejection_power)
        self.load_rejection_gate = float(load_rejection_gate)
        self.load_rejection_band = float(load_rejection_band)
        self.control_mode = control_mode
        self._start_ticks = start_ticks
        self._settle_ticks = settle_ticks
        self.reset()

    def reset(self) -> None:
        self.mode = MODE_STOPPED
        self.events = 0
        self.changed = False
        self._start_prev = False
        self._stop_prev = False
        self._reset_prev = False
        self._breaker_prev = False
        self._ticks_in_mode = 0
        self._settle = 0
        self._loaded = False

    def _go(self, mode: int) -> None:
        self.mode = mode
        self.changed = True
        self.events |= EV_MODE_CHANGE
        self._ticks_in_mode = 0
        self._settle = 0

    def step(self, *, breaker_closed: bool, start: bool, stop: bool, estop: bool,
             estop_reset: bool, control_mode_request: int, speed: float,
             speed_known: bool, power: float, power_known: bool, gate_cmd: float,
             freq_setpoint: float, trip: bool, start_allowed: bool) -> int:
        """Advance one tick; returns the new mode (also in ``mode``).

        ``trip``: a protection demands an emergency stop (overspeed, speed
        lost with the breaker open...).  ``start_allowed``: no fault blocks a start.
        """
        start_edge = start and not self._start_prev
        stop_edge = stop and not self._stop_prev
        reset_edge = estop_reset and not self._reset_prev
        breaker_edge_close = breaker_closed and not self._breaker_prev
        breaker_edge_open = self._breaker_prev and not breaker_closed
        self._start_prev = start
        self._stop_prev = stop
        self._reset_prev = estop_reset
        self._breaker_prev = breaker_closed
        ev = 0
        if breaker_edge_close:
            ev |= EV_BREAKER_CLOSED
        if breaker_edge_open:
            ev |= EV_BREAKER_OPENED
        self.events = ev
        self.changed = False
        m = self.mode
        if self._ticks_in_mode < _COUNT_MAX:
            self._ticks_in_mode += 1

        cm = self.control_mode
        if control_mode_request in (CONTROL_OPENING, CONTROL_POWER, CONTROL_FREQUENCY) \
                and control_mode_request != cm:
            cm = control_mode_request
        if cm == CONTROL_POWER and not power_known:
            cm = CONTROL_OPENING  # power control needs the power measurement
        if cm != self.control_mode:
            self.control_mode = cm
            self.events |= EV_CONTROL_MODE_CHANGE

        if m != MODE_EMERGENCY_STOP and (estop or trip):
            self._go(MODE_EMERGENCY_STOP)
            self.events |= EV_ESTOP
            return self.mode

        if m == MODE_EMERGENCY_STOP:
            if reset_edge:
                if not estop and not trip and (not speed_known or speed < self.stopped_speed):
                    self._go(MODE_STOPPED)
                    self.events |= EV_ESTOP_RESET
                else:
                    self.events |= EV_REQUEST_IGNORED
            return self.mode

        if m == MODE_STOPPED:
            if start_edge:
                if start_allowed:
                    self._go(MODE_STARTING)
                    self.events |= EV_START
                else:
                    self.events |= EV_REQUEST_IGNORED
            elif stop_edge or reset_edge:
                pass  # already stopped
            return self.mode

        if m == MODE_NORMAL_STOP:
            if start_edge or reset_edge:
                self.events |= EV_REQUEST_IGNORED
            if gate_cmd <= 0.0 and (not speed_known or speed < self.stopped_speed):
                self._go(MODE_STOPPED)
            return self.mode

        # running modes: STARTING, NO_LOAD, GRID_*, LOAD_REJECTION
        if stop_edge:
            self._go(MODE_NORMAL_STOP)
            self.events |= EV_STOP
            return self.mode
        if start_edge or reset_edge:
            self.events |= EV_REQUEST_IGNORED

        if m == MODE_STARTING:
            if breaker_closed:
                self._go(MODE_GRID_OPENING + cm - 1)
            elif speed_known and speed >= self.start_release_speed:
                self._go(MODE_NO_LOAD)
            elif self._ticks_in_mode > self._start_ticks:
                self._go(MODE_NORMAL_STOP)
                self.events |= EV_START_FAILED | EV_STOP
        elif m == MODE_NO_LOAD:
            if breaker_closed:
                self._go(MODE_GRID_OPENING + cm - 1)
        elif m == MODE_LOAD_REJECTION:
            if breaker_closed and breaker_edge_close:
                self._go(MODE_GRID_OPENING + cm - 1)
            elif speed_known and -self.load_rejection_band < speed - freq_setpoint < self.load_rejection_band:
                self._settle += 1
                if self._settle >= self._settle_ticks:
                    self._go(MODE_NO_LOAD)
            else:
                self._settle = 0
        else:  # grid modes
            if not breaker_closed:
                # judged on the previous tick: the power transducer reads 0
                # as soon as the breaker is open
                if self._loaded:
                    self._go(MODE_LOAD_REJECTION)
                    self.events |= EV_LOAD_REJECTION
                else:
                    self._go(MODE_NO_LOAD)
            elif m != MODE_GRID_OPENING + cm - 1:
                self._go(MODE_GRID_OPENING + cm - 1)
        if power_known:
            self._loaded = power > self.load_rejection_power
        else:
            self._loaded = gate_cmd > self.load_rejection_gate
        return self.mode
