"""The bench's MAVLink side: a ground-station link to the firmware for firmware-side events.

Scenario events `param` (PARAM_SET, answered by PARAM_VALUE) and `command`
(COMMAND_LONG, answered by COMMAND_ACK) are sent when the firmware's
simulated time (`time_boot_ms` of its telemetry) reaches the event's t.
In lockstep the firmware does not wait for the bench, so an event lands a few
ticks after its t; the tick actually reached when the firmware acknowledged
it is recorded (run.json "firmware_events"). Scenarios therefore place
`param`/`command` events in quiet periods, ahead of the disturbance they
prepare.
"""
from __future__ import annotations

import os
import threading
import time
from typing import Any

os.environ.setdefault("MAVLINK20", "1")
from pymavlink import mavutil  # noqa: E402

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


class GroundLink:
    """A GCS-side MAVLink connection that plays the scenario's firmware-side events."""

    def __init__(self, url: str, events, source_system: int = 255, ack_timeout: float = 5.0) -> None:
        self.url = url
        self.events = list(events)
        self.source_system = source_system
        self.ack_timeout = ack_timeout
        self.sim_time = -1.0
        self.log: list[dict[str, Any]] = []
        self.errors: list[str] = []
        self.heard = False
        self.status: list[tuple[float, str]] = []   # (firmware time s, STATUSTEXT), the first MAX_STATUS
        self._stop = threading.Event()
        self._conn = None
        self._thread: threading.Thread | None = None

    def open(self) -> None:
        """Create the socket (call from the namespace the firmware lives in)."""
        self._conn = mavutil.mavlink_connection(self.url, source_system=self.source_system, source_component=190)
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
        if msg.get_type() == "STATUSTEXT" and len(self.status) < MAX_STATUS:
            text = msg.text if isinstance(msg.text, str) else bytes(msg.text).decode("ascii", "replace")
            self.status.append((self.sim_time, text.rstrip("\x00")))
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

    def _send(self, ev) -> None:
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
                self.log.append({"t": ev.t, "action": "param", "name": name, "value": ev.value, "sent_sim_t": sent_at,
                                 "ack_sim_t": self.sim_time, "accepted": ok, "echo": msg.param_value})
                if not ok:
                    self.errors.append(f"param {name} = {ev.value} (line {ev.line}) refused: firmware kept {msg.param_value}")
            else:
                if msg.command != cmd:
                    continue
                ok = msg.result == mavutil.mavlink.MAV_RESULT_ACCEPTED
                self.log.append({"t": ev.t, "action": "command", "name": name, "value": ev.value, "sent_sim_t": sent_at,
                                 "ack_sim_t": self.sim_time, "accepted": ok, "result": int(msg.result)})
                if not ok:
                    self.errors.append(f"command {name} (line {ev.line}) refused: result {msg.result}")
            return
        self.errors.append(f"{ev.action} {name} (line {ev.line}): no {want} within {self.ack_timeout} s")

    def _run(self) -> None:
        pending = list(self.events)
        while not self._stop.is_set():
            self._pump(0.1)
            # the period-grid time of the event: the firmware's clock steps by T
            while pending and self.sim_time >= pending[0].t - 1e-9:
                self._send(pending.pop(0))
        for ev in pending:
            self.errors.append(f"{ev.action} {ev.fields['name']} at t = {ev.t} s (line {ev.line}) never sent: "
                               f"the firmware's simulated time reached only {self.sim_time:g} s")
