"""MAVLink link cost per super-loop pass and parameter-store save time (medians, wall clock).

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
from governor_fw.telemetry.link import FirmwareSnapshot, MavlinkLink  # noqa: E402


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
    print(f"link.service, pass without telemetry: median {statistics.median(idle) * 1e6:.0f} us, "
          f"max {max(idle) * 1e6:.0f} us")
    print(f"link.service, pass with telemetry (19 NAMED_VALUE_FLOAT + DEBUG_FLOAT_ARRAY): "
          f"median {statistics.median(busy) * 1e6:.0f} us, max {max(busy) * 1e6:.0f} us")
    print(f"EEPROM save (atomic, fsync file + dir): median {statistics.median(saves) * 1e3:.2f} ms")
    print(f"counters: {link.counters}")


if __name__ == "__main__":
    main()
