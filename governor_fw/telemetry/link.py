"""MAVLink 2 endpoint of the governor firmware (common.xml), run from the super-loop.

    link = open_link("udpout:127.0.0.1:14550", store=store, mailbox=fw.mailbox,
                     tlog_path="run/telemetry.tlog", key_path=None)   # or MavlinkLink(...)
    ...super-loop, once per tick, outside the control task:
    link.service(now, snapshot)    # now = firmware time (s); snapshot: app.FirmwareSnapshot
    ...shutdown: link.close()      # flushes and closes the tlog

What it carries (docs/MAVLINK.md): HEARTBEAT 1 Hz (MAV_TYPE_GENERIC,
system_status from mode and faults), SYSTEM_TIME (firmware time), telemetry
at ``TLM_RATE_HZ`` (NAMED_VALUE_FLOAT and/or DEBUG_FLOAT_ARRAY "gov"),
STATUSTEXT for every event and fault change, the parameter protocol, and
COMMAND_LONG -> COMMAND_ACK for the governor commands, which are posted to
the control task's mailbox as ``GovernorInputs.command`` codes.

Never blocks: the socket is non-blocking, each :meth:`service` call receives
and sends a bounded number of packets, replies wait in fixed-size queues,
telemetry over the budget or refused by the socket is dropped and counted
(``counters``).

Bounded work per pass, whatever arrives (issue 17): the receive budget counts
*packets*, not datagrams (one datagram can carry ~195 short packets):
``_MAX_RX_PACKETS`` per pass and at most ``_MAX_DATAGRAM_PACKETS`` of one datagram
(the rest of a larger one is dropped, ``rx_excess_dropped``), and a wall-time
budget (``budget``: a kernel SoftTimer the firmware hands in, restarted at every
pass); what is left of a datagram at the end of a pass waits in the parser for
the next pass (one datagram at most), the rest waits in the socket, whose own
overflow the kernel counts (``rx_overflow``, SO_RXQ_OVFL). EEPROM saves
requested by MAV_CMD_PREFLIGHT_STORAGE are coalesced by the store (at most one
write per interval, identical images skipped). Transmit order per pass:
status and fault texts, heartbeat, telemetry, then replies, then the texts
that answer refused requests (their own small queue: a flood of refused
requests never pushes a fault text out), then a list transfer. The drop
counters go out as the ``rx_drop`` / ``tx_drop`` telemetry fields, as a
"link: dropped ..." NOTICE at most every ``_DROP_TEXT_S`` of firmware time
while they grow, and in the run's summary line (``summary()``).  All timing is firmware time (``now``), none is wall time;
the only wall-clock use is the MAVLink signing timestamp base, which the
signing protocol defines as real time (``wall_epoch``).
"""

from __future__ import annotations

import errno
import hashlib
import hmac
import ipaddress
import math
import os
import socket
from collections import deque

os.environ.setdefault("MAVLINK20", "1")
from pymavlink.dialects.v20 import common as mavlink  # noqa: E402  (after MAVLINK20)

from governor_fw.control import governor as gov  # noqa: E402
from governor_fw.control import modes  # noqa: E402
from governor_fw.hal import faults as hal_faults  # noqa: E402
from governor_fw.params import mapping  # noqa: E402
from governor_fw.params.store import SAVE_FAILED, ParamStore  # noqa: E402
from governor_fw.params.table import COUNT, FLOAT, INDEX, PARAMS  # noqa: E402
from governor_fw.telemetry.interface import LinkSnapshot  # noqa: E402
from governor_fw.telemetry.tlog import TlogWriter  # noqa: E402

__all__ = ["MavlinkLink", "LinkSnapshot", "open_link", "parse_url", "load_key", "DEFAULT_URL",
           "CMD_POWER_SETPOINT", "CMD_FREQ_SETPOINT", "COMMANDS", "FAULT_NAMES", "DFA_FIELDS", "RX_BUDGET_S"]

DEFAULT_URL = "udpout:127.0.0.1:14550"

# mailbox codes beyond the law's CMD_* (value = set point, pu): the app applies
# them to GovernorInputs.power_setpoint / freq_setpoint (LCU set point override)
CMD_POWER_SETPOINT = 32
CMD_FREQ_SETPOINT = 33

# COMMAND_LONG mapping (docs/MAVLINK.md)
UNIT_COMMANDS = {1: gov.CMD_START, 2: gov.CMD_STOP, 3: gov.CMD_ESTOP, 4: gov.CMD_ESTOP_RESET,
                 5: gov.CMD_FAULT_RESET, 6: gov.CMD_IDENT_START, 7: gov.CMD_IDENT_STOP}
COMMANDS = {
    mavlink.MAV_CMD_USER_1: "unit command: param1 1 start, 2 stop, 3 emergency stop, 4 e-stop reset, 5 fault reset, "
                            "6 identification test start, 7 identification test stop",
    mavlink.MAV_CMD_USER_2: "grid control mode: param1 1 opening, 2 power, 3 frequency (breaker closed only)",
    mavlink.MAV_CMD_USER_3: "set points: param1 power set point Pc pu (breaker closed, NaN = unchanged), param2 frequency set point X0 pu (NaN or 0 = unchanged)",
    mavlink.MAV_CMD_USER_4: "regulation algorithm: param1 0 positional, 1 incremental, 2 pseudo-incremental, 3 analog-equivalent",
    mavlink.MAV_CMD_USER_5: "adaptive gain table: param1 0 off, 1 on",
    mavlink.MAV_CMD_DO_FLIGHTTERMINATION: "emergency stop: param1 1 (any mode)",
    mavlink.MAV_CMD_PREFLIGHT_STORAGE: "parameters: param1 1 save EEPROM now, 2 wipe to defaults (unit stopped only)",
    mavlink.MAV_CMD_REQUEST_MESSAGE: "param1 message id 0 (HEARTBEAT) or 2 (SYSTEM_TIME): sent at the next service call",
}

