"""The firmware image: boot, super-loop, control task (``governor-fw run``).

    governor-fw run --bus SPEC [--params FILE.parm] [--eeprom FILE]
                    [--mode lockstep|realtime] [--speedup N] [--period 0.02]
                    [--ticks N | --duration S] [--trace firmware_trace.csv]
                    [--log bus.blf] [--mavlink URL|none]

Boot: load the parameter table (EEPROM + defaults file), build the control
law and the drivers, start the CAN receive ISR, send the boot-up heartbeat,
start the PIT and the watchdog. Super-loop, once per tick k:

1. PIT fires (lockstep: as soon as cycle k-1 is complete, optionally paced by
   ``--speedup``; realtime: at the absolute deadline k*T).
2. Open the input window of tick k, send SYNC(k) (this node is the SYNC
   producer).
3. Wait for the inputs of tick k. Realtime: the CAN receive ISR runs in a
   python-can Notifier thread and wakes the loop. Lockstep (default; the
   Notifier with ``--rx-thread``): the super-loop, which has nothing else
   to do while it waits, runs the same receive ISR itself (CanController.poll:
   a blocking recv, then everything queued), like an MCU polling its CAN
   controller's receive flag in a WFI loop; frames that arrive while the
   control task runs wait in the controller (the socket), as in a hardware
   receive FIFO, so nothing differs but the thread hand-off. With
   ``--rx-spin N`` it first polls the controller N times without blocking,
   then blocks: the plant's answer is usually due within a few hundred us
   and a wake-up from the socket costs about as much, so a loop with two
   free cores to itself runs ~1.5-1.8x faster (SPIN_SUGGESTED = 100). Off by
   default: with more lockstep loops than cores/2 (``hil-bench suite --jobs
   2`` on two cores) spinning processes starve each other's peers and each
   loop ran ~35 % slower than without it.
   Realtime: until the I/O node's four TPDOs of tick k are in or the input
   window closes, IN_WINDOW_MS after SYNC (at most T/2).
   Lockstep: no wall-clock window. The loop waits for the complete set of
   tick k, however long the plant takes (a paused or loaded plant changes
   nothing), and stops waiting early only when the ISR knows the set cannot
   complete (governor_fw/hal/inputs.py, "End of the I/O node's burst"): the
   node's last TPDO came, or its heartbeat came after part of the burst, or
   it kept sending heartbeats (alive) without answering. A frame really
   lost on the bus (udp_multicast is best effort) is therefore still a
   missing frame of that tick (EV_INPUT_INCOMPLETE, INPUT_MISSING after
   IN_MISS_MAX), and a run without loss is bit-for-bit repeatable. The only
   wall-clock fault in lockstep is a genuinely long silence: no frame at all
   from the I/O node for ``--plant-timeout`` (default 5 s) -> PLANT_LOST;
   its heartbeat saying "stopped" is PLANT_LOST at once. While the plant is
   lost, each tick waits at most one period T of wall time for it.
4. Control task (supervised by the watchdog): latch the double buffer,
   convert counts to per-unit with range checks, supervise (faults below),
   run the GovernorLaw, write D/A and DO, send RPDO1/RPDO2 tagged k.
5. Background work outside the control task: heartbeat, trace row, the
   parameter store's debounced EEPROM save, and the telemetry hook
   ``link.service(now, snapshot)``.

Faults and safe actions (bit masks in governor_fw/hal/faults.py):

* frames: missing (INPUT_MISSING after IN_MISS_MAX consecutive incomplete
  sets; the signals of every missing frame are passed invalid at once, so
  the law holds their last good values and, beyond its signal-loss time,
  applies its own policy: hold stroke, redundant speed, trip), late,
  duplicated, stale, wrong length, unknown id: discarded and flagged.
* A/D: open circuit (<= 3.6 mA) and over-range (>= 21 mA) make the channel
  invalid (last good value held, law told); NAMUR warning bands are clamped
  and flagged.
* frequency capture: no signal (count 0) while the unit was turning, or an
  implausible count -> speed invalid (the law switches to the grid frequency
  with the breaker closed, or trips); count 0 from standstill is speed 0.
* plant silent (no frame and no heartbeat for PEER_HB_MS in realtime,
  ``--plant-timeout`` in lockstep) or its heartbeat state "stopped":
  PLANT_LOST, emergency shutdown latched (ESD DO energised, gate D/A to the
  closed end, law in emergency stop). The heartbeat consumer
  (HEARTBEAT_LOST) uses the same time.
* bus conflict: a frame with one of the firmware's own transmit identifiers
  (SYNC, RPDO1/2, its heartbeat) that it did not send (hal/can_controller.py:
  on a bus that echoes, not one of the echoes it expects): BUS_CONFLICT,
  latched, the same emergency shutdown (another producer may be driving the
  plant); clears at an e-stop reset once no such frame came since the tick.
* watchdog (control task or super-loop background hung or overran, wall
  time ``--watchdog``, frozen while the process is stopped; the lockstep
  wait for the plant is not supervised): WATCHDOG, same emergency
  shutdown, done from the watchdog interrupt even while the task is stuck.
Latched faults clear on an emergency-stop reset (DI EstopReset or MAVLink
CMD_ESTOP_RESET / CMD_FAULT_RESET) once their cause is gone.

MAVLink hook: ``Firmware.link`` is any object with ``service(now, snapshot)``
(called once per tick after the outputs are sent, never inside the control
task) and ``close()``. It may post command codes (governor.CMD_*) to
``Firmware.mailbox`` (bounded, 8 entries); the control task fetches one per
tick into ``GovernorInputs.command``. ``snapshot`` is ``Firmware.snapshot``
(a FirmwareSnapshot: k, t, inputs, outputs, faults, law faults, events).
"""
from __future__ import annotations

