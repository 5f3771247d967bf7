"""Identification test mode of the governor (seed 001 ch. 2, 8, 14): a PRBS on the unit.

Two test loops (``loop``, parameter IDENT_LOOP):

* ``LOOP_GATE`` (0), open loop / opening control: the regulator is suspended
  and the gate command is the opening at the start of the test plus the
  PRBS, slew-limited by the gate rate limit; the opening limit and the
  stroke limits of the law still apply after it.  The regulator takes over
  bumplessly from the gate command when the test ends.  Because nothing
  governs the speed meanwhile, the test aborts when |speed - X0| exceeds
  ``speed_band``.
* ``LOOP_SETPOINT`` (1), closed loop: the PRBS is added to the power set
  point Pc in power control, to the frequency set point X0 in the other
  regulated modes (no load / isolated, opening and frequency control); the
  regulator runs as usual (closed-loop identification, direct method).

A test may start (command CMD_IDENT_START) in no load and the grid modes;
it ends after ``periods`` whole periods of the M-sequence (0: until
CMD_IDENT_STOP), on CMD_IDENT_STOP, and aborts on any fault of the law --
a governor fault (the law's GOVERNOR_FAULT_MASK) at once, a signal fault
(an input the law is holding at its last good value, an invalid set point)
once it lasts longer than the law's own signal-loss hold, so that one late
input frame, which the firmware tolerates, does not end a test -- on any
mode change and (open loop) outside the speed band.  Each start,
end and abort is an event bit of the tick (the law reports them; the
telemetry turns them into STATUSTEXT); ``state`` is the status
(IDENT_OFF / IDENT_OPEN_LOOP / IDENT_CLOSED_LOOP).

Settings reach the record through :meth:`IdentTest.configure` (outside the
tick: boot and live reconfiguration); a running test keeps the settings it
started with.

C equivalent: ``ident_test_t`` with an embedded ``prbs_t`` for the running
test and one for the staged settings; ``ident_request``, ``ident_tick``,
``ident_gate`` take and return scalars, nothing is allocated in the tick.  The C port:
governor_fw/c/gfw_ident.{h,c}.
"""

from __future__ import annotations

from governor_fw.control.codes import (EV_IDENT_ABORTED, EV_IDENT_DONE, EV_IDENT_STARTED,  # re-exported
                                       IDENT_CLOSED_LOOP, IDENT_OFF, IDENT_OPEN_LOOP, IDENT_STATE_NAMES,
                                       MODE_GRID_FREQUENCY, MODE_GRID_OPENING, MODE_GRID_POWER,
                                       MODE_NO_LOAD)
from governor_fw.control.prbs import PrbsState, prbs_copy, prbs_init, prbs_step

__all__ = ["IdentTest", "LOOP_GATE", "LOOP_SETPOINT", "IDENT_OFF", "IDENT_OPEN_LOOP",
           "IDENT_CLOSED_LOOP", "EV_IDENT_STARTED", "EV_IDENT_DONE", "EV_IDENT_ABORTED",
           "IDENT_STATE_NAMES"]

LOOP_GATE = 0          # PRBS on the gate command, regulator suspended (open loop)
LOOP_SETPOINT = 1      # PRBS on the speed / power set point (closed loop)

_REQ_NONE = 0
_REQ_START = 1
_REQ_STOP = 2


def _regulated(mode: int) -> bool:
    return mode == MODE_NO_LOAD or MODE_GRID_OPENING <= mode <= MODE_GRID_FREQUENCY


