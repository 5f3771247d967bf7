"""The bench's MAVLink side: a ground-station link to the firmware for firmware-side events,
and the listener of the firmware's audit texts (hil/bench/audit.py).

Scenario events `param` (PARAM_SET, answered by PARAM_VALUE) and `command`
(COMMAND_LONG, answered by COMMAND_ACK):

* lockstep (``hold=True``; the bench starts the firmware with ``--lockstep-hold``): the
  firmware holds before tick 0; for each tick k that has events, the bench moves the hold to k
  (MAV_CMD_DO_PAUSE_CONTINUE param1 1, param2 k; the final COMMAND_ACK carries k), sends the
  events of k and waits for their answers while simulated time stands still, then moves on;
  after the last, it lets the firmware run free. The control task of tick k is the first to
  see them, in every run (docs/MAVLINK.md, "Lockstep hold").
* realtime, or a controller the bench did not start: sent when the firmware's simulated time
  (`time_boot_ms` of its telemetry) reaches the event's t; they land a tick or more after it.

Each event's answer is recorded (run.json "firmware_events"), and every audit text the
firmware sends, whoever caused it (run.json "audit").
"""
from __future__ import annotations

import os
import threading
import time
from typing import Any

os.environ.setdefault("MAVLINK20", "1")
from pymavlink import mavutil  # noqa: E402

from hil.bench import audit  # noqa: E402
from hil.mavlink_relay import enlarge_receive_buffer  # noqa: E402

# Device command names (scenario `command` events) -> MAVLink command ids. The
# firmware's telemetry maps MAV_CMD_USER_1..5 to its own commands; see
# governor_fw/telemetry for the table it implements.
COMMANDS: dict[str, int] = {
    "user_1": mavutil.mavlink.MAV_CMD_USER_1,
    "user_2": mavutil.mavlink.MAV_CMD_USER_2,
    "user_3": mavutil.mavlink.MAV_CMD_USER_3,
    "user_4": mavutil.mavlink.MAV_CMD_USER_4,
    "user_5": mavutil.mavlink.MAV_CMD_USER_5,
}


MAX_STATUS = 2000
MAX_AUDIT = 100_000        # audit texts kept (beyond: counted, run.json "audit_not_kept")
HOLD_RETRIES = 3           # a hold request with no answer at all within ack_timeout is sent again