import argparse
import math
import signal
import sys

from governor_fw.control.codes import CMD_FREQ_SETPOINT, CMD_POWER_SETPOINT  # ground-station set points (mailbox)
from governor_fw.control.governor import (CMD_ESTOP_RESET, CMD_FAULT_RESET, GovernorConfig,
                                          GovernorInputs, GovernorLaw, GovernorOutputs)
from governor_fw.hal import codec
from governor_fw.hal import faults as F
from governor_fw.hal.busspec import BusOpenError, BusSpecError, default_bus_spec, open_bus
from governor_fw.hal.can_controller import CanController, TxMailbox
from governor_fw.hal.conditioning import SignalConditioning
from governor_fw.hal.input_wait import InputWait, ReceiveMode
from governor_fw.hal.inputs import InputImage
from governor_fw.hal.output_stage import OutputStage
from governor_fw.kernel import (LOCKSTEP, MODE_NAMES, REALTIME, Clock, InterruptController, IntervalTimer, Mailbox,
                                SoftTimer, Watchdog)
from governor_fw.params import mapping
from governor_fw.params.store import SEV_ERROR
from governor_fw.settings import LOCKSTEP_PLANT_TIMEOUT, FirmwareSettings, build_settings
from governor_fw.snapshot import FirmwareSnapshot
from governor_fw.supervision import EV_COMMAND, EV_PLANT_BACK, Supervision  # noqa: F401 (EV_PLANT_BACK: old import path)
from governor_fw.telemetry.interface import NullLink
from governor_fw.trace import TraceWriter


BOOT_WAIT = 60.0               # s of wall time: default --boot-wait (a slow VM needs ~20 s to start a node)
SPIN_SUGGESTED = 100           # --rx-spin for a lockstep loop with two free cores (module doc)


