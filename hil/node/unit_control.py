"""The unit control unit (LCU) and the unit's switchgear as the node emulates them: command
pulses, set points and control-mode request (sent on TPDO3/4), the automatic synchronizer and
the generator breaker, the field breaker, and the breaker trip on an emergency shutdown
(docs/DESIGN.md "Scenario files": the actions' table).

``start``, ``stop``, ``estop``, ``estop_reset`` pulse their LCU DI bit (StartRequest,
StopRequest, EstopRequest, EstopReset) for ``--pulse`` s. ``breaker_close`` arms the
synchronizer, which closes the breaker once, for ``--sync-dwell`` s without interruption, both
the governor's SyncPermit DO is on (the firmware's own slip and mode check, as received in RPDO2
of the previous tick) and its own slip check |speed - grid_freq| <= ``--sync-window`` pu holds;
either one dropping restarts the dwell. ``breaker_open`` trips it. The firmware's
EmergencyShutdown DO trips the breaker too (unit protection).
"""
from __future__ import annotations

from hil.node.frames import CONTROL_MODE_CODES

SYNC_WINDOW = 0.004      # pu: synchronizer slip window |n - f_grid| (0.2 Hz at 50 Hz)
SYNC_DWELL = 0.1         # s: inside the window this long before the breaker closes
FIELD_BREAKER_ON = 0.90  # pu speed: excitation applied above this during a start
FIELD_BREAKER_OFF = 0.50 # pu speed: de-excited below this

PULSE_ACTIONS = ("start", "stop", "estop", "estop_reset")
SETPOINT_ACTIONS = ("power_setpoint", "freq_setpoint", "control_mode")
ACTIONS = frozenset(PULSE_ACTIONS + SETPOINT_ACTIONS + ("breaker_close", "breaker_open"))


class UnitControl:
    """LCU bits and set points, synchronizer, generator and field breakers of one unit.

    Pulses are held as the tick before which their DI bit is on (``*_until``, ticks)."""

    __slots__ = ("period", "pulse_ticks", "sync_window", "sync_dwell", "counters", "node_events",
                 "breaker", "sync_armed", "sync_in_window", "field_breaker",
                 "start_until", "stop_until", "estop_until", "estop_reset_until",
                 "control_mode", "power_setpoint", "freq_setpoint")

    def __init__(self, breaker: bool, period: float, pulse: float, sync_window: float, sync_dwell: float,
                 counters, node_events: list) -> None:
        """``period`` s, ``pulse`` s (DI pulse length), ``sync_window`` pu, ``sync_dwell`` s;
        ``counters`` and ``node_events`` are the node's (breaker_closed_by_sync, what it did)."""
        self.period = period
        self.pulse_ticks = max(1, int(round(pulse / period)))
        self.sync_window = sync_window
        self.sync_dwell = sync_dwell
        self.counters = counters
        self.node_events = node_events
        self.breaker = breaker
        self.sync_armed = False
        self.sync_in_window = 0
        self.field_breaker = False
        self.start_until = -1
        self.stop_until = -1
        self.estop_until = -1
        self.estop_reset_until = -1
        self.control_mode = CONTROL_MODE_CODES["none"]
        self.power_setpoint = 0.0     # pu (P_c)
        self.freq_setpoint = 1.0      # pu (X_0)

    def apply(self, e, k: int) -> str:
        """Apply scenario event ``e`` (an action in ACTIONS) at tick ``k``; its label for the trace."""
        a = e.action
        if a == "start":
            self.start_until = k + self.pulse_ticks
        elif a == "stop":
            self.stop_until = k + self.pulse_ticks
        elif a == "estop":
            self.estop_until = k + self.pulse_ticks
        elif a == "estop_reset":
            self.estop_reset_until = k + self.pulse_ticks
        elif a == "breaker_close":
            self.sync_armed = not self.breaker
            self.sync_in_window = 0
        elif a == "breaker_open":
            self.breaker = False
            self.sync_armed = False
        elif a == "power_setpoint":
            self.power_setpoint = float(e.value)
        elif a == "freq_setpoint":
            self.freq_setpoint = float(e.value)
        elif a == "control_mode":
            self.control_mode = CONTROL_MODE_CODES[e.value]
        return f"{a}={e.value}" if a in SETPOINT_ACTIONS else a

    def tick(self, speed: float, grid_freq: float, esd: int, sync_permit: int, free_running: bool) -> None:
        """At t = kT, after the events: the ESD breaker trip, the synchronizer, the field breaker.
        ``speed``, ``grid_freq`` pu; ``esd``, ``sync_permit``: the firmware's DO bits as last
        received (not acted on in a free run, the firmware being gone)."""
        if esd and self.breaker and not free_running:
            self.breaker = False
            self.sync_armed = False
            self.node_events.append("breaker_tripped_by_esd")
        if self.sync_armed and not self.breaker:
            # automatic synchronizer: the governor's SyncPermit DO (its own, narrower slip
            # window) AND this synchronizer's slip window, both held for the dwell
            if sync_permit and abs(speed - grid_freq) <= self.sync_window:
                self.sync_in_window += 1
                if self.sync_in_window * self.period >= self.sync_dwell - 1e-9:
                    self.breaker = True
                    self.sync_armed = False
                    self.counters.breaker_closed_by_sync += 1
                    self.node_events.append("breaker_closed_by_synchronizer")
            else:
                self.sync_in_window = 0
        if not self.field_breaker and speed >= FIELD_BREAKER_ON and not esd:
            self.field_breaker = True
        elif self.field_breaker and (speed < FIELD_BREAKER_OFF or esd):
            self.field_breaker = False   # de-excited on stop or emergency shutdown
