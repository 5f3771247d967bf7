"""A hostile-but-loopback ground station for the MAVLink flood tests, run as a SEPARATE process.

    python tests/support/mavlink_flood_gcs.py PORT KIND [--delay S] [--seconds S] [--bursts N]
                                              [--datagrams N] [--listen S]

Sends to the firmware's ``udpin:127.0.0.1:PORT`` datagrams that each pack as many MAVLink 2
packets as fit (~195 of a short message), from one socket, and reads everything the firmware
sends back on that same socket (it answers the last station that spoke). KIND:

* ``read``: PARAM_REQUEST_READ by index (each one a valid request: a PARAM_VALUE reply);
* ``mixed``: half valid reads, half reads of unknown names (each one a refusal text);
* ``storage``: COMMAND_LONG MAV_CMD_PREFLIGHT_STORAGE param1 = 1 (EEPROM write now).

``--bursts N --datagrams D``: N bursts of D datagrams (0 bursts = flood for ``--seconds``).
Prints one JSON document: what was sent and what came back (per message type, the
STATUSTEXTs, the arrival times of the ``speed`` NAMED_VALUE_FLOAT).
"""
from __future__ import annotations

import argparse
import json
import os
import socket
import threading
import time

os.environ["MAVLINK20"] = "1"
from pymavlink.dialects.v20 import common as mavlink  # noqa: E402

DATAGRAM = 4096   # what the firmware reads in one recvfrom()


def packed(kind: str, mav, n: int) -> bytes:
    out = bytearray()
    i = 0
    while len(out) < DATAGRAM - 64:
        if kind == "storage":
            msg = mav.command_long_encode(1, 1, mavlink.MAV_CMD_PREFLIGHT_STORAGE, 0, 1, 0, 0, 0, 0, 0, 0)
        elif kind == "mixed" and i % 2:
            msg = mav.param_request_read_encode(1, 1, b"NO_SUCH_%d" % (n + i), -1)
        else:
            msg = mav.param_request_read_encode(1, 1, b"", (n + i) % 40)
        out += msg.pack(mav)
        i += 1
    return bytes(out), i


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("port", type=int)
    ap.add_argument("kind", choices=("read", "mixed", "storage"))
    ap.add_argument("--delay", type=float, default=0.0)
    ap.add_argument("--seconds", type=float, default=2.0)
    ap.add_argument("--bursts", type=int, default=0)
    ap.add_argument("--datagrams", type=int, default=32)
    ap.add_argument("--listen", type=float, default=1.0, help="s to keep listening after the flood")
    a = ap.parse_args()
    mav = mavlink.MAVLink(None, srcSystem=255, srcComponent=190)
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.bind(("127.0.0.1", 0))
    sock.settimeout(0.05)
    dest = ("127.0.0.1", a.port)
    rx = mavlink.MAVLink(None, srcSystem=255, srcComponent=190)
    rx.robust_parsing = True
    seen: dict[str, int] = {}
    texts: list[list] = []
    speed_at: list[float] = []
    stop = threading.Event()
    t0 = time.monotonic()

    def listen():
        while not stop.is_set():
            try:
                data = sock.recv(65536)
            except (socket.timeout, OSError):
                continue
            for m in rx.parse_buffer(data) or []:
                t = m.get_type()
                seen[t] = seen.get(t, 0) + 1
                if t == "STATUSTEXT":
                    texts.append([round(time.monotonic() - t0, 3), m.text])
                elif t == "NAMED_VALUE_FLOAT" and m.name == "speed":
                    speed_at.append(round(time.monotonic() - t0, 3))
    th = threading.Thread(target=listen, daemon=True)
    th.start()
    # say hello first, so the firmware knows where to send before the flood starts
    sock.sendto(mav.heartbeat_encode(mavlink.MAV_TYPE_GCS, mavlink.MAV_AUTOPILOT_INVALID, 0, 0, 0).pack(mav), dest)
    time.sleep(a.delay)
    sent = [0, 0]      # datagrams, packets

    def send_one() -> None:
        """One flood datagram; a refused send (full socket buffer) is not counted."""
        buf, n = packed(a.kind, mav, sent[1])
        try:
            sock.sendto(buf, dest)
        except OSError:
            return
        sent[0] += 1
        sent[1] += n

    flood_from = time.monotonic() - t0
    if a.bursts:
        for _ in range(a.bursts):
            for _d in range(a.datagrams):
                send_one()
            time.sleep(0.02)
    else:
        end = time.monotonic() + a.seconds
        while time.monotonic() < end:
            send_one()
            # keep the firmware's peer address on us: a heartbeat now and then
            if sent[0] % 16 == 0:
                sock.sendto(mav.heartbeat_encode(mavlink.MAV_TYPE_GCS, mavlink.MAV_AUTOPILOT_INVALID,
                                                 0, 0, 0).pack(mav), dest)
            time.sleep(0.001)
    flood_to = time.monotonic() - t0
    time.sleep(a.listen)
    stop.set()
    th.join(1)
    print(json.dumps({"datagrams": sent[0], "packets": sent[1], "flood": [flood_from, flood_to],
                      "seen": seen, "texts": texts, "speed_at": speed_at}))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