class Firmware:
    """The firmware image. ``boot()``, then ``run()`` or ``cycle()`` per tick, ``shutdown()``."""

    def __init__(self, settings: FirmwareSettings, bus, law: GovernorLaw, *, trace: str | None = None,
                 log_path: str | None = None, link=None, store=None,
                 receive: ReceiveMode = ReceiveMode.THREADED_ISR, poll=None, wall=None) -> None:
        """``receive``: who runs the CAN receive ISR (hal/input_wait.py); ``poll(timeout)``: the
        receive poll of the polled modes (default: the CAN controller's)."""
        self.settings = settings.check()
        self.law = law
        self.store = store
        if store is not None:   # the law's own rules refuse a parameter change from now on
            store.validator = mapping.validator(law.config.period)
        self._params_generation = store.generation if store is not None else 0
        self.link = link if link is not None else NullLink()
        self.receive = ReceiveMode(receive)
        if poll is not None and self.receive == ReceiveMode.THREADED_ISR:
            raise ValueError("poll: only the polled receive modes take a poll function")
        self.clock = Clock(settings.period) if wall is None else Clock(settings.period, wall=wall)
        self.pic = InterruptController()
        self.pit = IntervalTimer(self.clock, settings.mode, settings.speedup)
        self.watchdog = Watchdog(self.clock, self.pic, settings.watchdog_timeout)
        self.mailbox = Mailbox(8)
        self.inputs = InputImage(self.pic, self.clock, settings.plant_timeout, settings.heartbeat_timeout)
        self.can = CanController(bus, self.pic, self.clock, codec.FW_TX_IDS, settings.tx_depth, log_path)
        self.outputs = OutputStage(self.can, settings.ao_spans)
        self.can.set_handlers(self.inputs.handlers(), self.inputs.bad_length)
        self.can.on_own = self.inputs.own_frame
        self.can.poll_spin = settings.rx_spin
        if self.receive != ReceiveMode.THREADED_ISR and poll is None:
            poll = self.can.poll
        self.input_wait = InputWait(self.pic, self.clock, self.pit, poll)
        self.tx_sync = TxMailbox(codec.ID_SYNC, codec.DLC_SYNC)
        self.tx_hb = TxMailbox(codec.ID_HB_FW, codec.DLC_HB)
        self.gin = GovernorInputs()
        self.conditioning = SignalConditioning(self.gin, settings.ai_spans, settings.fcap_clock_hz,
                                               settings.rated_hz, settings.blade_used)
        self.gout = GovernorOutputs()
        self.snapshot = FirmwareSnapshot(self.gin, self.gout)
        self.snapshot.timing = self.pit.stats
        self.supervision = Supervision(self.pic, self.clock, self.can, self.inputs, self.pit, self.watchdog,
                                       self.outputs, self.conditioning.din, store, self.snapshot,
                                       settings.input_miss_max)
        self.trace = TraceWriter(trace, law.selftuner if law.config.selftune_enabled else None) \
            if trace else None
        self.nmt_state = codec.NMT_PRE_OPERATIONAL
        self.ticks_run = 0
        self._hb_every = max(1, int(round(settings.heartbeat_period / settings.period)))
        self._command_event = 0         # EV_COMMAND when the mailbox gave a code this tick
        self._closed = False
        self.peer_heard_at_boot = None  # boot wait: True heard, False given up, None not waited

    # -- boot / shutdown ----------------------------------------------------------
    def boot(self) -> None:
        self.can.start(threaded=self.receive == ReceiveMode.THREADED_ISR)
        self._send_heartbeat(codec.NMT_BOOT_UP)
        self.nmt_state = codec.NMT_PRE_OPERATIONAL
        if self.settings.boot_wait > 0.0:
            self.peer_heard_at_boot = self._wait_for_peer(self.settings.boot_wait)
        self.nmt_state = codec.NMT_OPERATIONAL
        self.watchdog.start(thread=self.receive != ReceiveMode.SINGLE_THREAD)
        self.pit.start(0)

    def _wait_for_peer(self, limit: float) -> bool:
        """Boot: wait up to ``limit`` wall s for the I/O node's heartbeat, sending our
        pre-operational heartbeat every heartbeat period meanwhile (the node answers our
        boot-up at once; a kernel CAN bus drops frames sent before the peer's socket is
        bound, so SYNC(0) must not go out before). False: not heard, start anyway (the
        plant timer then judges the silence)."""
        inp = self.inputs
        timer = SoftTimer(self.clock, limit)
        timer.restart()
        step = min(self.settings.heartbeat_period, limit)
        while not inp.peer_alive():
            if self.pit.stopped or timer.expired():
                return False
            if not self.input_wait.wait_for(inp.peer_alive, step):
                self._send_heartbeat(codec.NMT_PRE_OPERATIONAL)
        return True

    def shutdown(self) -> None:
        """Stop the watchdog, send the 'stopped' heartbeat, flush trace and bus log."""
        if self._closed:
            return
        self._closed = True
        self.watchdog.stop()
        try:
            self._send_heartbeat(codec.NMT_STOPPED)
        finally:
            try:
                self.link.close()
            finally:
                if self.trace is not None:
                    self.trace.close()
                if self.store is not None:
                    self.store.flush()
                self.can.shutdown()

    def stop(self) -> None:
        """Request the super-loop to end (signal handlers): wakes any wait."""
        self.pit.stop()
        self.pic.wake()

    # -- super-loop --------------------------------------------------------------------
    def run(self) -> int:
        limit = self.settings.ticks
        while limit is None or self.ticks_run < limit:
            k = self.pit.wait_tick()
            if k < 0 or (limit is not None and k >= limit):
                break
            self.cycle(k)
            if self.pit.stopped:
                break
        return 0

    def cycle(self, k: int) -> None:
        """One whole cycle of tick k: SYNC, input window, control task, background."""
        self._start_tick(k)
        self._wait_for_inputs()
        if self.pit.stopped and not self.inputs.complete:
            return      # SIGTERM during the window: end without a control task on partial inputs
        wd = self.watchdog
        wd.begin()
        self.control_task(k)
        wd.kick()
        wd.begin()
        self.background(k)
        wd.kick()
        self.pit.cycle_done()
        self.ticks_run += 1

    def _start_tick(self, k: int) -> None:
        """Open the input window of tick k and send SYNC(k) (this node is the SYNC producer)."""
        if self.settings.mode == LOCKSTEP:
            # what came before SYNC(k) is handled before its window opens: a heartbeat the node
            # sent before it got SYNC(k) must not count as one that followed it (no-answer rule;
            # a kernel bus has no echo of our SYNC to order them by)
            self.input_wait.drain()
        self.inputs.open_window(k)
        codec.pack_sync(self.tx_sync.data, k)
        self.can.transmit(self.tx_sync)
        if self.trace is not None:
            self.trace.write_pending()   # the row of k-1, while the plant works on SYNC(k)

    def _wait_for_inputs(self) -> None:
        inp = self.inputs
        wait = self.input_wait
        st = self.settings
        if st.mode == LOCKSTEP:
            # the complete set of tick k, or the ISR's proof that it will not complete;
            # only a long silence of the plant (plant timer) ends the wait otherwise
            if inp.plant_timer.expired() or inp.peer_stopped:
                # the plant is lost or said "stopped": keep running at one period of wall time
                # per tick, so that a plant that comes back is heard within its tick (and
                # taken up again: inputs.py, peer_stopped)
                wait.wait_window(inp.burst_over, st.period)
            else:
                wait.wait_event(inp.burst_over, inp.plant_timer)
        else:
            wait.wait_window(inp.is_complete, min(st.input_window, 0.5 * st.period))

    # -- control task ---------------------------------------------------------------------
    def control_task(self, k: int) -> None:
        """Inputs of tick k -> law -> outputs of tick k (supervised by the watchdog)."""
        front, fault = self.inputs.latch()
        present = front.present
        sup = self.supervision
        cond = self.conditioning
        fault = sup.input_set(present, fault)
        fault |= cond.measurements(front, present)
        cmd = self._fetch_command(front, present)
        fault |= cond.setpoints(front, present)
        fault |= sup.supervise()
        sup.operator_reset(cmd in (CMD_ESTOP_RESET, CMD_FAULT_RESET))
        sup.plant_events(present)
        fault |= sup.latched
        out = self._step_law(cmd, fault)
        fault = self._write_outputs(k, out, fault)
        self._publish(k, out, fault)

    def _fetch_command(self, front, present: int) -> int:
        """One mailbox code per tick: set points go to the conditioning, the rest to the law."""
        cmd = self.mailbox.fetch()
        self._command_event = EV_COMMAND if cmd else 0
        if cmd == CMD_POWER_SETPOINT:
            self.conditioning.override_power_setpoint(self.mailbox.value, front, present)
            return 0
        if cmd == CMD_FREQ_SETPOINT:
            self.conditioning.override_freq_setpoint(self.mailbox.value, front, present)
            return 0
        return cmd

    def _step_law(self, cmd: int, fault: int) -> GovernorOutputs:
        gi = self.gin
        self.conditioning.publish()
        gi.estop_request = gi.estop_request or bool(self.supervision.latched & F.ESD_LATCHED)
        gi.command = cmd
        gi.io_faults = fault & F.LAW_MASK
        out = self.law.step(gi)
        self.gout = out
        self.snapshot.outputs = out
        return out

    def _write_outputs(self, k: int, out: GovernorOutputs, fault: int) -> int:
        """D/A, DO and RPDO1/RPDO2 of tick k; returns the fault word as sent (+ CAN_TX_ERROR)."""
        o = self.outputs
        with self.pic.critical_section():      # the watchdog ISR cannot tear them
            o.write(out, out.governor_fault or bool(fault & F.LAW_MASK))
            fault |= self.supervision.latched
            o.pack(k, out.mode, fault)
        if not o.send():
            fault |= F.CAN_TX_ERROR
        return fault

    def _publish(self, k: int, out: GovernorOutputs, fault: int) -> None:
        s = self.snapshot
        s.faults = fault
        s.k = k
        s.t = self.clock.now()
        s.law_faults = out.faults
        s.events = out.events
        s.fw_events = self.supervision.events | self._command_event
        s.gate_cmd_count = self.outputs.gate_count
        s.blade_cmd_count = self.outputs.blade_count
        s.do_bits = self.outputs.do_bits
        s.di_bits = self.conditioning.din.bits
        s.rx_present = self.inputs.front.present

    @property
    def faults(self) -> int:
        """The fault word of the last tick (FaultMask of RPDO2, faults.py)."""
        return self.snapshot.faults

    # -- background (super-loop, outside the control task) ------------------------------
    def background(self, k: int) -> None:
        if k % self._hb_every == 0:
            self._send_heartbeat(self.nmt_state)
        if self.can.tx_pending:
            self.can.flush()
        now = self.clock.now()
        if self.trace is not None:
            self.trace.row(self.snapshot)
        if self.store is not None:
            self.supervision.acknowledge_store_faults()
            self.store.service(now)
        self.link.service(now, self.snapshot)
        if self.store is not None and self.store.generation != self._params_generation:
            # a parameter changed (the link's PARAM_SET, a wipe): live ones reach the law at the next tick
            self._params_generation = self.store.generation
            try:
                mapping.apply_live(self.law, self.store)
            except ValueError as exc:   # guarded by the validator; never leaves a half state
                self.store.say(SEV_ERROR, f"params not applied: {exc}"[:50])

    def _send_heartbeat(self, state: int) -> None:
        codec.pack_heartbeat(self.tx_hb.data, state)
        self.can.transmit(self.tx_hb)


