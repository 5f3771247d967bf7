"""Supervision: the firmware's faults, trips and resets, and its event word (``fw_events``).

Per tick it turns the drivers' and the kernel's counters into fault bits (each counter named
with the value it had at the last check), judges the plant's silence, latches the emergency
shutdown (PLANT_LOST, WATCHDOG, BUS_CONFLICT), runs the emergency-stop reset and raises the
plant-lost / back and watchdog events; the watchdog ISR forces the safe state on the bus even
while the control task is stuck. Fault bits: governor_fw/hal/faults.py; the cases and their
tests: docs/FAULTS.md.

It sits beside app.py, not in hal/ or kernel/: it reads both (CAN controller, input image,
DO, PIT, PIC, watchdog) and the parameter store, which no driver may know.
"""
from __future__ import annotations

import math

from governor_fw.hal import faults as F
from governor_fw.hal.can_controller import CanController
from governor_fw.hal.dio import DigitalInputs
from governor_fw.hal.inputs import PDO_ALL, InputImage
from governor_fw.hal.output_stage import OutputStage
from governor_fw.kernel import IRQ_CAN_RX, IRQ_WATCHDOG, Clock, InterruptController, IntervalTimer
from governor_fw.params.store import FAULT_REPORTED

# Firmware events (``fw_events`` trace column), per tick.
EV_INPUT_INCOMPLETE = 1 << 0   # the input set of this tick was incomplete at window close
EV_ESD_TRIP = 1 << 1           # the firmware latched the emergency shutdown this tick
EV_ESD_RESET = 1 << 2          # latched faults cleared by an emergency-stop reset
EV_WATCHDOG = 1 << 3           # the watchdog tripped (this or the previous cycle)
EV_PLANT_LOST = 1 << 4
EV_PLANT_BACK = 1 << 5         # frames from the I/O node again after a silence with PLANT_LOST latched
EV_COMMAND = 1 << 6            # a mailbox command was passed to the law (set by the control task)

# EEPROM faults reported as PARAMS_FAULT: the parameter store's own rule (a missing image is a
# normal first boot and is not reported; corrupt / invalid / unwritable are)
PARAMS_FAULT_BITS = FAULT_REPORTED


def input_miss_ticks(miss_time: float, period: float) -> int:
    """IN_MISS_S (s) -> consecutive incomplete input sets before INPUT_MISSING: the fewest
    ticks covering ``miss_time`` (at least one; 1e-9 absorbs 0.06 / 0.02 = 2.9999999999999996)."""
    return max(1, math.ceil(miss_time / period - 1e-9))


