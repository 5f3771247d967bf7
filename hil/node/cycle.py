"""The node's cycle, CANopen node 2 as a SYNC consumer: PlantNode takes SYNC and RPDOs, advances
the plant, samples it, sends TPDO1..4 and takes the trace rows (docs/DESIGN.md "CAN bus": the
lockstep ordering and CAN trust).

Per control period T:

1. ``SYNC(k)`` arrives. The node finishes tick k-1 (outputs of k-1 if they came, else it holds
   the last ones and counts the miss; zero-order hold through an optional transport delay of
   ``--transport-delay`` ticks), integrates the plant from (k-1)T to kT, takes the trace row of
   k-1, applies the scenario's plant-side events of tick k, runs the unit control
   (hil/node/unit_control.py), samples the transducers at kT, applies injected faults
   (hil/node/faults.py) and sends TPDO1..4 tagged k mod 65536.
2. ``RPDO1/2`` (tagged k) are stored for the next SYNC; a tag that is not the current tick is
   stale (counted, never used), a second identical copy is a duplicate (counted, first kept), a
   second copy that differs is a conflict (neither is used for the tick, the last command is
   held; ``outputs_conflict``), a frame that does not decode is malformed (counted).

The SYNC counter check (DESIGN "CAN trust") catches up a forward jump of up to ``MAX_SYNC_GAP``
ticks (in realtime plus the ticks the wall time since the last SYNC accounts for).

Lockstep: the node never waits on a timer for the outputs of tick k. They come before SYNC(k+1)
from the firmware's one socket, so one still missing then was lost or not sent: counted
(``rpdo1_missing`` / ``rpdo2_missing``), the last command held, and the ``--silent-timeout``
safe reaction counts such ticks in plant time, so the result does not depend on how fast either
process runs. The safe reaction ``--silent-firmware``: ``hold`` (servo valve centred: the guide
vanes stay where they are) or ``close`` (guide vanes closed). The firmware's EmergencyShutdown
DO closes the guide vanes through the emergency solenoid whatever the D/A command says.

Trace (``--trace``, CSV, one row per tick, plant truth, per-unit): ``TRACE_COLUMNS``. The state
columns are the plant at t = kT; the plant inputs a row shows (load, breaker, grid_freq) are
those applied over the step that ended at kT, so an input changed by an event at tick k appears
in row k + 1, while LCU bits and set points show in the TPDOs (and the di_* / set-point columns)
of tick k itself.
"""
from __future__ import annotations

import collections
import csv
import threading
import time

import can
import numpy as np

from hil.node.boards import IoBoards
from hil.node.faults import FaultInjector
from hil.node.frames import (ANALOG_SIGNALS, CAPTURE_SIGNALS, FW_HEARTBEAT_NAME, IO_HEARTBEAT_NAME, NMT_BOOT,
                             NMT_OPERATIONAL, NMT_PREOP, NMT_STOPPED, RPDO_NAMES, SYNC_NAME, TPDO_NAMES)
from hil.node.realtime import SyncTiming
from hil.node.site import ACTIONS as SITE_ACTIONS, SiteConditions
from hil.node.unit_control import ACTIONS as UNIT_ACTIONS, UnitControl

SAMPLED_SIGNALS = ("gate", "blade", "power", "head", "unit_freq", "grid_freq")

MAX_SYNC_GAP = 8         # ticks: SYNCs lost on a best-effort bus are caught up; a larger jump is refused

