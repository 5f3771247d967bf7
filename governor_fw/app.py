"""The firmware image: boot, the super-loop of named tasks, the control task, background
(docs/DESIGN.md "Firmware application": the tick step by step, faults and safe actions).
The command line that boots it is governor_fw/run_cli.py (``governor-fw run``)."""
from __future__ import annotations

from governor_fw.control.codes import CMD_FREQ_SETPOINT, CMD_POWER_SETPOINT  # ground-station set points (mailbox)
from governor_fw.control.governor import CMD_ESTOP_RESET, CMD_FAULT_RESET, GovernorInputs, GovernorLaw, GovernorOutputs
from governor_fw.hal import codec
from governor_fw.hal import faults as F
from governor_fw.hal.can_controller import CanController, TxMailbox, bus_in_process
from governor_fw.hal.conditioning import SignalConditioning
from governor_fw.hal.input_wait import InputWait, ReceiveMode
from governor_fw.hal.inputs import InputImage
from governor_fw.hal.output_stage import OutputStage
from governor_fw.kernel import HOLD_HEARTBEAT_PASSES, HOLD_POLL_S, LOCKSTEP, NO_HOLD, REALTIME, AlarmLog, Clock, \
    InterruptController, IntervalTimer, Mailbox, SoftTimer, TickHold, Watchdog
from governor_fw.kernel import BackgroundWriter, realtime
from governor_fw.params import mapping
from governor_fw.params.store import SEV_ERROR
from governor_fw.settings import FirmwareSettings
from governor_fw.snapshot import FirmwareSnapshot
from governor_fw.supervision import EV_COMMAND, Supervision
from governor_fw.telemetry.interface import NullLink
from governor_fw.trace import TraceWriter