class GroundLink:
    """A GCS-side MAVLink connection that plays the scenario's firmware-side events.

    ``hold``: the firmware holds (lockstep, ``--lockstep-hold``): the events are played at
    their ticks (module doc)."""

    def __init__(self, url: str, events, source_system: int = 255, ack_timeout: float = 5.0,
                 hold: bool = False) -> None:
        self.url = url
        self.events = list(events)
        self.source_system = source_system
        self.source_component = audit.BENCH_COMPONENT
        self.ack_timeout = ack_timeout
        self.hold = hold
        self.sim_time = -1.0
        self.log: list[dict[str, Any]] = []
        self.errors: list[str] = []
        self.heard = False
        self.status: list[tuple[float, str]] = []   # (firmware time s, STATUSTEXT), the first MAX_STATUS
        self.audit_texts: list[dict[str, Any]] = []  # audit.parse_text of each audit STATUSTEXT
        self.audit_not_kept = 0
        self._stop = threading.Event()
        self._conn = None
        self._thread: threading.Thread | None = None

    def open(self) -> None:
        """Create the socket (call from the namespace the firmware lives in)."""
        self._conn = mavutil.mavlink_connection(self.url, source_system=self.source_system,
                                                source_component=self.source_component)
        sock = getattr(self._conn, "port", None)
        if sock is not None:
            enlarge_receive_buffer(sock)   # an answer lost to a full buffer would fail the event

    def start(self) -> None:
        self._thread = threading.Thread(target=self._run, name="mavlink-gcs", daemon=True)
        self._thread.start()

    def stop(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=5.0)
        if self._conn is not None:
            self._conn.close()

    def _pump(self, timeout: float):
        msg = self._conn.recv_match(blocking=True, timeout=timeout)
        if msg is None:
            return None
        if msg.get_type() == "BAD_DATA":
            return None
        self.heard = True
        tb = getattr(msg, "time_boot_ms", None)
        if tb is not None:
            self.sim_time = max(self.sim_time, tb / 1000.0)
        if msg.get_type() == "STATUSTEXT":
            text = msg.text if isinstance(msg.text, str) else bytes(msg.text).decode("ascii", "replace")
            text = text.rstrip("\x00")
            if len(self.status) < MAX_STATUS:
                self.status.append((self.sim_time, text))
            entry = audit.parse_text(text)
            if entry is not None:
                if len(self.audit_texts) < MAX_AUDIT:
                    self.audit_texts.append(entry)
                else:
                    self.audit_not_kept += 1
        return msg

    def annotate_events(self, after: float = 2.0) -> list[str]:
        """Attach to each logged param event the firmware's STATUSTEXT naming it (within `after` s of
        firmware time of its acknowledgement); returns notes for parameters that apply only at boot."""
        notes = []
        for entry in self.log:
            if entry["action"] != "param":
                continue
            t0 = entry["ack_sim_t"]
            said = [text for ts, text in self.status if t0 - 0.5 <= ts <= t0 + after and entry["name"] in text]
            entry["status"] = said
            if any("next boot" in text for text in said):
                notes.append(f"param {entry['name']} = {entry['value']} (t = {entry['t']:g} s): the firmware applies it "
                             "only at the next boot, so it did not change this run")
        return notes

    def _send(self, ev, held_at: int | None = None) -> None:
        """Send one event and wait for its answer; ``held_at``: the tick the firmware holds before."""
        name = ev.fields["name"]
        sent_at = self.sim_time
        conn = self._conn
        if ev.action == "param":
            conn.mav.param_set_send(1, 1, name.encode("ascii"), float(ev.value),
                                    mavutil.mavlink.MAV_PARAM_TYPE_REAL32)
            want = "PARAM_VALUE"
        else:
            cmd = COMMANDS.get(name)
            if cmd is None:
                self.errors.append(f"command event {name!r} (line {ev.line}): no MAVLink command of that name; known: {', '.join(COMMANDS)}")
                return
            conn.mav.command_long_send(1, 1, cmd, 0, float(ev.value or 0.0), 0, 0, 0, 0, 0, 0)
            want = "COMMAND_ACK"
        deadline = time.monotonic() + self.ack_timeout
        while time.monotonic() < deadline and not self._stop.is_set():
            msg = self._pump(0.2)
            if msg is None or msg.get_type() != want:
                continue
            if want == "PARAM_VALUE":
                got = msg.param_id if isinstance(msg.param_id, str) else msg.param_id.decode()
                if got.rstrip("\x00") != name:
                    continue
                ok = abs(msg.param_value - float(ev.value)) <= 1e-6 * max(1.0, abs(float(ev.value)))
                self.log.append({"t": ev.t, "tick": ev.tick, "line": ev.line, "action": "param", "name": name, "value": ev.value,
                                 "sent_sim_t": sent_at, "ack_sim_t": self.sim_time, "accepted": ok,
                                 "echo": msg.param_value, **({} if held_at is None else {"held_at": held_at})})
                if not ok:
                    self.errors.append(f"param {name} = {ev.value} (line {ev.line}) refused: firmware kept {msg.param_value}")
            else:
                if msg.command != cmd:
                    continue
                ok = msg.result == mavutil.mavlink.MAV_RESULT_ACCEPTED
                self.log.append({"t": ev.t, "tick": ev.tick, "line": ev.line, "action": "command", "name": name, "value": ev.value,
                                 "sent_sim_t": sent_at, "ack_sim_t": self.sim_time, "accepted": ok,
                                 "result": int(msg.result), **({} if held_at is None else {"held_at": held_at})})
                if not ok:
                    self.errors.append(f"command {name} (line {ev.line}) refused: result {msg.result}")
            return
        self.errors.append(f"{ev.action} {name} (line {ev.line}): no {want} within {self.ack_timeout} s")

    def _continue_to(self, tick: int) -> bool:
        """Move the firmware's hold to ``tick`` (-1: run free) and wait until it holds there (its final
        COMMAND_ACK, result_param2 = tick); False when the run ended first or the firmware refused."""
        cmd = mavutil.mavlink.MAV_CMD_DO_PAUSE_CONTINUE
        answered = False
        for _ in range(HOLD_RETRIES):
            self._conn.mav.command_long_send(1, 1, cmd, 0, 1.0, float(tick), 0, 0, 0, 0, 0)
            deadline = time.monotonic() + self.ack_timeout
            while not self._stop.is_set() and (answered or time.monotonic() < deadline):
                msg = self._pump(0.2)
                if msg is None or msg.get_type() != "COMMAND_ACK" or msg.command != cmd:
                    continue
                answered = True
                if msg.result == mavutil.mavlink.MAV_RESULT_IN_PROGRESS:
                    continue       # the firmware runs on to the tick: the final answer follows
                if msg.result == mavutil.mavlink.MAV_RESULT_ACCEPTED and msg.result_param2 == tick:
                    return True
                self.errors.append(f"hold at tick {tick}: the firmware answered result {msg.result} "
                                   f"(tick {msg.result_param2})")
                return False
            if answered or self._stop.is_set():
                return False
        self.errors.append(f"hold at tick {tick}: no COMMAND_ACK to MAV_CMD_DO_PAUSE_CONTINUE "
                           f"({HOLD_RETRIES} x {self.ack_timeout} s)")
        return False

    def _play_held(self, pending: list) -> None:
        """Lockstep: the firmware holds before tick 0; the events of each tick are sent while it holds there."""
        while not self.heard and not self._stop.is_set():
            self._pump(0.1)        # its first pass (held before tick 0) says it is up
        held_at = 0
        while pending and not self._stop.is_set():
            tick = pending[0].tick
            if tick != held_at:
                if not self._continue_to(tick):
                    return
                held_at = tick
            held_since, logged = time.monotonic(), len(self.log)
            while pending and pending[0].tick == tick and not self._stop.is_set():
                self._send(pending.pop(0), held_at)
            for entry in self.log[logged:]:    # how long the firmware (and the plant) waited for the bench
                entry["hold_wall_s"] = round(time.monotonic() - held_since, 4)
        if not self._stop.is_set():
            self._continue_to(-1)

    def _run(self) -> None:
        pending = sorted(self.events, key=lambda e: e.tick)
        if self.hold:
            self._play_held(pending)      # what it could not send stays pending (never sent late)
        while not self._stop.is_set():
            self._pump(0.1)
            # the period-grid time of the event: the firmware's clock steps by T
            while not self.hold and pending and self.sim_time >= pending[0].t - 1e-9:
                self._send(pending.pop(0))
        while self._conn.recv_match(blocking=False) is not None:
            pass
        for ev in pending:
            self.errors.append(f"{ev.action} {ev.fields['name']} at t = {ev.t} s (line {ev.line}) never sent: "
                               f"the firmware's simulated time reached only {self.sim_time:g} s")
