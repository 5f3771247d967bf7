"""Relay the firmware's MAVLink UDP link out of its private network namespace to the host loopback.

When the bus is ``udp_multicast`` the firmware runs inside a loopback-only
namespace (hil/netns.py), and its ``udpout:127.0.0.1:14550`` reaches only
that namespace's own ``lo``.  The relay owns two loopback-only UDP sockets in
one process: the *inner* one is created inside the namespace (the thread
enters it with ``setns`` just for the ``socket()/bind()`` and returns) and
bound to 127.0.0.1:INNER_PORT where the firmware sends; the *outer* one lives
in the host namespace and talks to the ground station on the host loopback,
exactly as the firmware would (``udpout``: send to GCS_HOST:GCS_PORT from an
ephemeral port; or ``udpin``: listen on a host port, answer the last sender).
Several ``--gcs`` endpoints may be given (e.g. the bench's own ground link and a
MAVProxy): the firmware's datagrams go to all of them and whatever any of them
sends goes to the firmware.  Datagrams are copied unchanged both ways
(MAVLink signing stays end to end).
No address outside 127.0.0.0/8 is ever used.

    python -m hil.mavlink_relay --netns NAME [--inner-port 14550] [--gcs udpout:127.0.0.1:14550 ...]

    from hil.mavlink_relay import MavlinkRelay
    relay = MavlinkRelay(ns.name, inner_port=14550, gcs="udpout:127.0.0.1:14550").start()
    ... relay.counters ... relay.stop()

``--netns`` takes an ``ip netns`` name (``/run/netns/NAME``) or a path to a
namespace file (``/proc/PID/ns/net``).
"""
from __future__ import annotations

import argparse
import ctypes
import ipaddress
import os
import selectors
import signal
import socket
import sys
import threading

__all__ = ["MavlinkRelay", "parse_endpoint", "main"]

_CLONE_NEWNET = 0x40000000


def parse_endpoint(spec: str) -> tuple[str, str, int]:
    """``udpout:127.0.0.1:14550`` / ``udpin:127.0.0.1:14551`` -> (kind, host, port); loopback only."""
    try:
        kind, host, port_text = spec.split(":")
        port = int(port_text)
    except ValueError:
        raise ValueError(f"{spec!r}: expected udpout:HOST:PORT or udpin:HOST:PORT") from None
    if kind not in ("udpout", "udpin"):
        raise ValueError(f"{spec!r}: kind must be udpout or udpin")
    try:
        ok = ipaddress.IPv4Address(host).is_loopback
    except ValueError:
        ok = False
    if not ok:
        raise ValueError(f"{spec!r}: host must be an IPv4 loopback address (127.x.x.x)")
    if not 0 < port < 65536:
        raise ValueError(f"{spec!r}: port must be 1..65535")
    return kind, host, port


RECEIVE_BUFFER = 4 << 20   # bytes: a lockstep firmware sends telemetry tens of times faster than
                           # real time; a reader descheduled for a moment must not lose an answer


def enlarge_receive_buffer(sock: socket.socket, size: int = RECEIVE_BUFFER) -> int:
    """Give a UDP socket a receive buffer of ``size`` bytes (beyond net.core.rmem_max where this
    process may: SO_RCVBUFFORCE); returns the size the kernel granted (it doubles for bookkeeping)."""
    try:
        sock.setsockopt(socket.SOL_SOCKET, getattr(socket, "SO_RCVBUFFORCE", 33), size)
    except OSError:
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, size)   # capped at rmem_max
    return sock.getsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF)


def _ns_path(netns: str) -> str:
    return netns if "/" in netns else f"/run/netns/{netns}"


def _socket_in_namespace(netns: str, host: str, port: int) -> socket.socket:
    """A UDP socket created and bound inside ``netns`` (the calling thread returns to its own)."""
    libc = ctypes.CDLL(None, use_errno=True)
    own = os.open(f"/proc/self/task/{threading.get_native_id()}/ns/net", os.O_RDONLY)
    try:
        target = os.open(_ns_path(netns), os.O_RDONLY)
    except OSError:
        os.close(own)
        raise
    try:
        if libc.setns(target, _CLONE_NEWNET) != 0:
            err = ctypes.get_errno()
            raise OSError(err, f"setns into {netns}: {os.strerror(err)}")
        try:
            s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
            try:
                s.bind((host, port))
            except OSError:
                s.close()
                raise
        finally:
            if libc.setns(own, _CLONE_NEWNET) != 0:
                err = ctypes.get_errno()
                raise OSError(err, f"setns back from {netns}: {os.strerror(err)}")
    finally:
        os.close(own)
        os.close(target)
    s.setblocking(False)
    return s