class Supervision:
    """Fault supervision of one firmware image. ``latched`` holds the faults.LATCHED bits,
    ``events`` the supervision events of the current tick."""

    __slots__ = ("pic", "clock", "can", "inputs", "pit", "outputs", "din", "store", "snapshot",
                 "input_miss_ticks", "latched", "events", "miss_run",
                 "seen_unknown_id", "seen_rx_errors", "seen_tx_errors", "seen_overruns",
                 "seen_stopped", "seen_conflicts", "reset_prev", "fault_reset_seen",
                 "watchdog_event", "plant_lost_prev", "plant_silent", "watchdog")

    def __init__(self, pic: InterruptController, clock: Clock, can: CanController, inputs: InputImage,
                 pit: IntervalTimer, watchdog, outputs: OutputStage, din: DigitalInputs, store,
                 snapshot, input_miss_time: float) -> None:
        """``snapshot``: the FirmwareSnapshot the watchdog ISR takes the mode and faults from;
        ``input_miss_time``: IN_MISS_S, simulated s."""
        self.pic = pic
        self.clock = clock
        self.can = can
        self.inputs = inputs
        self.pit = pit
        self.watchdog = watchdog
        self.outputs = outputs
        self.din = din
        self.store = store
        self.snapshot = snapshot
        # IN_MISS_S as a count of control ticks, rounded up so that a time that is not a whole number
        # of periods is never shortened (the law's SIG_LOSS_S hold count is rounded to the nearest
        # tick instead, governor.py): the sets of the ticks this firmware ran, so ticks missed by a
        # late realtime wake-up (OVERRUN) do not make one late set a lost input
        self.input_miss_ticks = input_miss_ticks(input_miss_time, clock.period)
        self.latched = 0
        self.events = 0
        self.miss_run = 0                # consecutive incomplete input sets
        # each counter as it was at the last check: an increment is this tick's fault
        self.seen_unknown_id = 0         # CanController.rx_unknown
        self.seen_rx_errors = 0          # receive errors + error frames + receive ISR faults
        self.seen_tx_errors = 0          # transmit errors + transmit queue overflows
        self.seen_overruns = 0           # PIT overruns + missed ticks
        self.seen_stopped = 0            # InputImage.n_stopped ("stopped" heartbeats)
        self.seen_conflicts = 0          # CanController.rx_conflict
        self.reset_prev = False          # DI EstopReset of the last tick (rising edge)
        self.fault_reset_seen = False    # set in the task, acknowledged to the store in background
        self.watchdog_event = False      # set by the watchdog ISR, reported by the next tick
        self.plant_lost_prev = False
        self.plant_silent = False
        pic.register(IRQ_WATCHDOG, self._watchdog_isr, priority=0)

    # -- control task, in this order --------------------------------------------------------
    def input_set(self, present: int, fault: int) -> int:
        """First call of a tick: an incomplete set is EV_INPUT_INCOMPLETE at once and
        INPUT_MISSING only after IN_MISS_S of incomplete sets in a row; returns ``fault`` so filtered."""
        if present != PDO_ALL:
            self.events = EV_INPUT_INCOMPLETE
            self.miss_run += 1
        else:
            self.events = 0
            self.miss_run = 0
        if self.miss_run < self.input_miss_ticks:
            fault &= ~F.INPUT_MISSING
        return fault

    def supervise(self) -> int:
        """Controller counters, plant and heartbeat timeouts, overruns -> fault bits; trips."""
        c = self.can
        inp = self.inputs
        fault = 0
        if c.rx_unknown != self.seen_unknown_id:
            self.seen_unknown_id = c.rx_unknown
            fault |= F.FRAME_UNKNOWN_ID
        rx_errors = c.rx_errors + c.rx_error_frames + self.pic.stats(IRQ_CAN_RX)[3]
        if rx_errors != self.seen_rx_errors:
            self.seen_rx_errors = rx_errors
            fault |= F.CAN_RX_ERROR
        if c.tx_errors + c.tx_overflow != self.seen_tx_errors:
            self.seen_tx_errors = c.tx_errors + c.tx_overflow
            fault |= F.CAN_TX_ERROR
        st = self.pit.stats
        if st.overruns + st.missed != self.seen_overruns:
            self.seen_overruns = st.overruns + st.missed
            fault |= F.OVERRUN
        if inp.heartbeat_timer.expired():
            fault |= F.HEARTBEAT_LOST
        if c.rx_conflict != self.seen_conflicts:
            # a frame with our own identifier that we did not send: a second SYNC / RPDO
            # producer on the bus; the plant may follow it, so the unit is shut down
            self.seen_conflicts = c.rx_conflict
            fault |= F.BUS_CONFLICT
            if not self.latched & F.BUS_CONFLICT:
                self.trip(F.BUS_CONFLICT)
        stopped = inp.n_stopped != self.seen_stopped     # a "stopped" heartbeat since the last tick
        self.seen_stopped = inp.n_stopped
        if (inp.plant_timer.expired() or inp.peer_stopped or stopped) and not (self.latched & F.PLANT_LOST):
            self.trip(F.PLANT_LOST)
        if self.store is not None and self.store.faults & PARAMS_FAULT_BITS:
            fault |= F.PARAMS_FAULT
        return fault

    def operator_reset(self, reset_command: bool) -> None:
        """Emergency-stop reset: a DI EstopReset rising edge or a reset command (``reset_command``)."""
        estop_reset = self.din.estop_reset
        reset = (estop_reset and not self.reset_prev) or reset_command
        self.reset_prev = estop_reset
        if reset:
            self.fault_reset_seen = True
        if reset and self.latched:
            self.try_reset()
            if not self.latched:
                self.events |= EV_ESD_RESET

    def plant_events(self, present: int) -> None:
        """EV_PLANT_LOST when the latch is set, EV_PLANT_BACK at the first frames after a silence."""
        lost = bool(self.latched & F.PLANT_LOST)
        if lost and not self.plant_lost_prev:
            self.events |= EV_PLANT_LOST
            self.plant_silent = True
        elif lost and self.inputs.plant_timer.expired():
            # silent again while the latch holds (a frame still in flight when the link went
            # down took it "back" once): the next frames are the plant coming back
            self.plant_silent = True
        if self.plant_silent and present:
            self.events |= EV_PLANT_BACK          # frames again (the latch stays until a reset)
            self.plant_silent = False
        self.plant_lost_prev = lost
        if self.watchdog_event:
            self.events |= EV_WATCHDOG
            self.watchdog_event = False

    # -- trips and resets ---------------------------------------------------------------------
    def trip(self, cause: int) -> None:
        """Latch the emergency shutdown for ``cause`` (a faults.LATCHED bit)."""
        with self.pic.critical_section():
            self.latched |= cause | F.ESD_LATCHED
            self.outputs.dout.trip()

    def try_reset(self) -> None:
        """Emergency-stop reset: clear each latched cause that is gone."""
        inp = self.inputs
        with self.pic.critical_section():
            if self.latched & F.PLANT_LOST and not inp.plant_timer.expired() and not inp.peer_stopped:
                self.latched &= ~F.PLANT_LOST
            if self.latched & F.WATCHDOG:
                self.watchdog.reset()
                self.latched &= ~F.WATCHDOG
            if self.latched & F.BUS_CONFLICT and self.can.rx_conflict == self.seen_conflicts:
                self.latched &= ~F.BUS_CONFLICT      # no conflicting frame since this tick's check
            if not self.latched & (F.PLANT_LOST | F.WATCHDOG | F.BUS_CONFLICT):
                self.latched &= ~F.ESD_LATCHED
                self.outputs.dout.reset_latch()

    def _watchdog_isr(self, trips) -> None:
        """IRQ_WATCHDOG (watchdog timer thread, or the control task's own kick):
        force the safe state on the bus now, even if the control task is stuck."""
        self.latched |= F.WATCHDOG | F.ESD_LATCHED
        self.watchdog_event = True
        s = self.snapshot
        self.outputs.force_safe_state(self.clock.tick, s.outputs.mode, s.faults | self.latched)

    # -- background ------------------------------------------------------------------------------
    def acknowledge_store_faults(self) -> None:
        """A fault reset (LCU EstopReset edge, MAVLink or mailbox command) also acknowledges a
        latched EEPROM fault, with or without a ground link."""
        if self.store is not None and self.fault_reset_seen:
            self.fault_reset_seen = False
            self.store.reset_faults()
