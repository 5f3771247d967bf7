"""MAVLink transport of the firmware's link: the ``--mavlink`` URL, the non-blocking UDP socket,
MAVLink 2 signing, the tlog of both directions, and the bounded work of one pass in packets and
wall time (docs/MAVLINK.md, "Endpoint" and "Signing").

The URL parser is a deliberate twin of ``hil/mavlink_relay.py``'s ``parse_endpoint`` (firmware and
plant never import each other); tests/test_mavlink_url_contract.py pins both to the same cases.

Bounded receive (issue 17): the budget counts *packets*, not datagrams (one datagram can carry
~195 short packets): ``MAX_RX_PACKETS`` per pass and at most ``MAX_DATAGRAM_PACKETS`` of one
datagram (the rest of it is dropped, ``rx_excess_dropped``), and a wall-time budget (a kernel
SoftTimer, restarted every pass); what is left of a datagram at the end of a pass waits in the
parser for the next pass, the rest waits in the socket, whose own overflow the kernel counts
(``rx_overflow``, SO_RXQ_OVFL). The only wall-clock use is the signing timestamp base, which the
signing protocol defines as real time (``wall_epoch``).
"""

from __future__ import annotations

import errno
import hashlib
import hmac
import ipaddress
import os
import socket

os.environ.setdefault("MAVLINK20", "1")
from pymavlink.dialects.v20 import common as mavlink  # noqa: E402  (after MAVLINK20)

from governor_fw.telemetry.tlog import TlogWriter  # noqa: E402

__all__ = ["UdpTransport", "SigningMAVLink", "parse_url", "load_key", "RX_BUDGET_S", "MAX_TX_PACKETS"]

MAX_RX_PACKETS = 32        # packets handled per pass (a datagram may carry ~195)
MAX_DATAGRAM_PACKETS = 32  # packets taken from one datagram; the rest is dropped and counted
RX_BUDGET_S = 0.002        # wall time for the receive part of one pass (kernel timer)
MAX_TX_PACKETS = 48        # per pass (status, heartbeat, telemetry, replies, refusals, params)
_RX_BUFSIZE = 4096         # one datagram
_SO_RXQ_OVFL = getattr(socket, "SO_RXQ_OVFL", 40)   # Linux: datagrams the socket dropped, per recvmsg
_SIGNING_EPOCH = 1420070400   # 2015-01-01, the origin of signing timestamps (units of 10 us)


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


class SigningMAVLink(mavlink.MAVLink):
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