# -- command line -----------------------------------------------------------------------------
def _positive(text: str) -> float:
    v = float(text)
    if not (math.isfinite(v) and v > 0.0):
        raise argparse.ArgumentTypeError(f"must be a finite number > 0, got {text!r}")
    return v


def _nonneg(text: str) -> float:
    v = float(text)
    if not (math.isfinite(v) and v >= 0.0):
        raise argparse.ArgumentTypeError(f"must be a finite number >= 0, got {text!r}")
    return v


def build_parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="governor-fw run", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--bus", default=None,
                    help="socketcan:IFACE | udp_multicast[:GROUP[:PORT]] | virtual[:CHANNEL] "
                         "(default: socketcan:vcan0 where it exists, else udp_multicast, "
                         "which needs a private network namespace)")
    ap.add_argument("--params", "--defaults", dest="params", metavar="FILE.parm",
                    help="parameter defaults file (applies to values never saved in the EEPROM)")
    ap.add_argument("--eeprom", metavar="FILE", help="EEPROM image file (emulated non-volatile storage)")
    ap.add_argument("--mode", choices=sorted(MODE_NAMES), default="lockstep")
    ap.add_argument("--speedup", type=_nonneg, default=0.0,
                    help="lockstep pacing relative to real time (0 = as fast as the plant answers; "
                         "ignored in realtime, where T is wall time)")
    ap.add_argument("--period", type=_positive, default=0.02, help="control period T, s")
    g = ap.add_mutually_exclusive_group()
    g.add_argument("--ticks", type=int, help="number of ticks to run")
    g.add_argument("--duration", type=_nonneg, help="simulated duration, s")
    ap.add_argument("--trace", metavar="CSV", help="firmware trace (one row per tick)")
    ap.add_argument("--log", metavar="FILE", help="bus log (python-can writer by suffix: .blf, .asc, .log, .csv)")
    ap.add_argument("--mavlink", default="udpout:127.0.0.1:14550", metavar="URL|none",
                    help="MAVLink endpoint (default udpout:127.0.0.1:14550, the ground-station port; none = no link)")
    ap.add_argument("--tlog", metavar="FILE", help="MAVLink telemetry log (.tlog, firmware time stamps)")
    ap.add_argument("--time-epoch", type=_nonneg, default=None, metavar="UNIX_S",
                    help="time origin of the bus log and the tlog, s since the Unix epoch (default: wall time "
                         "at boot); in lockstep both are stamped epoch + simulated time, in realtime the bus "
                         "log keeps wall time")
    ap.add_argument("--mavlink-key", metavar="FILE", help="MAVLink 2 signing key (32 raw bytes or 64 hex digits)")
    ap.add_argument("--plant-timeout", type=_positive, default=None,
                    help=f"lockstep: wall s without any frame from the I/O node before PLANT_LOST "
                         f"(default {LOCKSTEP_PLANT_TIMEOUT:g}; realtime uses the parameter PEER_HB_MS)")
    ap.add_argument("--boot-wait", type=_nonneg, default=BOOT_WAIT, metavar="S",
                    help=f"wall s to wait at boot for the I/O node's heartbeat before SYNC(0), sending "
                         f"pre-operational heartbeats meanwhile (default {BOOT_WAIT:g}; 0 = start at once). "
                         f"A kernel CAN bus drops frames sent before the peer's socket is bound")
    ap.add_argument("--rx-thread", action="store_true",
                    help="lockstep: receive in a Notifier thread (the receive ISR of realtime) instead of "
                         "polling the controller from the super-loop while it waits (default, faster)")
    ap.add_argument("--rx-spin", type=int, default=None, metavar="N",
                    help=f"lockstep polled receive: poll the controller N times without blocking before "
                         f"sleeping in it (default 0; {SPIN_SUGGESTED} for a loop with two free cores to itself, "
                         f"slower when loops outnumber cores/2). Only wall time and CPU use change, never the "
                         f"frames or the trace")
    ap.add_argument("--watchdog", type=_positive, default=None,
                    help="control task / super-loop watchdog timeout, wall s (default 0.5)")
    return ap


