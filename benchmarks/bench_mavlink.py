"""MAVLink link cost per super-loop pass, under a packed PARAM_REQUEST_READ flood, and
parameter-store save time (medians, wall clock).

    python benchmarks/bench_mavlink.py
"""
from __future__ import annotations

import os
import socket
import statistics
import tempfile
import time

os.environ["MAVLINK20"] = "1"

from governor_fw.control.governor import GovernorInputs, GovernorOutputs  # noqa: E402
from governor_fw.params import ParamStore  # noqa: E402
from governor_fw.telemetry.link import RX_BUDGET_S, FirmwareSnapshot, MavlinkLink  # noqa: E402
from pymavlink.dialects.v20 import common as mavlink  # noqa: E402


def flood_passes(store, passes: int = 1000) -> list[float]:
    """Wall time of link.service per pass with 4 packed datagrams (~780 requests) waiting
    before each pass: what a hostile station costs the super-loop (tests/test_mavlink_flood.py
    checks the bounds that do not depend on the machine's load)."""
    probe = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    probe.bind(("127.0.0.1", 0))
    port = probe.getsockname()[1]
    probe.close()
    link = MavlinkLink(store, f"udpin:127.0.0.1:{port}")
    gcs = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    gcs.bind(("127.0.0.1", 0))
    gcs.setblocking(False)
    mav = mavlink.MAVLink(None, srcSystem=255, srcComponent=190)
    datagram = bytearray()
    i = 0
    while len(datagram) < 4096 - 64:
        datagram += mav.param_request_read_encode(1, 1, b"", i % 40).pack(mav)
        i += 1
    snap = FirmwareSnapshot(GovernorInputs(), GovernorOutputs())
    times = []
    try:
        for k in range(passes):
            for _ in range(4):
                gcs.sendto(bytes(datagram), ("127.0.0.1", port))
            t0 = time.perf_counter()
            link.service(k * 0.02, snap)
            times.append(time.perf_counter() - t0)
            try:
                while gcs.recv(65536):
                    pass
            except BlockingIOError:
                pass
    finally:
        link.close()
        gcs.close()
    return times


def main() -> None:
    sink = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sink.bind(("127.0.0.1", 0))
    sink.setblocking(False)
    port = sink.getsockname()[1]
    with tempfile.TemporaryDirectory() as d:
        store = ParamStore(os.path.join(d, "ee.bin"))
        link = MavlinkLink(store, f"udpout:127.0.0.1:{port}", tlog_path=os.path.join(d, "t.tlog"))
        snap = FirmwareSnapshot(GovernorInputs(), GovernorOutputs())
        idle, busy = [], []
        for k in range(5000):
            sent = link.counters["tx_packets"]
            t0 = time.perf_counter()
            link.service(k * 0.02, snap)
            dt = time.perf_counter() - t0
            (busy if link.counters["tx_packets"] - sent > 5 else idle).append(dt)   # a telemetry pass
            try:
                while sink.recv(4096):
                    pass
            except BlockingIOError:
                pass
        saves = []
        for i in range(50):
            store.set("GC_BT", 0.5 + 0.001 * i)
            t0 = time.perf_counter()
            store.save()
            saves.append(time.perf_counter() - t0)
        link.close()
        flood = flood_passes(store)
    print(f"link.service, pass without telemetry: median {statistics.median(idle) * 1e6:.0f} us, "
          f"max {max(idle) * 1e6:.0f} us")
    print(f"link.service, pass with telemetry (19 NAMED_VALUE_FLOAT + DEBUG_FLOAT_ARRAY): "
          f"median {statistics.median(busy) * 1e6:.0f} us, max {max(busy) * 1e6:.0f} us")
    print(f"link.service under a flood (4 datagrams of ~195 PARAM_REQUEST_READ before each pass): "
          f"median {statistics.median(flood) * 1e6:.0f} us, p99 {sorted(flood)[int(0.99 * len(flood))] * 1e6:.0f} us, "
          f"max {max(flood) * 1e6:.0f} us (receive budget {RX_BUDGET_S * 1e6:.0f} us + replies)")
    print(f"EEPROM save (atomic, fsync file + dir): median {statistics.median(saves) * 1e3:.2f} ms")
    print(f"counters: {link.counters}")


if __name__ == "__main__":
    main()