class UdpTransport:
    """The socket, the MAVLink encoder/parser ``mav`` and the tlog; pymavlink writes through
    :meth:`write`. Per pass (:meth:`begin_pass`): at most ``MAX_TX_PACKETS`` sent (:meth:`send`),
    packets received one by one (:meth:`next_message`) within the receive budgets."""

    __slots__ = ("kind", "addr", "sock", "peer", "mav", "sysid", "signing", "tlog", "counters", "budget",
                 "now_us", "_tx_budget", "_handled", "_rx_src", "_rx_taken", "_anc_size")

    def __init__(self, url: str, *, sysid: int, counters: dict, key_path: str | None = None,
                 wall_epoch: float | None = None, tlog_path: str | None = None, tlog_epoch: float = 0.0,
                 budget=None) -> None:
        """``budget``: kernel SoftTimer (restart()/expired()) or None: packets only;
        ``tlog_epoch``: Unix s of firmware time 0 in the tlog stamps."""
        self.kind, host, port = parse_url(url)
        self.sysid = sysid
        self.counters = counters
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
        self.mav = SigningMAVLink(self, srcSystem=sysid, srcComponent=mavlink.MAV_COMP_ID_AUTOPILOT1)
        self.mav.robust_parsing = True
        if key is not None:
            if wall_epoch is None:
                import time  # signing timestamps are real time by protocol (10 us since 2015-01-01)
                wall_epoch = time.time()
            self.mav.signing.secret_key = key
            self.mav.signing.link_id = 0
            self.mav.signing.timestamp = int((wall_epoch - _SIGNING_EPOCH) * 100000)
            self.mav.signing.sign_outgoing = True
            self.mav.signing.allow_unsigned_callback = self._allow_unsigned
        self.tlog = TlogWriter(tlog_path, epoch_us=int(round(tlog_epoch * 1e6))) if tlog_path else None
        self.budget = budget
        self.now_us = 0               # firmware time of this pass (us): tlog stamps
        self._tx_budget = 0
        self._handled = 0             # packets handled this pass
        self._rx_src = None           # source of the datagram being parsed
        self._rx_taken = 0            # packets taken from it so far

    def _allow_unsigned(self, _mav, msg_id: int) -> bool:
        if msg_id in (mavlink.MAVLINK_MSG_ID_PARAM_SET, mavlink.MAVLINK_MSG_ID_COMMAND_LONG,
                      mavlink.MAVLINK_MSG_ID_COMMAND_INT):
            self.counters["rx_unsigned_refused"] += 1
            return False
        return True

    def begin_pass(self, now_us: int) -> None:
        """A new pass at firmware time ``now_us``: fresh transmit and receive budgets."""
        self.now_us = now_us
        self._tx_budget = MAX_TX_PACKETS
        self._handled = 0
        if self.budget is not None:
            self.budget.restart()

    def tx_room(self) -> bool:
        """Budget left for another packet in this pass."""
        return self._tx_budget > 0

    # -- transmit -----------------------------------------------------------------------------
    def send(self, msg) -> bool:
        """Encode and send ``msg`` within the pass's budget; False (counted) when over it."""
        if self._tx_budget <= 0:
            self.counters["tx_dropped"] += 1
            return False
        self._tx_budget -= 1
        self.mav.send(msg)
        return True

    def write(self, buf: bytes) -> None:
        """pymavlink's sink: tlog, then a non-blocking sendto; a refused send is dropped and counted."""
        if self.tlog is not None:
            self.tlog.write(self.now_us, buf)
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

    # -- receive ------------------------------------------------------------------------------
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

    def next_message(self):
        """The next valid packet of this pass (logged to the tlog), or None when the socket is
        empty or a budget is used up (module doc)."""
        mav = self.mav
        budget = self.budget
        c = self.counters
        while True:
            if self._handled >= MAX_RX_PACKETS or (budget is not None and self._handled and budget.expired()):
                if mav.buf_len() > 0 or self._handled >= MAX_RX_PACKETS:
                    c["rx_budget_passes"] += 1
                if mav.buf_len() > 0:
                    c["rx_deferred"] += 1
                return None
            if mav.buf_len() == 0:
                if not self._recv_datagram():
                    return None
                if mav.buf_len() == 0:
                    continue
            if self._rx_taken >= MAX_DATAGRAM_PACKETS:
                c["rx_excess_dropped"] += max(1, self._count_packets())
                self._reset_parser()
                continue
            try:
                msg = mav.parse_char(b"")
            except Exception:  # pymavlink raises on some malformed input even when robust
                c["rx_malformed"] += 1
                self._reset_parser()
                continue
            if msg is None:
                if mav.buf_len() > 0:  # a datagram carries whole packets: a tail is garbage
                    c["rx_malformed"] += 1
                    self._reset_parser()
                continue
            self._handled += 1
            self._rx_taken += 1
            if msg.get_type() == "BAD_DATA":
                if "signature" not in str(getattr(msg, "reason", "")):
                    c["rx_malformed"] += 1   # a bad signature is counted as refused (_allow_unsigned)
                continue
            if self.tlog is not None:
                self.tlog.write(self.now_us, bytes(msg.get_msgbuf()))
            c["rx_packets"] += 1
            if self.kind == "udpin" and msg.get_srcSystem() != self.sysid:
                self.peer = self._rx_src
            return msg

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

    def flush(self) -> None:
        """End of a pass: the tlog to disk."""
        if self.tlog is not None:
            self.tlog.flush()

    def close(self) -> None:
        if self.tlog is not None:
            self.tlog.close()
        self.sock.close()