class MavlinkRelay:
    """Copy datagrams between a namespace-side and a host-side loopback UDP socket."""

    def __init__(self, netns: str, inner_port: int = 14550, gcs="udpout:127.0.0.1:14550",
                 inner_host: str = "127.0.0.1", host_sockets: dict[str, int] | None = None) -> None:
        """``host_sockets``: endpoint spec -> file descriptor of a UDP socket made (and, for
        udpin, bound) in the host namespace by a parent process, for a relay that itself runs
        inside an unprivileged user namespace, where it can neither setns nor reach the host
        loopback (hil.netns.run_in_user_namespace)."""
        parse_endpoint(f"udpout:{inner_host}:{inner_port}")
        specs = [gcs] if isinstance(gcs, str) else list(gcs)
        if not specs:
            raise ValueError("at least one ground-station endpoint is needed")
        # one host-side socket per ground station: the firmware's datagrams go to all of them,
        # whatever any of them sends goes to the firmware
        self.outers: list[list] = []   # [socket, kind, address or None]
        for spec in specs:
            kind, host, port = parse_endpoint(spec)
            addr = None if kind == "udpin" else (host, port)
            fd = (host_sockets or {}).get(spec)
            if fd is not None:
                s = socket.socket(fileno=fd)      # already bound in the host namespace
            else:
                s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
                s.bind((host, port) if kind == "udpin" else (host, 0))
            s.setblocking(False)
            enlarge_receive_buffer(s)
            self.outers.append([s, kind, addr])
        self.inner = _socket_in_namespace(netns, inner_host, int(inner_port))
        enlarge_receive_buffer(self.inner)
        self.fw_addr = None
        self.counters = {"to_gcs": 0, "to_firmware": 0, "dropped": 0}
        self._stop = threading.Event()
        self._wake_r, self._wake_w = socket.socketpair()
        self._thread: threading.Thread | None = None

    def _send(self, sock: socket.socket, data: bytes, addr) -> bool:
        if addr is None:
            self.counters["dropped"] += 1
            return False
        try:
            sock.sendto(data, addr)
            return True
        except OSError:  # no listener yet, buffer full: a datagram link drops
            self.counters["dropped"] += 1
            return False

    def run(self) -> None:
        sel = selectors.DefaultSelector()
        sel.register(self.inner, selectors.EVENT_READ, None)
        for entry in self.outers:
            sel.register(entry[0], selectors.EVENT_READ, entry)
        sel.register(self._wake_r, selectors.EVENT_READ, "wake")
        try:
            while not self._stop.is_set():
                for key, _ in sel.select(timeout=0.5):
                    if key.data == "wake":
                        return
                    sock = key.fileobj
                    for _ in range(64):
                        try:
                            data, src = sock.recvfrom(65535)
                        except (BlockingIOError, InterruptedError):
                            break
                        except OSError:   # e.g. ECONNREFUSED after an ICMP: the datagram is gone
                            break
                        if not ipaddress.IPv4Address(src[0]).is_loopback:
                            self.counters["dropped"] += 1
                            continue
                        if key.data is None:           # from the firmware
                            self.fw_addr = src
                            for out, _kind, addr in self.outers:
                                if self._send(out, data, addr):
                                    self.counters["to_gcs"] += 1
                        else:                          # from a ground station
                            if key.data[1] == "udpin":
                                key.data[2] = src
                            if self._send(self.inner, data, self.fw_addr):
                                self.counters["to_firmware"] += 1
        finally:
            sel.close()

    def start(self) -> "MavlinkRelay":
        self._thread = threading.Thread(target=self.run, name="mavlink-relay", daemon=True)
        self._thread.start()
        return self

    def stop(self) -> None:
        self._stop.set()
        try:
            self._wake_w.send(b"x")
        except OSError:
            pass
        if self._thread is not None:
            self._thread.join(timeout=2.0)
        for s in [self.inner, self._wake_r, self._wake_w] + [e[0] for e in self.outers]:
            s.close()


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m hil.mavlink_relay", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--netns", required=True, help="namespace name (ip netns) or /proc/PID/ns/net")
    ap.add_argument("--inner-port", type=int, default=14550,
                    help="port on the namespace's 127.0.0.1 the firmware sends to (its --mavlink udpout port)")
    ap.add_argument("--gcs", action="append",
                    help="host side, repeatable: udpout:127.0.0.1:PORT (a ground station listens there; "
                         "default udpout:127.0.0.1:14550) or udpin:127.0.0.1:PORT")
    args = ap.parse_args(argv)
    try:
        relay = MavlinkRelay(args.netns, args.inner_port, args.gcs or ["udpout:127.0.0.1:14550"])
    except (ValueError, OSError) as exc:
        print(f"mavlink_relay: {exc}", file=sys.stderr)
        return 2
    signal.signal(signal.SIGTERM, lambda *_: relay._stop.set() or relay._wake_w.send(b"x"))
    print(f"mavlink_relay: {args.netns} 127.0.0.1:{args.inner_port} <-> {', '.join(args.gcs or ['udpout:127.0.0.1:14550'])}",
          file=sys.stderr, flush=True)
    try:
        relay.run()
    except KeyboardInterrupt:
        pass
    finally:
        c = relay.counters
        relay.stop()
        print(f"mavlink_relay: {c['to_gcs']} to the ground station, {c['to_firmware']} to the firmware, "
              f"{c['dropped']} dropped", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