class IdentTest:
    """State record of the identification test (see the module docstring)."""

    __slots__ = ("prbs", "_staged", "loop", "periods", "speed_band", "_next_loop", "_next_periods",
                 "_next_band", "state", "request", "mode", "hold", "x0_offset", "pc_offset",
                 "fault_mask", "fault_hold", "_fault_ticks")

    def __init__(self) -> None:
        self.prbs = PrbsState()        # the running test's generator
        self._staged = PrbsState()     # settings for the next start
        self.loop = LOOP_GATE
        self.periods = 0
        self.speed_band = 0.05
        self._next_loop = LOOP_GATE
        self._next_periods = 0
        self._next_band = 0.05
        self.state = IDENT_OFF
        self.request = _REQ_NONE
        self.mode = 0                  # the mode the test runs in
        self.hold = 0.0                # opening held by the open-loop test, pu
        self.x0_offset = 0.0           # PRBS on X0 this tick, pu
        self.pc_offset = 0.0           # PRBS on Pc this tick, pu
        self.fault_mask = 0            # faults that abort at once (the law's governor faults)
        self.fault_hold = 0            # ticks any other fault may last (the law's signal-loss hold)
        self._fault_ticks = 0

    def configure(self, register_length: int, clock_ticks: int, amplitude: float, seed: int,
                  loop: int, periods: int, speed_band: float, fault_mask: int = 0, fault_hold: int = 0) -> None:
        """Settings for the next test (validated: ValueError).  Outside the tick.  fault_mask: the
        fault bits that abort a test at once; any other fault aborts it after fault_hold ticks."""
        if loop not in (LOOP_GATE, LOOP_SETPOINT) or isinstance(loop, bool):
            raise ValueError(f"ident loop: must be {LOOP_GATE} (gate) or {LOOP_SETPOINT} (set point), got {loop!r}")
        prbs_init(self._staged, register_length, clock_ticks, amplitude, seed)
        self._next_loop = loop
        self._next_periods = int(periods)
        self._next_band = float(speed_band)
        self.fault_mask = int(fault_mask)
        self.fault_hold = int(fault_hold)

    def reset(self) -> None:
        """No test, no request."""
        self.state = IDENT_OFF
        self.request = _REQ_NONE
        self.x0_offset = 0.0
        self.pc_offset = 0.0

    def command(self, start: bool, mode: int) -> bool:
        """A start / stop command; False if it cannot apply now (the law rejects it)."""
        if start:
            if self.state != IDENT_OFF or not _regulated(mode):
                return False
            self.request = _REQ_START
            return True
        if self.state == IDENT_OFF and self.request != _REQ_START:
            return False
        self.request = _REQ_STOP
        return True

    @property
    def busy(self) -> bool:
        """A test runs or a request waits: the law calls :meth:`tick` this tick."""
        return self.state != IDENT_OFF or self.request != _REQ_NONE

    def tick(self, mode: int, faults: int, speed: float, x0: float, gate_cmd_prev: float) -> int:
        """Once per tick after the mode machine: start / stop / abort, then the PRBS of this tick.

        Leaves x0_offset / pc_offset (closed loop) for the set points of this tick; returns
        the event bits.  speed, x0 and the previous gate command in pu."""
        ev = 0
        req = self.request
        self.request = _REQ_NONE
        if req == _REQ_START and self.state == IDENT_OFF:
            if _regulated(mode) and faults == 0:
                prbs_copy(self.prbs, self._staged)
                self.loop = self._next_loop
                self.periods = self._next_periods
                self.speed_band = self._next_band
                self.mode = mode
                self.hold = gate_cmd_prev
                self.state = IDENT_OPEN_LOOP if self.loop == LOOP_GATE else IDENT_CLOSED_LOOP
                self._fault_ticks = 0
                ev |= EV_IDENT_STARTED
            else:
                ev |= EV_IDENT_ABORTED        # the mode changed or a fault rose since the command
        if self.state == IDENT_OFF:
            self.x0_offset = 0.0
            self.pc_offset = 0.0
            return ev
        p = self.prbs
        band = self.speed_band
        dev = speed - x0
        if faults != 0:
            self._fault_ticks += 1
        else:
            self._fault_ticks = 0
        if (faults & self.fault_mask) != 0 or self._fault_ticks > self.fault_hold or mode != self.mode or \
                (self.state == IDENT_OPEN_LOOP and (dev > band or dev < -band)):
            ev |= EV_IDENT_ABORTED
            self.reset()
            return ev
        if req == _REQ_STOP or (self.periods > 0 and p.tick == 0
                                and p.bits >= self.periods * p.period_bits):
            ev |= EV_IDENT_DONE
            self.reset()
            return ev
        w = prbs_step(p)
        if self.state == IDENT_CLOSED_LOOP:
            if mode == MODE_GRID_POWER:
                self.pc_offset = w
            else:
                self.x0_offset = w
        return ev

    def gate(self, gate_cmd_prev: float, step_max: float) -> float:
        """Open loop: this tick's gate command, the held opening plus the PRBS, moving at most
        step_max (pu per tick) from the previous command."""
        d = self.hold + self.prbs.value - gate_cmd_prev
        if d > step_max:
            d = step_max
        elif d < -step_max:
            d = -step_max
        return gate_cmd_prev + d