class Firmware:
    """The firmware image. ``boot()``, then ``run()`` or ``cycle()`` per tick, ``shutdown()``."""

    def __init__(self, settings: FirmwareSettings, bus, law: GovernorLaw, *, trace: str | None = None,
                 log_path: str | None = None, link=None, store=None,
                 receive: ReceiveMode = ReceiveMode.THREADED_ISR, poll=None, wall=None) -> None:
        """``receive``: who runs the CAN receive ISR (hal/input_wait.py); ``poll(timeout)``: the
        receive poll of the polled modes (default: the CAN controller's)."""
        self.law = law
        poll = self._platform(settings, bus, law.config.period, log_path, link, store, receive, poll, wall)
        self.watchdog = Watchdog(self.clock, self.pic, settings.watchdog_timeout)
        self.mailbox = Mailbox(8)
        self.inputs = InputImage(self.pic, self.clock, settings.plant_timeout, settings.heartbeat_timeout)
        self.outputs = OutputStage(self.can, settings.ao_spans)
        self.can.set_handlers(self.inputs.handlers(), self.inputs.bad_length)
        self.can.on_own = self.inputs.own_frame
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
                                       settings.input_miss_time)
        self._recorders(settings, trace, log_path, law.selftuner if law.config.selftune_enabled else None)
        self._hb_every = max(1, int(round(settings.heartbeat_period / settings.period)))
        self._command_event = 0         # EV_COMMAND when the mailbox gave a code this tick
        self._opened = -1               # tick whose SYNC already went out (sent ahead, run())

    def _platform(self, settings: FirmwareSettings, bus, period: float, log_path, link, store, receive,
                  poll, wall):
        """What every control application of this image runs on: the settings, the parameter store's
        validator at the law's ``period``, the ground link, the kernel (clock, PIC, PIT, alarm log,
        lockstep hold) and the CAN controller; returns the receive poll of the polled modes."""
        self.settings = settings.check()
        self.store = store
        if store is not None:   # the law's own rules refuse a parameter change from now on
            store.validator = mapping.validator(period)
        self._params_generation = store.generation if store is not None else 0
        self.link = link if link is not None else NullLink()
        self.receive = ReceiveMode(receive)
        if poll is not None and self.receive == ReceiveMode.THREADED_ISR:
            raise ValueError("poll: only the polled receive modes take a poll function")
        self.clock = Clock(settings.period) if wall is None else Clock(settings.period, wall=wall)
        self.pic = InterruptController()
        self.pit = IntervalTimer(self.clock, settings.mode, settings.speedup)
        self.pit.spin_tail = settings.spin_tail
        self.pit.late_limit = settings.late_limit if settings.late_limit is not None else 0.5 * settings.period
        self.alarms = AlarmLog(self.clock)     # word 0: the fault word, 1: the law's faults
        # realtime hardening, step by step (kernel/realtime.py); run_cli fills it before boot
        self.realtime: dict[str, str] = {}
        self.hold = TickHold(settings.lockstep_hold)   # the link moves it (MAV_CMD_DO_PAUSE_CONTINUE)
        self.can = CanController(bus, self.pic, self.clock, codec.FW_TX_IDS, settings.tx_depth, log_path)
        # spinning helps only where the peer runs on another core (a bus between processes)
        self.can.poll_spin = 0 if bus_in_process(bus) else settings.rx_spin
        self.nmt_state = codec.NMT_PRE_OPERATIONAL
        self.ticks_run = 0
        self._closed = False
        self.peer_heard_at_boot = None  # boot wait: True heard, False given up, None not waited
        if self.receive != ReceiveMode.THREADED_ISR and poll is None:
            poll = self.can.poll
        return poll

    def _recorders(self, settings: FirmwareSettings, trace: str | None, log_path: str | None, selftuner) -> None:
        """The firmware trace (with the self-tuner's columns when ``selftuner`` is its state) and, in
        realtime, the background writer of its rows and of the bus log."""
        self.trace = TraceWriter(trace, selftuner) if trace else None
        # realtime: trace rows and bus-log frames written by a background thread, not in a tick
        self.writer = BackgroundWriter() if settings.mode == REALTIME and (trace or log_path) else None
        if self.writer is not None:
            self.can.log_defer = self.writer.put

    # -- boot / shutdown ----------------------------------------------------------
    def boot(self) -> None:
        self.can.start(threaded=self.receive == ReceiveMode.THREADED_ISR)
        self._boot_application()
        if self.settings.mode == REALTIME and self.settings.freeze_gc:
            realtime.freeze_gc(self.realtime)   # before tick 0: the collection is not a tick's
        self.alarms.start()
        self.pit.start(0)

    def _boot_application(self) -> None:
        """Boot-up heartbeat, the wait for the I/O node, operational, the watchdog armed."""
        self._send_heartbeat(codec.NMT_BOOT_UP)
        self.nmt_state = codec.NMT_PRE_OPERATIONAL
        if self.settings.boot_wait > 0.0:
            self.peer_heard_at_boot = self._wait_for_peer(self.settings.boot_wait)
        self.nmt_state = codec.NMT_OPERATIONAL
        self.watchdog.start(thread=self.receive != ReceiveMode.SINGLE_THREAD)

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
        try:
            self._halt_application()
        finally:
            try:
                self.link.close()
            finally:
                if self.writer is not None:
                    self.can.log_defer = None    # frames from now on are logged at once
                    self.writer.close()          # every deferred row and frame, in order
                if self.trace is not None:
                    self.trace.close()
                if self.store is not None:
                    self.store.flush()
                self.can.shutdown()

    def _halt_application(self) -> None:
        self.watchdog.stop()
        self._send_heartbeat(codec.NMT_STOPPED)

    def stop(self) -> None:
        """Request the super-loop to end (signal handlers): wakes any wait."""
        self.pit.stop()
        self.pic.wake()

    # -- super-loop --------------------------------------------------------------------
    def run(self) -> int:
        limit = self.settings.ticks
        ahead = self._sync_ahead()
        while limit is None or self.ticks_run < limit:
            k = self.pit.wait_tick()
            if k < 0 or (limit is not None and k >= limit):
                break
            if self.hold.due(k):
                self.hold_before(k)
                if self.pit.stopped:
                    break
            self.cycle(k, k + 1 if ahead and (limit is None or k + 1 < limit) else -1)
            if self.pit.stopped:
                break
        return 0

    def _sync_ahead(self) -> bool:
        """Lockstep as fast as the plant answers, no hold point: tick k+1 fires as soon as cycle k
        ends and nothing in the background can delay it, so SYNC(k+1) may go out before the
        background work of k (as a CANopen SYNC master sends SYNC before its own background):
        the plant integrates while the background runs (docs/DESIGN.md, the tick step by step)."""
        return self.settings.mode == LOCKSTEP and self.pit.speedup == 0.0 and not self.hold.enabled

    def cycle(self, k: int, next_tick: int = -1) -> None:
        """One whole cycle of tick k: SYNC, input window, control task, background. ``next_tick``
        >= 0: SYNC(next_tick) goes out after the control task, before the background
        (run(): ``_sync_ahead``)."""
        if self._opened != k:
            self._start_tick(k)
        self._wait_for_inputs()
        if self.pit.stopped and not self.inputs.complete:
            return      # SIGTERM during the window: end without a control task on partial inputs
        wd = self.watchdog
        wd.begin()
        self.control_task(k)
        wd.kick()
        if next_tick >= 0 and not self.pit.stopped:
            self._start_tick(next_tick)
            self._opened = next_tick
        wd.begin()
        self.background(k)
        wd.kick()
        self.pit.cycle_done()
        if self.writer is not None:
            self.writer.kick()
        self.ticks_run += 1

    def hold_before(self, k: int) -> None:
        """Lockstep hold before tick k (kernel/hold.py): simulated time stands still and only the
        ground link runs, until the ground station moves the hold on (or the run is stopped);
        what it changed meanwhile reaches the control task of tick k."""
        hold = self.hold
        hold.held_at = k
        hold.holds += 1
        passes = 0
        while hold.at == k and not self.pit.stopped:
            self._service_link(self.clock.now())
            if hold.at == k:
                self.pit.idle(HOLD_POLL_S)
                passes += 1
                if passes % HOLD_HEARTBEAT_PASSES == 0:
                    self.link.request_heartbeat()
        hold.held_at = NO_HOLD

    def _start_tick(self, k: int) -> None:
        """Open the input window of tick k and send SYNC(k) (this node is the SYNC producer)."""
        if self.settings.mode == LOCKSTEP and not self.can.echoes:
            # what came before SYNC(k) is handled before its window opens: a heartbeat the node
            # sent before it got SYNC(k) must not count as one that followed it (no-answer rule;
            # a kernel bus has no echo of our SYNC to order them by). A bus that echoes orders
            # them by the echo of SYNC(k) (inputs.py): no drain, SYNC(k) goes out at once and
            # the echoes of RPDO1/2 of k-1 are read while the plant works (docs/DESIGN.md)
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
        self.alarms.update(k, 0, fault)
        self.alarms.update(k, 1, out.faults)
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
        self._record_and_serve()

    def _record_and_serve(self) -> None:
        """The background after the bus work: the trace row, the parameter store, the ground link."""
        now = self.clock.now()
        if self.trace is not None:
            if self.writer is not None:
                self.writer.put(self.trace.write_values, self.trace.take(self.snapshot))
            else:
                self.trace.row(self.snapshot)
        if self.store is not None:
            self._acknowledge_store_faults()
            self.store.service(now)
        self._service_link(now)

    def _acknowledge_store_faults(self) -> None:
        self.supervision.acknowledge_store_faults()

    def _service_link(self, now: float) -> None:
        """The ground link's pass, then the live parameters it changed (background, lockstep hold)."""
        self.link.service(now, self.snapshot)
        if self.store is not None and self.store.generation != self._params_generation:
            # a parameter changed (the link's PARAM_SET, a wipe): live ones reach the law at the next tick
            self._params_generation = self.store.generation
            try:
                self._apply_live_params()
            except ValueError as exc:   # guarded by the validator; never leaves a half state
                self.store.say(SEV_ERROR, f"params not applied: {exc}"[:50])

    def _apply_live_params(self) -> None:
        mapping.apply_live(self.law, self.store)

    def _send_heartbeat(self, state: int) -> None:
        codec.pack_heartbeat(self.tx_hb.data, state)
        self.can.transmit(self.tx_hb)


# -- command line -----------------------------------------------------------------------------