TRACE_COLUMNS = (
    "k", "t",                          # tick, plant time (s) of the sample
    "speed", "gate", "blade", "power", "head", "flow", "load", "breaker", "grid_freq",
    "blade_cam", "efficiency",         # pu: on-cam blade stroke f(gate, head) (0 non-Kaplan), efficiency factor
    "gate_cmd_rx", "blade_cmd_rx",     # pu, decoded from RPDO1 of tick k ('' if none came)
    "gate_cmd", "blade_cmd",           # pu, applied over [kT, (k+1)T] (hold / delay / safe / ESD closes)
    "do_emergency_shutdown", "do_speed_relay_95", "do_speed_relay_5",
    "do_governor_fault", "do_ready", "do_sync_permit", "fw_mode", "fw_fault_mask",
    "outputs",                         # ok | missing | safe_hold | safe_close | free_run
    "di_start", "di_stop", "di_estop", "di_estop_reset", "control_mode_request", "power_setpoint", "freq_setpoint",
    "events",                          # scenario events applied at tick k (';'-separated)
    "node_events",                     # what the node itself did at tick k
)


class Counters:
    """The node's named event counters (the exit summary and ``--stats``, in NAMES order)."""

    NAMES = ("sync_received", "sync_duplicate", "sync_missed", "sync_restart", "ticks",
             "rpdo1_missing", "rpdo2_missing", "outputs_stale", "outputs_duplicate",
             "malformed", "unknown_frames", "error_frames", "bus_errors",
             "tpdo_sent", "tpdo_dropped", "tpdo_garbage", "send_errors", "heartbeats_sent",
             "safe_reactions", "free_run_ticks", "events_applied", "breaker_closed_by_sync",
             "firmware_heartbeats", "sync_refused", "outputs_conflict")

    def __init__(self) -> None:
        for n in self.NAMES:
            setattr(self, n, 0)

    def as_dict(self) -> dict:
        return {n: getattr(self, n) for n in self.NAMES}