FAULT_NAMES = {
    gov.FAULT_SPEED_SIGNAL: "SPEED_SIGNAL", gov.FAULT_GRID_FREQ: "GRID_FREQ", gov.FAULT_GATE_FEEDBACK: "GATE_FEEDBACK",
    gov.FAULT_BLADE_FEEDBACK: "BLADE_FEEDBACK", gov.FAULT_POWER_SIGNAL: "POWER_SIGNAL",
    gov.FAULT_HEAD_SIGNAL: "HEAD_SIGNAL", gov.FAULT_SETPOINT: "SETPOINT", gov.FAULT_NAN_INPUT: "NAN_INPUT",
    gov.FAULT_KERNEL: "KERNEL", gov.FAULT_START_FAILURE: "START_FAILURE", gov.FAULT_OVERSPEED: "OVERSPEED",
    gov.FAULT_IO: "IO", gov.FAULT_SPEED_LOST: "SPEED_LOST",
}
FW_FAULT_NAMES = dict(hal_faults.NAMES)   # firmware / HAL fault word (snapshot.faults)

EVENT_TEXT = (
    (modes.EV_START, mavlink.MAV_SEVERITY_INFO, "start accepted"),
    (modes.EV_STOP, mavlink.MAV_SEVERITY_INFO, "normal stop"),
    (modes.EV_ESTOP, mavlink.MAV_SEVERITY_CRITICAL, "EMERGENCY STOP"),
    (modes.EV_BREAKER_CLOSED, mavlink.MAV_SEVERITY_INFO, "breaker closed"),
    (modes.EV_BREAKER_OPENED, mavlink.MAV_SEVERITY_NOTICE, "breaker opened"),
    (modes.EV_LOAD_REJECTION, mavlink.MAV_SEVERITY_WARNING, "load rejection"),
    (modes.EV_START_FAILED, mavlink.MAV_SEVERITY_ERROR, "start failed (timeout)"),
    (modes.EV_CONTROL_MODE_CHANGE, mavlink.MAV_SEVERITY_INFO, "control mode changed"),
    (modes.EV_ESTOP_RESET, mavlink.MAV_SEVERITY_NOTICE, "e-stop reset"),
    (modes.EV_REQUEST_IGNORED, mavlink.MAV_SEVERITY_WARNING, "request ignored in this mode"),
    (gov.EV_ALGORITHM_SWITCH, mavlink.MAV_SEVERITY_INFO, "algorithm switched"),
    (gov.EV_GAINS_CHANGED, mavlink.MAV_SEVERITY_INFO, "gain set changed"),
    (gov.EV_SPEED_SOURCE_GRID, mavlink.MAV_SEVERITY_WARNING, "speed from grid frequency"),
    (gov.EV_COMMAND_REJECTED, mavlink.MAV_SEVERITY_WARNING, "command rejected by the law"),
    (gov.EV_SYNC_PERMIT, mavlink.MAV_SEVERITY_INFO, "sync permit"),
    (gov.EV_OPENING_LIMIT, mavlink.MAV_SEVERITY_NOTICE, "opening limit active"),
    (gov.EV_RECONFIGURED, mavlink.MAV_SEVERITY_INFO, "live parameters applied"),
    (gov.EV_IDENT_STARTED, mavlink.MAV_SEVERITY_NOTICE, "ident test started (PRBS)"),
    (gov.EV_IDENT_DONE, mavlink.MAV_SEVERITY_NOTICE, "ident test done"),
    (gov.EV_IDENT_ABORTED, mavlink.MAV_SEVERITY_WARNING, "IDENT TEST ABORTED"),
)

# DEBUG_FLOAT_ARRAY "gov" (array_id 1) layout; NAMED_VALUE_FLOAT uses the same names
DFA_FIELDS = ("speed", "grid_freq", "gate", "gate_cmd", "blade", "blade_cmd", "power", "head",
              "error", "mode", "faults", "fw_faults", "freq_sp", "power_sp", "open_lim", "kp", "ti", "td",
              "tick", "rx_drop", "tx_drop")
DFA_ARRAY_ID = 1

_GRID_MODES = (modes.MODE_GRID_OPENING, modes.MODE_GRID_POWER, modes.MODE_GRID_FREQUENCY)
_RUNNING = (modes.MODE_STARTING, modes.MODE_NO_LOAD, modes.MODE_LOAD_REJECTION) + _GRID_MODES
_REGULATED = (modes.MODE_NO_LOAD,) + _GRID_MODES    # where an identification test may run
_MAX_RX_PACKETS = 32       # packets handled per service call (a datagram may carry ~195)
_MAX_DATAGRAM_PACKETS = 32 # packets taken from one datagram; the rest is dropped and counted
RX_BUDGET_S = 0.002        # wall time for the receive part of one service call (kernel timer)
_MAX_TX_PACKETS = 48       # per service call (status, heartbeat, telemetry, replies, refusals, params)
_PARAM_BURST = 20          # PARAM_VALUE of a list transfer per service call
_QUEUE = 32                # fixed size of the reply and status queues
_REFUSAL_QUEUE = 8         # fixed size of the queue of texts answering refused requests
_DROP_TEXT_S = 5.0         # at most one "link: dropped" notice per this much firmware time
_RX_BUFSIZE = 4096         # one datagram
_SO_RXQ_OVFL = getattr(socket, "SO_RXQ_OVFL", 40)   # Linux: datagrams the socket dropped, per recvmsg