def _load_store(args):
    """Parameter store (EEPROM + defaults file); ValueError names the file."""
    from governor_fw.params import ParamStore
    return ParamStore.boot(args.eeprom, args.params)


def build_config(store, period: float) -> GovernorConfig:
    """GovernorConfig from the parameter table, by the parameter store's boot rule
    (governor_fw.params.boot_config): EEPROM values the law refuses at this period boot on
    their defaults with FAULT_EEPROM_INVALID (reported as PARAMS_FAULT, messages on stderr);
    refused defaults are a ValueError naming the defaults file."""
    if store is None:
        return GovernorConfig(period=period).validate()
    from governor_fw.params import boot_config
    config, _faults, messages = boot_config(store, period)
    for m in messages:
        print(f"governor-fw run: {m}", file=sys.stderr)
    return config


def open_link(args, store, firmware: Firmware):
    """The MAVLink endpoint for ``--mavlink URL`` (None for 'none')."""
    if args.mavlink == "none":
        return None
    from governor_fw.telemetry import link as tlink
    # the receive work of one pass is bounded in wall time by a kernel timer (and in packets)
    budget = SoftTimer(firmware.clock, tlink.RX_BUDGET_S)
    return tlink.open_link(args.mavlink, store=store, mailbox=firmware.mailbox, law=firmware.law,
                           tlog_path=args.tlog, key_path=args.mavlink_key, tlog_epoch=args.time_epoch,
                           budget=budget)


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        store = _load_store(args)
        settings = build_settings(args, store)
        config = build_config(store, args.period)
        settings.blade_used = config.cam is not None
        law = GovernorLaw(config)
    except (ValueError, OSError) as exc:
        print(f"governor-fw run: {exc}", file=sys.stderr)
        return 2
    try:
        if args.bus is None:
            args.bus = default_bus_spec()
        bus = open_bus(args.bus, list(codec.FW_RX_FILTERS))
    except (BusSpecError, BusOpenError) as exc:
        print(f"governor-fw run: {exc}", file=sys.stderr)
        return 2
    try:
        polled = settings.mode == LOCKSTEP and not args.rx_thread
        fw = Firmware(settings, bus, law, trace=args.trace, log_path=args.log, store=store,
                      receive=ReceiveMode.POLLED if polled else ReceiveMode.THREADED_ISR)
    except (ValueError, OSError) as exc:
        bus.shutdown()
        print(f"governor-fw run: {exc}", file=sys.stderr)
        return 2
    if args.time_epoch is None:
        args.time_epoch = fw.clock.wall_epoch()
    if settings.mode == LOCKSTEP:
        fw.clock.log_epoch = args.time_epoch
    try:
        fw.link = open_link(args, store, fw) or NullLink()
    except (ValueError, OSError) as exc:
        fw.shutdown()
        print(f"governor-fw run: {exc}", file=sys.stderr)
        return 2

    def _on_signal(signum, frame):
        fw.stop()

    old = {sig: signal.signal(sig, _on_signal) for sig in (signal.SIGTERM, signal.SIGINT)}
    try:
        fw.boot()
        if fw.peer_heard_at_boot is False:
            print(f"governor-fw run: no I/O node heartbeat within --boot-wait {settings.boot_wait:g} s; "
                  "starting anyway", file=sys.stderr)
        rc = fw.run()
    finally:
        fw.shutdown()
        for sig, h in old.items():
            signal.signal(sig, h)
    st = fw.pit.stats.summary()
    c = fw.can
    msg = (f"governor-fw run: {fw.ticks_run} ticks, faults 0x{fw.faults:08x} ({F.describe(fw.faults)}), "
           f"rx {c.rx_frames} tx {c.tx_frames} own-echo dropped {c.rx_own} unknown {c.rx_unknown} "
           f"rx errors {c.rx_errors} bus conflicts {c.rx_conflict}")
    if settings.mode == REALTIME:
        msg += (f", jitter p50 {st.get('jitter_p50', 0) * 1e6:.0f} us p99 {st.get('jitter_p99', 0) * 1e6:.0f} us"
                f" max {st['jitter_max'] * 1e6:.0f} us, missed {st['missed_cycles']}, overruns {st['overruns']}")
    print(msg, file=sys.stderr)
    summary = fw.link.summary()
    if summary:
        print(f"governor-fw run: {summary}", file=sys.stderr)
    return rc


if __name__ == "__main__":
    sys.exit(main())