class PlantNode:
    """The node's state machine. Every entry point runs under `self.lock`.

    ``settings``: a NodeSettings (hil/node/cli.py); ``plant_cfg``: the plant's configuration (not
    read: the boards take its ranges from ``plant.transducers``; kept for the callers);
    ``scenario``, ``log_writer``, ``trace_file``: None for no scenario, bus log, trace."""

    def __init__(self, settings, plant, plant_cfg, db, scenario, bus, log_writer, trace_file) -> None:
        self.settings = settings
        self.plant = plant
        self.db = db
        self.bus = bus
        self.log = log_writer
        self.period = settings.period
        self.lock = threading.RLock()
        self.counters = Counters()
        self.io = IoBoards(plant.transducers, db)

        self.m_sync = db.get_message_by_name(SYNC_NAME)
        self.m_tpdo = [db.get_message_by_name(n) for n in TPDO_NAMES]
        self.m_rpdo = [db.get_message_by_name(n) for n in RPDO_NAMES]
        self.m_fw_hb = db.get_message_by_name(FW_HEARTBEAT_NAME)
        self.m_io_hb = db.get_message_by_name(IO_HEARTBEAT_NAME)
        self.own_ids = frozenset({m.frame_id for m in self.m_tpdo} | {self.m_io_hb.frame_id})
        # Per-tick constants, looked up once (the tick allocates no lookups).
        ps = self.m_tpdo[3].get_signal_by_name("PowerSetpoint")
        fs = self.m_tpdo[3].get_signal_by_name("FreqSetpoint")
        self._ps_range = (ps.minimum, ps.maximum)
        self._fs_range = (fs.minimum, fs.maximum)
        self._plant_inputs = {"gate_cmd": 0.0, "blade_cmd": 0.0, "load": 0.0, "breaker": False, "grid_freq": 1.0}
        self._values: dict[str, float] = {}
        self._sig = [{"Tick": 0}, {"Tick": 0}, {"Tick": 0}, {"Tick": 0}]
        self._tx_msgs: dict[int, can.Message] = {}
        self._reuse_tx = not isinstance(log_writer, can.SqliteWriter)
        self._sent: list[can.Message] = []   # TPDOs of this burst sent, to log once it is out
        self.rx_dispatch = {self.m_sync.frame_id: self._rx_sync,
                            self.m_rpdo[0].frame_id: self._rx_rpdo1,
                            self.m_rpdo[1].frame_id: self._rx_rpdo2,
                            self.m_fw_hb.frame_id: self._rx_fw_heartbeat}

        self.events = list(scenario.plant_events()) if scenario is not None else []
        self.next_event = 0
        self.end_tick = scenario.ticks if scenario is not None else None
        max_delay = max([int(e.value) for e in self.events
                         if e.action == "fault" and e.fields.get("kind") == "delay"] + [0])
        self.faults = FaultInjector(np.random.default_rng(settings.seed), max_delay, self.io, self.counters)
        self.delay_line: collections.deque = collections.deque(maxlen=settings.transport_delay + 1)

        self.tick_events: list[str] = []    # scenario events applied at tick k (trace)
        self.node_events: list[str] = []    # what the node itself did at tick k (trace)

        # Plant, its surroundings, the LCU and switchgear.
        self.state = plant.reset(settings.initial)
        self.site = SiteConditions(plant, self.state)
        self.unit = UnitControl(bool(getattr(self.state, "breaker", False)), self.period, settings.pulse,
                                settings.sync_window, settings.sync_dwell, self.counters, self.node_events)

        # Outputs received.
        self.k: int | None = None           # current tick (sampled, outputs pending)
        self.rx1 = None                    # decoded RPDO1 for tick k
        self.rx2 = None
        self.rx_conflict = [False, False]  # two different copies of RPDO1 / RPDO2 for tick k
        self.gate_cmd = float(self.state.gate)    # last received (held)
        self.blade_cmd = float(self.state.blade)
        for _ in range(settings.transport_delay):     # what is in the pipe at start: hold
            self.delay_line.append((self.gate_cmd, self.blade_cmd))
        self.do = {"EmergencyShutdown": 0, "SpeedRelay95": 0, "SpeedRelay5": 0, "GovernorFault": 0,
                   "Ready": 0, "SyncPermit": 0, "GovernorMode": 0, "FaultMask": 0}
        self.ticks_without_outputs = 0
        self.safe = None                   # None | "hold" | "close"
        self.safe_gate = 0.0
        self.blade_hold = 0.0
        self.free_running = False
        self.last_sync_wall = None
        self.first_sync_wall = None
        self.start_wall = time.monotonic()
        # realtime: SYNC arrival against the node's grid k*T (hil/node/realtime.py)
        self.timing = SyncTiming(self.period, settings.late_limit or 0.5 * self.period) \
            if settings.mode == "realtime" else None
        self.fw_stopped = False
        self.fw_seen = False
        self.fw_booted = False              # firmware boot-up heartbeat since the last SYNC taken
        self.fatal: str | None = None
        self.t_ticks = 0
        self.k0 = 0                         # scenario tick origin (_begin)
        self.log_epoch = (settings.time_epoch or time.time()) if settings.mode == "lockstep" else None

        self.trace = None
        self._rows_pending: list[tuple] = []   # trace rows taken, written by _write_trace()
        if trace_file is not None:
            self.trace = csv.writer(trace_file, lineterminator="\n")
            self.trace.writerow(TRACE_COLUMNS)

    # -- transmit ----------------------------------------------------------
    def _send(self, msg: can.Message, log: bool = True) -> bool:
        """Send; log it at once unless ``log`` is False (the caller logs the burst after
        it went out). False if the bus refused it (counted)."""
        try:
            self.bus.send(msg)
        except (can.CanError, OSError):
            self.counters.send_errors += 1
            return False
        if log and self.log is not None:
            msg.timestamp = self.log_stamp()
            self.log.on_message_received(msg)
        return True

    def log_stamp(self) -> float:
        """Bus-log time stamp (Unix s): lockstep, the run's epoch + plant time (the firmware's
        log uses the same base); realtime, wall time."""
        if self.log_epoch is None:
            return time.time()
        return self.log_epoch + (self.t_ticks if self.k is not None else 0) * self.period

    def _frame(self, m, data: bytes) -> can.Message:
        """The transmit Message of ``m`` with ``data``: one reused object per identifier
        (the bus serialises it in send(), the log writers copy or serialise it at once),
        except with an SQLite log, whose writer keeps the objects for a background thread."""
        if self._reuse_tx:
            msg = self._tx_msgs.get(m.frame_id)
            if msg is not None:
                msg.data = data
                msg.dlc = len(data)
                return msg
        msg = can.Message(arbitration_id=m.frame_id, data=data, is_extended_id=False,
                          is_rx=False, channel="io_node")
        if self._reuse_tx:
            self._tx_msgs[m.frame_id] = msg
        return msg

    def send_heartbeat(self, state: int) -> None:
        self._send(self._frame(self.m_io_hb, self.m_io_hb.encode({"NmtState": state})))
        self.counters.heartbeats_sent += 1

    # -- receive (_Receiver thread: the node's CAN receive interrupt) -------
    def on_message(self, msg: can.Message) -> None:
        fid = msg.arbitration_id
        with self.lock:   # one writer at a time for the log (the supervisor sends heartbeats)
            if self.log is not None:
                if self.log_epoch is not None:
                    msg.timestamp = self.log_stamp()
                self.log.on_message_received(msg)
            if msg.is_error_frame:
                self.counters.error_frames += 1
                return
            handler = self.rx_dispatch.get(fid)
            if handler is None or msg.is_extended_id or msg.is_remote_frame:
                self.counters.unknown_frames += 1
                return
            if self.fatal is None:
                handler(msg)

    def _decode(self, m, msg: can.Message):
        if len(msg.data) != m.length:
            self.counters.malformed += 1
            return None
        try:
            return m.decode(bytes(msg.data), decode_choices=False)
        except Exception:  # cantools raises several types on bad payloads
            self.counters.malformed += 1
            return None

    def _rx_fw_heartbeat(self, msg) -> None:
        d = self._decode(self.m_fw_hb, msg)
        if d is None:
            return
        self.counters.firmware_heartbeats += 1
        self.fw_seen = True
        if d["NmtState"] == NMT_STOPPED:
            self.fw_stopped = True
        elif d["NmtState"] == NMT_BOOT:
            self.fw_booted = True            # a new SYNC sequence may start (_rx_sync)
            # the firmware waits for our heartbeat before SYNC(0): answer its boot-up at once
            self.send_heartbeat(NMT_PREOP if self.k is None else NMT_OPERATIONAL)

    def _rx_rpdo(self, msg, index: int):
        d = self._decode(self.m_rpdo[index], msg)
        if d is None:
            return None
        if self.k is None or d["Tick"] != (self.k & 0xFFFF):
            self.counters.outputs_stale += 1
            return None
        return d

    def _rx_rpdo1(self, msg) -> None:
        d = self._rx_rpdo(msg, 0)
        if d is not None:
            self.rx1 = self._take_copy(0, self.rx1, d)

    def _rx_rpdo2(self, msg) -> None:
        d = self._rx_rpdo(msg, 1)
        if d is not None:
            self.rx2 = self._take_copy(1, self.rx2, d)

    def _take_copy(self, index: int, have, d):
        """This tick's RPDO ``index`` after a copy ``d`` (tagged k, after SYNC(k)) arrived: the
        first copy is kept; a second identical one is a duplicate (counted, first kept); a second
        one that differs means two producers answer this SYNC (a spoofed RPDO): neither is used
        for this tick (``outputs_conflict``; the last command is held, as for a missing one) and
        no later copy of this tick is taken."""
        c = self.counters
        if self.rx_conflict[index]:
            c.outputs_conflict += 1
            return None
        if have is None:
            return d
        if have == d:
            c.outputs_duplicate += 1
            return have
        c.outputs_conflict += 1
        self.rx_conflict[index] = True
        self.tick_events.append(f"outputs_conflict:rpdo{index + 1}")
        return None

    def _rx_sync(self, msg) -> None:
        d = self._decode(self.m_sync, msg)
        if d is None:
            return
        k = int(d["SyncTick"])
        now = time.monotonic()
        c = self.counters
        if self.k is not None and k != self.k + 1 and k != self.k:
            # SYNC counter jumps (CANopen: the consumer checks the SYNC counter): a few lost
            # SYNCs are caught up; in realtime the firmware skips the ticks it missed, at most as
            # many as the wall time since the last SYNC says; anything else is a new sequence only
            # after the firmware's boot-up heartbeat (a restart) or after the node declared the
            # firmware gone (free run), else it is refused: a second SYNC producer or a stray
            # frame must not move plant time (counted, noted once per 1000, not answered)
            gap = k - self.k
            limit = MAX_SYNC_GAP
            if self.settings.mode == "realtime" and self.last_sync_wall is not None:
                limit += int((now - self.last_sync_wall) / self.period)
            if not (1 < gap <= limit) and not self.fw_booted and not self.free_running:
                c.sync_refused += 1
                if c.sync_refused % 1000 == 1:
                    self.tick_events.append(f"sync_refused:{self.k}->{k}")
                return
        if self.timing is not None:
            self.timing.arrived(k, now)
        booted = self.fw_booted
        self.fw_booted = False               # a boot-up heartbeat opens one new sequence, no more
        self.last_sync_wall = now
        if self.first_sync_wall is None:
            self.first_sync_wall = self.last_sync_wall
        self.fw_seen = True
        c.sync_received += 1
        if self.free_running:
            self.free_running = False
            self.node_events.append("firmware_back")
        if self.k is None:
            self._begin(k)
        elif k == self.k + 1:
            self._advance()
        elif 1 < k - self.k <= MAX_SYNC_GAP or (self.settings.mode == "realtime" and not booted
                                                and self.k + 1 < k):
            c.sync_missed += k - self.k - 1
            while self.k < k:
                self._advance()
        elif k == self.k:
            c.sync_duplicate += 1
            return
        else:
            # The firmware restarted (its boot-up heartbeat came) or came back after the node
            # declared it gone: keep the plant, follow the new count.
            c.sync_restart += 1
            old = self.k
            self._advance()                  # one period of plant time passed all the same
            self.node_events.append(f"sync_restart:{old}->{k}")
            self.k = k
        self._sample_and_send()
        if self.trace is not None:
            self._write_trace()

    # -- the cycle ---------------------------------------------------------
    def _begin(self, k: int) -> None:
        self.k = k
        # scenario tick origin: 0 (the bench started the firmware, SYNC(0) is the first), or the
        # first SYNC heard (--tick-origin first-sync: a controller that was already running)
        self.k0 = k if self.settings.tick_origin == "first-sync" else 0
        self.t_ticks = k - self.k0   # plant time in periods: its clock starts at the first SYNC it hears
        self._tick_start()

    def _advance(self) -> None:
        """Finish tick k (commands, trace row), integrate to (k+1)T, start tick k+1."""
        gate_cmd, blade_cmd = self._finish_tick()
        inputs = self._plant_inputs   # one record, refilled (plant.step copies what it is given)
        inputs["gate_cmd"] = gate_cmd
        inputs["blade_cmd"] = blade_cmd
        site = self.site
        inputs["load"] = site.load
        inputs["breaker"] = self.unit.breaker
        inputs["grid_freq"] = site.grid_freq
        try:
            self.state = self.plant.step(self.period, inputs)
        except ArithmeticError as exc:   # PlantDomainError: the model cannot go on
            self.fatal = f"tick {self.k}: {exc}"
            raise
        self.t_ticks += 1
        self.k += 1
        self.counters.ticks += 1
        site.step(self.period)
        self._tick_start()

    def _tick_start(self) -> None:
        """At t = kT: scenario events, synchronizer, field breaker, protection."""
        k = self.k
        while self.next_event < len(self.events) and self.events[self.next_event].tick <= k - self.k0:
            self._apply_event(self.events[self.next_event])
            self.next_event += 1
        do = self.do
        self.unit.tick(float(self.state.speed), self.site.grid_freq, do["EmergencyShutdown"], do["SyncPermit"],
                       self.free_running)
        self.rx1 = None
        self.rx2 = None
        self.rx_conflict[0] = self.rx_conflict[1] = False

    def _apply_event(self, e) -> None:
        a = e.action
        if a in UNIT_ACTIONS:
            label = self.unit.apply(e, self.k)
        elif a in SITE_ACTIONS:
            label = self.site.apply(e)
        elif a == "fault":
            self.faults.set(e.fields["signal"], e.fields["kind"], e.value)
            label = f"fault:{e.fields['signal']}:{e.fields['kind']}" + ("" if e.value is None else f"={e.value}")
        else:
            label = a
        self.counters.events_applied += 1
        self.tick_events.append(label)

    def _commands_for_tick(self) -> tuple[float, float, str]:
        """Commands of tick k from what came (ZOH on misses), through the safe reaction."""
        c = self.counters
        rx1, rx2 = self.rx1, self.rx2
        if self.free_running:
            status = "free_run"
        elif rx1 is not None:
            self.gate_cmd = self.io.cmd_to_pu(rx1["GateCmd"])
            self.blade_cmd = self.io.cmd_to_pu(rx1["BladeCmd"])
            status = "ok"
        else:
            c.rpdo1_missing += 1
            status = "missing"
        if rx2 is not None and not self.free_running:
            for key in self.do:
                self.do[key] = int(rx2[key])
        elif not self.free_running:
            c.rpdo2_missing += 1
        if rx1 is not None and not self.free_running:
            if self.safe is not None:
                self.node_events.append("firmware_outputs_back")
                self.safe = None
            self.ticks_without_outputs = 0
        else:
            self.ticks_without_outputs += 1
            if self.safe is None and (self.free_running or
                                      self.ticks_without_outputs * self.period >= self.settings.silent_timeout - 1e-9):
                self._engage_safe()
        self.delay_line.append((self.gate_cmd, self.blade_cmd))
        gate, blade = self.delay_line[0]
        if self.safe == "close":
            gate = 0.0
        elif self.safe == "hold":
            gate = self.safe_gate
        if self.safe is not None:
            blade = self.blade_hold
            if status != "free_run":
                status = f"safe_{self.safe}"
        if self.do["EmergencyShutdown"] and not self.free_running:
            gate = 0.0   # the emergency solenoid closes the guide vanes whatever the D/A says
        return gate, blade, status

    def _engage_safe(self) -> None:
        self.safe = self.settings.silent_firmware
        self.safe_gate = float(self.state.gate)
        self.blade_hold = float(self.state.blade)
        self.counters.safe_reactions += 1
        self.node_events.append(f"silent_firmware_{self.safe}")

    def _finish_tick(self) -> tuple[float, float]:
        gate_cmd, blade_cmd, status = self._commands_for_tick()
        if self.trace is not None:
            s = self.state
            rx1 = self.rx1
            do = self.do
            u = self.unit
            k = self.k
            # the row's values now; formatting and writing wait until this SYNC is answered
            self._rows_pending.append((
                k - self.k0, self.t_ticks * self.period, s.speed, s.gate, s.blade, s.power, s.head, s.flow, s.load,
                int(bool(s.breaker)), s.grid_freq, s.blade_cam, s.efficiency,
                "" if rx1 is None else self.io.cmd_to_pu(rx1["GateCmd"]),
                "" if rx1 is None else self.io.cmd_to_pu(rx1["BladeCmd"]),
                gate_cmd, blade_cmd,
                do["EmergencyShutdown"], do["SpeedRelay95"], do["SpeedRelay5"], do["GovernorFault"],
                do["Ready"], do["SyncPermit"], do["GovernorMode"], do["FaultMask"], status,
                int(k < u.start_until), int(k < u.stop_until), int(k < u.estop_until),
                int(k < u.estop_reset_until),
                u.control_mode, u.power_setpoint, u.freq_setpoint,
                ";".join(self.tick_events), ";".join(self.node_events)))
        self.tick_events.clear()
        self.node_events.clear()
        return gate_cmd, blade_cmd

    def _write_trace(self) -> None:
        """Write the rows taken so far (after the TPDOs went out: off the lockstep path)."""
        if self._rows_pending:
            self.trace.writerows(self._rows_pending)
            self._rows_pending.clear()

    # -- sampling ----------------------------------------------------------
    def _sample_and_send(self) -> None:
        k = self.k
        r = self.plant.measure(self.state)
        fx = self.faults
        values = self._values
        for name in SAMPLED_SIGNALS:
            values[name] = fx.reading(name, float(getattr(r, name)))
        tick = k & 0xFFFF
        sig = self._sig                        # four records, every key refilled every tick
        for d in sig:
            d["Tick"] = tick
        for name, (idx, dbc_name) in ANALOG_SIGNALS.items():
            sig[idx][dbc_name] = fx.analog_ma(name, values[name])
        for name, (idx, dbc_name) in CAPTURE_SIGNALS.items():
            sig[idx][dbc_name] = fx.capture_counts(name, values[name])
        u = self.unit
        d3 = sig[2]
        d3["GenBreakerClosed"] = int(u.breaker)
        d3["FieldBreakerClosed"] = int(u.field_breaker)
        d3["StartRequest"] = int(k < u.start_until)
        d3["StopRequest"] = int(k < u.stop_until)
        d3["EstopRequest"] = int(k < u.estop_until)
        d3["EstopReset"] = int(k < u.estop_reset_until)
        d3["ServoLockReleased"] = 1
        d3["ControlModeRequest"] = u.control_mode
        d4 = sig[3]
        lo, hi = self._ps_range
        d4["PowerSetpoint"] = min(max(u.power_setpoint, lo), hi)
        lo, hi = self._fs_range
        d4["FreqSetpoint"] = min(max(u.freq_setpoint, lo), hi)

        # Every value is already inside its DBC range (clamped above), so cantools'
        # strict range check is skipped; scaling from the DBC as always.
        frames = [m.encode(d, scaling=True, padding=False, strict=False) for m, d in zip(self.m_tpdo, sig)]
        frames = fx.frames(frames)
        sent = self._sent
        for i, data in enumerate(frames):
            if data is None:
                self.counters.tpdo_dropped += 1
                continue
            msg = self._frame(self.m_tpdo[i], data)
            if self._send(msg, log=False):
                sent.append(msg)
            self.counters.tpdo_sent += 1
        if sent:
            # the burst is out: now the log (same frames, same order; one reused Message
            # per identifier, so none changed in between)
            if self.log is not None:
                stamp = self.log_stamp()
                for msg in sent:
                    msg.timestamp = stamp
                    self.log.on_message_received(msg)
            sent.clear()

    # -- free run (firmware silent) -----------------------------------------
    def free_run_step(self) -> None:
        """One plant period without the firmware (supervisor thread)."""
        if self.k is None:
            return
        first = not self.free_running
        try:
            self._advance()   # the first step finishes the last SYNC's tick with its own outputs
        except ArithmeticError:
            return   # self.fatal is set; the supervisor ends the run
        if first:
            self.free_running = True
            self.node_events.append("firmware_silent_no_sync")
        self.counters.free_run_ticks += 1
        if self.trace is not None:
            self._write_trace()

    def run_complete(self) -> bool:
        return self.fw_stopped or (self.end_tick is not None and self.k is not None
                                   and self.k - self.k0 >= self.end_tick - 1)

    def rows_complete(self) -> bool:
        """The trace holds every row of the scenario (the row of tick k goes out at SYNC(k+1))."""
        return self.end_tick is not None and self.k is not None and self.k - self.k0 >= self.end_tick

    def finish(self) -> None:
        """Write the row of the last tick (its outputs, if they came)."""
        if self.k is not None and self.trace is not None:
            self._finish_tick()
        if self.trace is not None:
            self._write_trace()