def parse_url(url: str) -> tuple[str, str, int]:
    """``udpout:HOST:PORT`` / ``udpin:HOST:PORT`` -> (kind, host, port); loopback only."""
    try:
        kind, host, port_text = url.split(":")
        port = int(port_text)
    except ValueError:
        raise ValueError(f"--mavlink {url!r}: expected udpout:HOST:PORT or udpin:HOST:PORT") from None
    if kind not in ("udpout", "udpin"):
        raise ValueError(f"--mavlink {url!r}: kind must be udpout or udpin, got {kind!r}")
    try:
        loop = ipaddress.ip_address(host).is_loopback
    except ValueError:
        loop = False
    if not loop or ":" in host:
        raise ValueError(f"--mavlink {url!r}: host must be an IPv4 loopback address (127.x.x.x)")
    if not 0 < port < 65536:
        raise ValueError(f"--mavlink {url!r}: port must be 1..65535")
    return kind, host, port


def load_key(path: str) -> bytes:
    """Signing key file: 32 raw bytes, or 64 hex digits (one line); ValueError names the file."""
    try:
        with open(path, "rb") as f:
            data = f.read()
    except OSError as exc:
        raise ValueError(f"{path}: cannot read the MAVLink signing key: {exc.strerror}") from None
    if len(data) == 32:
        return data
    text = data.strip()
    if len(text) == 64:
        try:
            return bytes.fromhex(text.decode("ascii"))
        except (ValueError, UnicodeDecodeError):
            pass
    raise ValueError(f"{path}: signing key must be 32 raw bytes or 64 hex digits, got {len(data)} bytes")


def open_link(url: str, *, store: ParamStore, mailbox=None, law=None, tlog_path: str | None = None,
              key_path: str | None = None, tlog_epoch: float = 0.0, budget=None) -> "MavlinkLink":
    """What ``governor-fw run --mavlink URL`` calls.

    ``mailbox``: the kernel Mailbox the control task fetches commands from;
    ``budget``: the kernel SoftTimer bounding the receive work of a pass in wall time;
    ``law``: accepted and unused (see MavlinkLink).
    """
    return MavlinkLink(store, url, post_command=None if mailbox is None else mailbox.post, law=law,
                       tlog_path=tlog_path, key_path=key_path, tlog_epoch=tlog_epoch, budget=budget)


class _SigningMAVLink(mavlink.MAVLink):
    """pymavlink's MAVLink with the incoming-signature check in the safe order.

    pymavlink's ``check_signature`` stores the stream's timestamp *before* it checks the
    signature, so one forged packet (any key) with a far-future timestamp on a ground station's
    stream (link id, system, component) makes every later genuine packet "old": a lock-out. Here
    the signature is checked first (constant-time compare), and only a packet with a valid
    signature moves its stream's timestamp on (and our own, as the protocol says); the replay
    rules are pymavlink's: a known stream's timestamp must grow, a new stream's must not be
    more than a minute behind ours. The per-stream table is bounded (``MAX_STREAMS``; a full
    table drops a new stream, so streams that signed correctly are never evicted by others)."""

    MAX_STREAMS = 64

    def check_signature(self, msgbuf: bytearray, srcSystem: int, srcComponent: int) -> bool:
        sg = self.signing
        if sg.secret_key is None or len(msgbuf) < 13:
            return False
        h = hashlib.sha256()
        h.update(sg.secret_key)
        h.update(msgbuf[:-6])
        if not hmac.compare_digest(h.digest()[:6], bytes(msgbuf[-6:])):
            return False                      # forged: no state changes at all
        tlow, thigh = self.mav_sign_unpacker.unpack(msgbuf[-12:-6])
        timestamp = tlow + (thigh << 32)
        stream_key = (msgbuf[-13], srcSystem, srcComponent)
        last = sg.stream_timestamps.get(stream_key)
        if last is not None:
            if timestamp <= last:
                return False                  # replayed or old
        else:
            if timestamp + 6000 * 1000 < sg.timestamp:
                return False                  # a new stream more than a minute behind
            if len(sg.stream_timestamps) >= self.MAX_STREAMS:
                return False
        sg.stream_timestamps[stream_key] = timestamp
        if timestamp > sg.timestamp:
            sg.timestamp = timestamp
        return True


class _Tx:
    """File-like sink for pymavlink's ``MAVLink.send``: non-blocking sendto + tlog."""

    __slots__ = ("link",)

    def __init__(self, link: "MavlinkLink") -> None:
        self.link = link

    def write(self, buf: bytes) -> None:
        self.link._send_raw(buf)


