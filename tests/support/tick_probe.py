"""Per-tick wall-time probe of one lockstep process (benchmarks/bench_loop_profile.py).

    python tests/support/tick_probe.py OUT.npz fw|node ARGV...

Runs ``governor-fw ARGV`` or ``hil-plant ARGV`` in this process with time stamps taken at the
named steps of each tick (CLOCK_MONOTONIC, ns: one clock for every process on the machine, so
the two processes' stamps line up) and the wall time spent inside the bus's ``_recv_internal``
(each datagram read, own echoes included) and ``send`` (the concrete interface class), written to OUT.npz at exit. The wrappers cost
a few microseconds per tick themselves; the figures are for finding where the time goes, the
throughput figures are bench_loop_udp.py's.
"""
from __future__ import annotations

import atexit
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))

import can  # noqa: E402
import numpy as np  # noqa: E402

N = 1 << 17                     # ticks recorded (a ring)
now = time.monotonic_ns


class Probe:
    """Stamps per tick: name -> int64[N] (0: not taken); recv/send: ns and calls per tick."""

    def __init__(self, names) -> None:
        self.k = 0
        self.stamps = {n: np.zeros(N, np.int64) for n in names}
        for n in ("recv_frame_ns", "recv_none_ns", "recv_frames", "recv_none", "send_ns", "sends"):
            self.stamps[n] = np.zeros(N, np.int64)

    def stamp(self, name: str, k: int | None = None) -> None:
        self.stamps[name][(self.k if k is None else k) % N] = now()

    def wrap_bus(self) -> None:
        """Time the concrete bus class's ``_recv_internal`` (what both processes' receive paths
        call, and BusABC.recv too) and ``send``, once the class is known."""
        probe = self
        real_init = can.BusABC.__init__

        def timed_recv(recv):
            def wrapped(bus, timeout):
                t = now()
                result = recv(bus, timeout)
                i = probe.k % N
                s = probe.stamps
                if result[0] is None:
                    s["recv_none_ns"][i] += now() - t
                    s["recv_none"][i] += 1
                else:
                    s["recv_frame_ns"][i] += now() - t
                    s["recv_frames"][i] += 1
                return result
            return wrapped

        def timed_send(send):
            def wrapped(b, msg, timeout=None):
                t = now()
                try:
                    return send(b, msg, timeout)
                finally:
                    i = probe.k % N
                    probe.stamps["send_ns"][i] += now() - t
                    probe.stamps["sends"][i] += 1
            return wrapped

        def init(bus, *a, **kw):
            real_init(bus, *a, **kw)
            cls = type(bus)
            if not getattr(cls, "_probe_wrapped", False):
                cls._recv_internal = timed_recv(cls._recv_internal)
                cls.send = timed_send(cls.send)
                cls._probe_wrapped = True

        can.BusABC.__init__ = init

    def save(self, out: str) -> None:
        np.savez(out, last=np.int64(self.k), **self.stamps)


def _after(cls, name: str, fn) -> None:
    """Call fn(self, *args) after cls.name."""
    real = getattr(cls, name)

    def wrapped(self, *a, **kw):
        r = real(self, *a, **kw)
        fn(self, *a)
        return r
    setattr(cls, name, wrapped)


def _before(cls, name: str, fn) -> None:
    real = getattr(cls, name)

    def wrapped(self, *a, **kw):
        fn(self, *a)
        return real(self, *a, **kw)
    setattr(cls, name, wrapped)


def probe_firmware(probe: Probe) -> None:
    from governor_fw.app import Firmware

    def start(fw, k):
        probe.k = k
        probe.stamp("sync_sent", k)
    _after(Firmware, "_start_tick", start)
    _after(Firmware, "_wait_for_inputs", lambda fw: probe.stamp("inputs_in", fw.inputs.k))
    _before(Firmware, "control_task", lambda fw, k: probe.stamp("control_begin", k))
    _after(Firmware, "control_task", lambda fw, k: probe.stamp("outputs_sent", k))
    _before(Firmware, "background", lambda fw, k: probe.stamp("background_begin", k))
    _after(Firmware, "background", lambda fw, k: probe.stamp("background_end", k))


def probe_node(probe: Probe) -> None:
    from hil.node.cycle import PlantNode

    def sync_in(node, msg):
        k = node.k + 1 if node.k is not None else 0
        probe.k = k
        probe.stamp("sync_in", k)
    _before(PlantNode, "_rx_sync", sync_in)
    _after(PlantNode, "_sample_and_send", lambda node: probe.stamp("tpdo_sent", node.k))
    _after(PlantNode, "_rx_sync", lambda node, msg: probe.stamp("sync_done", node.k if node.k is not None else 0))


FW_STAMPS = ("sync_sent", "inputs_in", "control_begin", "outputs_sent", "background_begin", "background_end")
NODE_STAMPS = ("sync_in", "tpdo_sent", "sync_done")


def main(argv: list[str]) -> int:
    out, who, rest = argv[0], argv[1], argv[2:]
    probe = Probe(FW_STAMPS if who == "fw" else NODE_STAMPS)
    probe.wrap_bus()
    atexit.register(probe.save, out)
    if who == "fw":
        probe_firmware(probe)
        from governor_fw.cli import main as entry
    else:
        probe_node(probe)
        from hil.plant.cli import main as entry
    try:
        return entry(rest)
    finally:
        probe.save(out)


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