class MavlinkLink:
    """The real ``interface.Link``. ``post_command``: the mailbox post (code, value) -> bool.

    ``law`` is accepted and unused: the firmware installs the store's validator at boot and
    applies live parameters itself (Firmware.background); kept while callers still pass it."""

    __slots__ = ("store", "kind", "addr", "sock", "peer", "mav", "post_command", "tlog", "signing",
                 "sysid", "counters", "_now_us", "_replies", "_status", "_param_cursor", "_next_hb",
                 "_next_tlm", "_last_mode", "_last_faults", "_last_fw_faults", "_tlm_period", "_fmt", "_gcs",
                 "_tx_budget", "_dfa", "_nvf_names", "_boot_reported", "_last_generation",
                 "budget", "_refusals", "_rx_src", "_rx_taken", "_next_drop_text", "_drops_told", "_anc_size")

    def __init__(self, store: ParamStore, url: str = DEFAULT_URL, *, post_command=None, law=None,
                 tlog_path: str | None = None, key_path: str | None = None,
                 wall_epoch: float | None = None, tlog_epoch: float = 0.0, budget=None) -> None:
        self.store = store
        self.kind, host, port = parse_url(url)
        self.post_command = post_command
        self.sysid = int(store.get("MAV_SYSID"))
        self.counters = dict.fromkeys((
            "rx_packets", "rx_malformed", "rx_foreign", "rx_unsigned_refused", "tx_packets", "tx_dropped",
            "tx_socket_errors", "param_set_accepted", "param_set_refused", "commands_accepted",
            "commands_refused", "status_dropped", "reply_dropped", "refusal_dropped", "rx_excess_dropped",
            "rx_overflow", "rx_deferred", "tx_no_peer", "rx_budget_passes", "eeprom_save_requests", "eeprom_saves_coalesced"), 0)
        key = load_key(key_path) if key_path else None
        self.signing = key is not None
        sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        sock.setblocking(False)
        try:
            sock.setsockopt(socket.SOL_SOCKET, _SO_RXQ_OVFL, 1)   # the kernel counts what it drops
            self._anc_size = socket.CMSG_SPACE(4)
        except OSError:
            self._anc_size = 0
        if self.kind == "udpin":
            sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
            sock.bind((host, port))
            self.peer = None         # the last ground station that spoke to us
        else:
            sock.bind((host, 0))
            self.peer = (host, port)
        self.addr = (host, port)
        self.sock = sock
        self.mav = _SigningMAVLink(_Tx(self), srcSystem=self.sysid, srcComponent=mavlink.MAV_COMP_ID_AUTOPILOT1)
        self.mav.robust_parsing = True
        if key is not None:
            if wall_epoch is None:
                import time  # signing timestamps are real time by protocol (10 us since 2015-01-01)
                wall_epoch = time.time()
            self.mav.signing.secret_key = key
            self.mav.signing.link_id = 0
            self.mav.signing.timestamp = int((wall_epoch - 1420070400) * 100000)
            self.mav.signing.sign_outgoing = True
            self.mav.signing.allow_unsigned_callback = self._allow_unsigned
        self.tlog = TlogWriter(tlog_path, epoch_us=int(round(tlog_epoch * 1e6))) if tlog_path else None
        self._now_us = 0
        self._replies: deque = deque(maxlen=_QUEUE)
        self._status: deque = deque(maxlen=_QUEUE)
        self._refusals: deque = deque(maxlen=_REFUSAL_QUEUE)
        self.budget = budget          # kernel SoftTimer (restart()/expired()) or None: packets only
        self._rx_src = None           # source of the datagram being parsed
        self._rx_taken = 0            # packets taken from it so far
        self._next_drop_text = 0.0
        self._drops_told = 0
        self._param_cursor = COUNT  # == COUNT: no list transfer in progress
        self._next_hb = 0.0
        self._next_tlm = 0.0
        self._last_mode = -1
        self._last_faults = 0
        self._last_fw_faults = 0
        self._tx_budget = 0
        self._dfa = [0.0] * 58
        self._nvf_names = tuple(n.encode("ascii") for n in DFA_FIELDS)
        self._boot_reported = False
        self._last_generation = store.generation
        self._apply_link_params()

    # -- parameters that concern the link itself --------------------------------------------
    def _apply_link_params(self) -> None:
        rate = float(self.store.get("TLM_RATE_HZ"))
        self._tlm_period = 1.0 / rate if rate > 0.0 else math.inf
        self._fmt = int(self.store.get("TLM_FORMAT"))
        self._gcs = int(self.store.get("MAV_GCS_SYSID"))
        self._next_tlm = 0.0

    def _allow_unsigned(self, _mav, msg_id: int) -> bool:
        if msg_id in (mavlink.MAVLINK_MSG_ID_PARAM_SET, mavlink.MAVLINK_MSG_ID_COMMAND_LONG,
                      mavlink.MAVLINK_MSG_ID_COMMAND_INT):
            self.counters["rx_unsigned_refused"] += 1
            return False
        return True

    # -- low-level I/O -----------------------------------------------------------------------
    def _send_raw(self, buf: bytes) -> None:
        if self.tlog is not None:
            self.tlog.write(self._now_us, buf)
        if self.peer is None:
            self.counters["tx_no_peer"] += 1     # udpin before any ground station spoke
            return
        try:
            self.sock.sendto(buf, self.peer)
            self.counters["tx_packets"] += 1
        except (BlockingIOError, InterruptedError):
            self.counters["tx_dropped"] += 1
        except OSError as exc:
            # no listener yet (ECONNREFUSED from a previous ICMP), or similar: drop and count
            self.counters["tx_dropped"] += 1
            if exc.errno not in (errno.ECONNREFUSED, errno.EAGAIN):
                self.counters["tx_socket_errors"] += 1

    def _send(self, msg) -> bool:
        if self._tx_budget <= 0:
            self.counters["tx_dropped"] += 1
            return False
        self._tx_budget -= 1
        self.mav.send(msg)
        return True

    def statustext(self, severity: int, text: str) -> None:
        """Queue a STATUSTEXT (50 chars); a full queue drops the oldest (counted)."""
        if len(self._status) == self._status.maxlen:
            self.counters["status_dropped"] += 1
        self._status.append((severity, text[:50]))

    def refusal_text(self, severity: int, text: str) -> None:
        """Queue the text answering a refused request: its own small queue, sent after the
        replies, so that a flood of refused requests never pushes a status or fault text out."""
        if len(self._refusals) == self._refusals.maxlen:
            self.counters["refusal_dropped"] += 1
        self._refusals.append((severity, text[:50]))

    def dropped(self) -> tuple[int, int]:
        """(received packets or datagrams dropped, packets not sent) since boot."""
        c = self.counters
        rx = c["rx_excess_dropped"] + c["rx_overflow"] + c["rx_malformed"]
        tx = c["tx_dropped"] + c["status_dropped"] + c["reply_dropped"] + c["refusal_dropped"]
        return rx, tx

    def summary(self) -> str:
        """One line for the run's log (firmware.log)."""
        c = self.counters
        rx, tx = self.dropped()
        return (f"mavlink rx {c['rx_packets']} tx {c['tx_packets']} dropped {rx + tx} (rx {rx}: excess "
                f"{c['rx_excess_dropped']} overflow {c['rx_overflow']} malformed {c['rx_malformed']}; tx {tx}: "
                f"socket {c['tx_dropped']} status {c['status_dropped']} replies {c['reply_dropped']} refusal texts "
                f"{c['refusal_dropped']}), deferred {c['rx_deferred']}, budget-limited passes {c['rx_budget_passes']}, "
                f"refused unsigned {c['rx_unsigned_refused']}, eeprom save requests {self.store.save_requests} "
                f"coalesced {self.store.saves_coalesced} writes {self.store.saves}")

    def _reply(self, msg) -> None:
        if len(self._replies) == self._replies.maxlen:
            self.counters["reply_dropped"] += 1
        self._replies.append(msg)

    # -- the super-loop hook --------------------------------------------------------------------
    def service(self, now: float, snapshot: LinkSnapshot | None) -> None:
        """Receive, handle, and send what is due at firmware time ``now`` (s). Never blocks."""
        self._now_us = int(round(now * 1e6))
        self._tx_budget = _MAX_TX_PACKETS
        if not self._boot_reported:
            self._boot_reported = True
            self.statustext(mavlink.MAV_SEVERITY_INFO, f"governor up, {COUNT} params")
        self._receive(snapshot)
        self._drain_store_messages()
        if snapshot is not None:
            self._watch(snapshot)
        if self.store.generation != self._last_generation:
            self._last_generation = self.store.generation
            self._apply_link_params()
        rx_drop, tx_drop = self.dropped()
        if rx_drop + tx_drop != self._drops_told and now >= self._next_drop_text:
            self._drops_told = rx_drop + tx_drop
            self._next_drop_text = now + _DROP_TEXT_S
            self.statustext(mavlink.MAV_SEVERITY_NOTICE, f"link: dropped rx {rx_drop} tx {tx_drop}")
        # status and fault texts first, then what is periodic, then the replies, then the texts
        # answering refused requests, then a list transfer (module doc: a flood of requests
        # never starves a fault text or the telemetry)
        while self._status and self._tx_budget > 0:
            sev, text = self._status.popleft()
            self._send(self.mav.statustext_encode(sev, text.encode("ascii", "replace")))
        if now >= self._next_hb:
            self._next_hb = now + 1.0 if now - self._next_hb > 1.0 else self._next_hb + 1.0
            self._send(self._heartbeat(snapshot))
            self._send(self.mav.system_time_encode(self._now_us, (self._now_us // 1000) & 0xFFFFFFFF))
        if snapshot is not None and now >= self._next_tlm:
            self._next_tlm = now + self._tlm_period if now - self._next_tlm > self._tlm_period \
                else self._next_tlm + self._tlm_period
            self._telemetry(now, snapshot)
        while self._replies and self._tx_budget > 0:
            self._send(self._replies.popleft())
        while self._refusals and self._tx_budget > 0:
            sev, text = self._refusals.popleft()
            self._send(self.mav.statustext_encode(sev, text.encode("ascii", "replace")))
        n = 0
        while self._param_cursor < COUNT and n < _PARAM_BURST and self._tx_budget > 0:
            self._send(self._param_value(self._param_cursor))
            self._param_cursor += 1
            n += 1
        if self.tlog is not None:
            self.tlog.flush()

    def close(self) -> None:
        if self.tlog is not None:
            self.tlog.close()
        self.sock.close()

    # -- receive ----------------------------------------------------------------------------------
    def _recv_datagram(self) -> bool:
        """Read one datagram into the parser; False when the socket has none."""
        try:
            if self._anc_size:
                data, anc, _flags, src = self.sock.recvmsg(_RX_BUFSIZE, self._anc_size)
                for level, kind, blob in anc:
                    if level == socket.SOL_SOCKET and kind == _SO_RXQ_OVFL and len(blob) >= 4:
                        total = int.from_bytes(blob[:4], "little")   # cumulative, per socket
                        if total > self.counters["rx_overflow"]:
                            self.counters["rx_overflow"] = total
            else:
                data, src = self.sock.recvfrom(_RX_BUFSIZE)
        except (BlockingIOError, InterruptedError):
            return False
        except OSError:
            return False  # e.g. ECONNREFUSED reported on a udpout socket: nothing to read
        if self.kind == "udpin" and not ipaddress.ip_address(src[0]).is_loopback:
            return True   # read and ignored
        mav = self.mav
        mav.buf.extend(data)
        mav.total_bytes_received += len(data)
        self._rx_src = src
        self._rx_taken = 0
        return True

    def _reset_parser(self) -> None:
        mav = self.mav
        mav.buf = bytearray()
        mav.buf_index = 0
        mav.expected_length = mavlink.HEADER_LEN_V1 + 2

    def _receive(self, snapshot) -> None:
        """At most _MAX_RX_PACKETS packets and the wall-time budget per pass (module doc)."""
        mav = self.mav
        budget = self.budget
        if budget is not None:
            budget.restart()
        handled = 0
        while True:
            if handled >= _MAX_RX_PACKETS or (budget is not None and handled and budget.expired()):
                if mav.buf_len() > 0 or handled >= _MAX_RX_PACKETS:
                    self.counters["rx_budget_passes"] += 1
                if mav.buf_len() > 0:
                    self.counters["rx_deferred"] += 1
                return
            if mav.buf_len() == 0:
                if not self._recv_datagram():
                    return
                if mav.buf_len() == 0:
                    continue
            if self._rx_taken >= _MAX_DATAGRAM_PACKETS:
                self.counters["rx_excess_dropped"] += max(1, self._count_packets())
                self._reset_parser()
                continue
            try:
                msg = mav.parse_char(b"")
            except Exception:  # pymavlink raises on some malformed input even when robust
                msg = None
                self.counters["rx_malformed"] += 1
                self._reset_parser()
                continue
            if msg is None:
                if mav.buf_len() > 0:  # a datagram carries whole packets: a tail is garbage
                    self.counters["rx_malformed"] += 1
                    self._reset_parser()
                continue
            handled += 1
            self._rx_taken += 1
            if msg.get_type() == "BAD_DATA":
                if "signature" in str(getattr(msg, "reason", "")):
                    pass  # counted in _allow_unsigned / as refused
                else:
                    self.counters["rx_malformed"] += 1
                continue
            if self.tlog is not None:
                self.tlog.write(self._now_us, bytes(msg.get_msgbuf()))
            self.counters["rx_packets"] += 1
            if self.kind == "udpin" and msg.get_srcSystem() != self.sysid:
                self.peer = self._rx_src
            self._handle(msg, snapshot)

    def _count_packets(self) -> int:
        """Packets left in the parser's buffer, counted by their headers only (no decoding)."""
        mav = self.mav
        buf = mav.buf
        i = mav.buf_index
        end = len(buf)
        n = 0
        while i + 3 <= end and n < 4096:
            magic = buf[i]
            if magic == mavlink.PROTOCOL_MARKER_V2:
                size = mavlink.HEADER_LEN_V2 + 2 + buf[i + 1] + (13 if buf[i + 2] & 1 else 0)
            elif magic == mavlink.PROTOCOL_MARKER_V1:
                size = mavlink.HEADER_LEN_V1 + 2 + buf[i + 1]
            else:
                break
            i += size
            n += 1
        return n

    def _foreign(self, msg) -> bool:
        """Addressed to another system/component, or from a system that is not our ground station."""
        src = msg.get_srcSystem()
        tsys = getattr(msg, "target_system", 0)
        tcomp = getattr(msg, "target_component", 0)
        if src == self.sysid or (tsys not in (0, self.sysid)) or (tcomp not in (0, mavlink.MAV_COMP_ID_AUTOPILOT1)) \
                or (self._gcs != 0 and src != self._gcs):
            self.counters["rx_foreign"] += 1
            return True
        return False

    def _handle(self, msg, snapshot) -> None:
        t = msg.get_type()
        if t == "PARAM_REQUEST_LIST":
            if not self._foreign(msg):
                self._param_cursor = 0
        elif t == "PARAM_REQUEST_READ":
            if not self._foreign(msg):
                self._param_read(msg)
        elif t == "PARAM_SET":
            if not self._foreign(msg):
                self._param_set(msg)
        elif t == "COMMAND_LONG":
            if not self._foreign(msg):
                self._command(msg, snapshot)
        # HEARTBEAT and anything else from the ground station: nothing to do

    # -- parameter protocol -------------------------------------------------------------------------
    def _param_value(self, i: int):
        d = PARAMS[i]
        v = self.store.values[i]
        ptype = mavlink.MAV_PARAM_TYPE_REAL32 if d.ptype == FLOAT else mavlink.MAV_PARAM_TYPE_INT32
        return self.mav.param_value_encode(d.name.encode("ascii"), float(v), ptype, COUNT, i)

    @staticmethod
    def _name(raw) -> str:
        if isinstance(raw, bytes):
            raw = raw.decode("ascii", "replace")
        return raw.split("\0", 1)[0]

    def _param_read(self, msg) -> None:
        if msg.param_index >= 0:
            if msg.param_index < COUNT:
                self._reply(self._param_value(msg.param_index))
            else:
                self.refusal_text(mavlink.MAV_SEVERITY_WARNING, f"param index {msg.param_index} out of range")
            return
        name = self._name(msg.param_id)
        i = INDEX.get(name)
        if i is None:
            self.refusal_text(mavlink.MAV_SEVERITY_WARNING, f"unknown param {name[:16]}")
        else:
            self._reply(self._param_value(i))

    def _param_set(self, msg) -> None:
        name = self._name(msg.param_id)
        i = INDEX.get(name)
        if i is None:
            self.counters["param_set_refused"] += 1
            self.refusal_text(mavlink.MAV_SEVERITY_WARNING, f"PARAM_SET refused: unknown {name[:16]}")
            return
        d = PARAMS[i]
        want = mavlink.MAV_PARAM_TYPE_REAL32 if d.ptype == FLOAT else mavlink.MAV_PARAM_TYPE_INT32
        # the parameter's own type decides; REAL32 is also taken for an int parameter (the
        # MAVLink default of clients that do not track types) when the value is integral
        if msg.param_type != want and msg.param_type != mavlink.MAV_PARAM_TYPE_REAL32:
            ok, reason = False, f"{name} type must be {'REAL32' if want == mavlink.MAV_PARAM_TYPE_REAL32 else 'INT32'}"
        else:
            ok, reason = self.store.set(i, float(msg.param_value))
        if ok:
            self.counters["param_set_accepted"] += 1
            kind = mapping.live_kind(d)
            v = self.store.values[i]
            if kind == "command" and self.post_command is not None:
                code = gov.CMD_ALGORITHM_POSITIONAL + int(v) if name == "GOV_ALGO" else \
                    (gov.CMD_ADAPTIVE_ON if v else gov.CMD_ADAPTIVE_OFF)
                if not self.post_command(code, 0.0):
                    self.statustext(mavlink.MAV_SEVERITY_WARNING, f"{name} saved; mailbox full, next boot")
            elif kind == "boot":
                self.statustext(mavlink.MAV_SEVERITY_NOTICE, f"{name} saved, applies at next boot")
        else:
            self.counters["param_set_refused"] += 1
            self.refusal_text(mavlink.MAV_SEVERITY_WARNING, f"{reason}"[:50])
        self._reply(self._param_value(i))   # new value, or the old one echoed

    # -- commands ---------------------------------------------------------------------------------------
    def _command(self, msg, snapshot) -> None:
        cmd = msg.command
        mode = snapshot.outputs.mode if snapshot is not None else modes.MODE_STOPPED
        result, code, value = self._decide(cmd, msg, mode)
        if result == mavlink.MAV_RESULT_ACCEPTED and code:
            ok = True
            for c, v in code:
                if self.post_command is None or not self.post_command(c, v):
                    ok = False
            if not ok:
                result = mavlink.MAV_RESULT_TEMPORARILY_REJECTED
                value = "command mailbox full"
        if result == mavlink.MAV_RESULT_ACCEPTED:
            self.counters["commands_accepted"] += 1
        else:
            self.counters["commands_refused"] += 1
            if value:
                self.refusal_text(mavlink.MAV_SEVERITY_WARNING, f"cmd {cmd} refused: {value}"[:50])
        self._reply(self.mav.command_ack_encode(cmd, result, 0, 0, msg.get_srcSystem(), msg.get_srcComponent()))

    def _decide(self, cmd: int, msg, mode: int):
        """-> (MAV_RESULT, [(mailbox code, value)...], reason)."""
        A, DENIED, TEMP = mavlink.MAV_RESULT_ACCEPTED, mavlink.MAV_RESULT_DENIED, mavlink.MAV_RESULT_TEMPORARILY_REJECTED
        p1, p2 = msg.param1, msg.param2
        mode_name = modes.MODE_NAMES[mode] if 0 <= mode < len(modes.MODE_NAMES) else str(mode)
        if cmd == mavlink.MAV_CMD_USER_1:
            code = UNIT_COMMANDS.get(int(p1)) if p1 == p1 and float(p1).is_integer() else None
            if code is None:
                return DENIED, None, f"unit command {p1!r} unknown"
            if code == gov.CMD_START and mode != modes.MODE_STOPPED:
                return TEMP, None, f"start only when stopped ({mode_name})"
            if code == gov.CMD_STOP and mode not in _RUNNING:
                return TEMP, None, f"nothing to stop ({mode_name})"
            if code == gov.CMD_IDENT_START and mode not in _REGULATED:
                return TEMP, None, f"ident test: no load or grid only ({mode_name})"
            if code == gov.CMD_ESTOP_RESET and mode != modes.MODE_EMERGENCY_STOP:
                return TEMP, None, f"no e-stop to reset ({mode_name})"
            return A, [(code, 0.0)], ""
        if cmd == mavlink.MAV_CMD_DO_FLIGHTTERMINATION:
            if p1 == 1.0:          # exactly 1 (docs/MAVLINK.md): anything else is refused
                return A, [(gov.CMD_ESTOP, 0.0)], ""
            return DENIED, None, "param1 must be 1"
        if cmd == mavlink.MAV_CMD_USER_2:
            if p1 not in (1.0, 2.0, 3.0):
                return DENIED, None, "control mode must be 1, 2 or 3"
            if mode not in _GRID_MODES:
                return TEMP, None, f"breaker open ({mode_name})"
            return A, [(gov.CMD_CONTROL_OPENING + int(p1) - 1, 0.0)], ""
        if cmd == mavlink.MAV_CMD_USER_3:
            posts = []
            if p1 == p1:   # not NaN
                if not (math.isfinite(p1) and 0.0 <= p1 <= 1.5):
                    return DENIED, None, "power set point outside 0..1.5 pu"
                if mode not in _GRID_MODES:
                    return TEMP, None, f"power set point: breaker open ({mode_name})"
                posts.append((CMD_POWER_SETPOINT, float(p1)))
            if p2 == p2 and p2 != 0.0:   # NaN or 0 (never a valid X0): unchanged
                if not (math.isfinite(p2) and 0.8 <= p2 <= 1.2):
                    return DENIED, None, "frequency set point outside 0.8..1.2 pu"
                posts.append((CMD_FREQ_SETPOINT, float(p2)))
            if not posts:
                return DENIED, None, "no set point given"
            return A, posts, ""
        if cmd == mavlink.MAV_CMD_USER_4:
            if p1 not in (0.0, 1.0, 2.0, 3.0):
                return DENIED, None, "algorithm must be 0..3"
            if mode == modes.MODE_EMERGENCY_STOP:
                return TEMP, None, "not during emergency stop"
            return A, [(gov.CMD_ALGORITHM_POSITIONAL + int(p1), 0.0)], ""
        if cmd == mavlink.MAV_CMD_USER_5:
            if p1 not in (0.0, 1.0):
                return DENIED, None, "adaptive must be 0 or 1"
            return A, [(gov.CMD_ADAPTIVE_ON if p1 == 1.0 else gov.CMD_ADAPTIVE_OFF, 0.0)], ""
        if cmd == mavlink.MAV_CMD_PREFLIGHT_STORAGE:
            if p1 == 1.0:
                # coalesced by the store: at most one write per interval, none of an identical image
                done = self.store.request_save(self._now_us * 1e-6, acknowledge=True)
                self.counters["eeprom_save_requests"] = self.store.save_requests
                self.counters["eeprom_saves_coalesced"] = self.store.saves_coalesced
                return (mavlink.MAV_RESULT_FAILED, None, "EEPROM write failed") if done == SAVE_FAILED else \
                    (A, None, "")
            if p1 == 2.0:
                if mode != modes.MODE_STOPPED:
                    return TEMP, None, f"wipe only when stopped ({mode_name})"
                self.store.wipe()
                return A, None, ""
            return DENIED, None, "storage param1 must be 1 or 2"
        if cmd == mavlink.MAV_CMD_REQUEST_MESSAGE:
            if p1 == mavlink.MAVLINK_MSG_ID_HEARTBEAT:
                self._next_hb = 0.0
                return A, None, ""
            if p1 == mavlink.MAVLINK_MSG_ID_SYSTEM_TIME:
                self._next_hb = 0.0
                return A, None, ""
            return mavlink.MAV_RESULT_UNSUPPORTED, None, "message not available"
        return mavlink.MAV_RESULT_UNSUPPORTED, None, ""

    # -- periodic --------------------------------------------------------------------------------------------
    def _heartbeat(self, snapshot):
        if snapshot is None:
            status, mode, faults = mavlink.MAV_STATE_BOOT, 0, 0
        else:
            mode = snapshot.outputs.mode
            faults = snapshot.outputs.faults
            fw = snapshot.faults
            if mode == modes.MODE_EMERGENCY_STOP or fw & hal_faults.ESD_LATCHED or snapshot.outputs.emergency_shutdown:
                status = mavlink.MAV_STATE_EMERGENCY
            elif faults & gov.GOVERNOR_FAULT_MASK or snapshot.outputs.governor_fault or fw & hal_faults.LATCHED:
                status = mavlink.MAV_STATE_CRITICAL
            elif mode == modes.MODE_STOPPED:
                status = mavlink.MAV_STATE_STANDBY
            else:
                status = mavlink.MAV_STATE_ACTIVE
        base = mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
        if mode not in (modes.MODE_STOPPED, modes.MODE_EMERGENCY_STOP):
            base |= mavlink.MAV_MODE_FLAG_SAFETY_ARMED
        if snapshot is not None and snapshot.outputs.ident_test:
            base |= mavlink.MAV_MODE_FLAG_TEST_ENABLED    # identification test (PRBS) running
        return self.mav.heartbeat_encode(mavlink.MAV_TYPE_GENERIC, mavlink.MAV_AUTOPILOT_GENERIC, base, mode, status)

    def _telemetry(self, now: float, s: LinkSnapshot) -> None:
        i, o = s.inputs, s.outputs
        v = self._dfa
        v[0], v[1], v[2], v[3] = o.speed, i.grid_freq, i.gate, o.gate_cmd
        v[4], v[5], v[6], v[7] = i.blade, o.blade_cmd, i.power, i.head
        v[8], v[9], v[10], v[11] = o.error, float(o.mode), float(o.faults), float(s.faults)
        v[12], v[13], v[14], v[15] = o.freq_setpoint, o.power_setpoint, o.opening_limit, o.kp
        v[16], v[17], v[18] = o.ti, o.td, float(s.k)
        rx_drop, tx_drop = self.dropped()
        v[19], v[20] = float(rx_drop), float(tx_drop)
        for n in range(len(DFA_FIELDS)):
            x = v[n]
            if x != x or x in (math.inf, -math.inf):
                v[n] = 0.0 if x != x else (3.0e38 if x > 0 else -3.0e38)
        t_ms = (self._now_us // 1000) & 0xFFFFFFFF
        if self._fmt in (1, 2):
            self._send(self.mav.debug_float_array_encode(self._now_us, b"gov", DFA_ARRAY_ID, v))
        if self._fmt in (0, 2):
            for n, name in enumerate(self._nvf_names):
                if not self._send(self.mav.named_value_float_encode(t_ms, name, v[n])):
                    break

    def _drain_store_messages(self) -> None:
        msgs = self.store.messages
        while msgs:
            sev, text = msgs.popleft()
            self.statustext(sev, text)

    def _watch(self, s: LinkSnapshot) -> None:
        o = s.outputs
        if o.mode != self._last_mode:
            if 0 <= o.mode < len(modes.MODE_NAMES):
                self.statustext(mavlink.MAV_SEVERITY_INFO, f"mode {modes.MODE_NAMES[o.mode].upper()}")
            self._last_mode = o.mode
        ev = o.events
        if ev:
            for bit, sev, text in EVENT_TEXT:
                if ev & bit:
                    self.statustext(sev, text)
        for names, faults, last, attr in ((FAULT_NAMES, o.faults, self._last_faults, "_last_faults"),
                                          (FW_FAULT_NAMES, s.faults, self._last_fw_faults, "_last_fw_faults")):
            changed = faults ^ last
            if changed:
                for bit, name in names.items():
                    if changed & bit:
                        if faults & bit:
                            self.statustext(mavlink.MAV_SEVERITY_ERROR, f"FAULT {name}")
                        else:
                            self.statustext(mavlink.MAV_SEVERITY_NOTICE, f"fault cleared {name}")
                setattr(self, attr, faults)
