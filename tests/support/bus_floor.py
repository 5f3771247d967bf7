"""The lockstep exchange of one tick on a bus with no firmware and no plant behind it: the floor
the bus itself puts on the two-process loop (benchmarks/bench_loop_udp.py).

    python tests/support/bus_floor.py master|node BUS TICKS

``master`` sends SYNC, waits for the four TPDOs, sends RPDO1 and RPDO2 (and a heartbeat every
5 ticks), as the firmware does; ``node`` answers each SYNC with TPDO1..4, as the plant node
does; each with the receive filters of its side (python-can's own filter drops the echoes of
udp_multicast) and the same adaptive spin-then-block receive as the two processes (up to 100
polls, yielding between them). The master prints ticks/s of wall time between its first and
last SYNC.
"""
from __future__ import annotations

import os
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))

import can  # noqa: E402

from hil import netns  # noqa: E402
from tests.support.node_harness import DB, TPDO_IDS  # noqa: E402

SYNC, RPDO1, RPDO2, IO_HB, FW_HB = (DB.get_message_by_name(n).frame_id for n in (
    "SYNC", "FW_RPDO1_Actuators", "FW_RPDO2_DigitalOut", "IO_Heartbeat", "FW_Heartbeat"))
SPIN_MAX, SPIN_MIN = 100, 2


class Receiver:
    """recv with the adaptive spin of governor_fw/hal/can_controller.py and hil/node/receive.py."""

    def __init__(self, bus) -> None:
        self.recv = bus.recv
        self.budget = SPIN_MIN

    def next(self, timeout: float = 5.0):
        spin = self.budget
        for _ in range(spin):
            msg = self.recv(0.0)
            if msg is not None:
                self.budget = min(2 * spin, SPIN_MAX)
                return msg
            os.sched_yield()
        self.budget = max(spin // 2, SPIN_MIN)
        return self.recv(timeout)


def frame(cid: int) -> can.Message:
    return can.Message(arbitration_id=cid, is_extended_id=False, data=bytearray(DB.get_message_by_frame_id(cid).length))


def _filters(ids):
    return [{"can_id": i, "can_mask": 0x7FF, "extended": False} for i in ids]


def main(argv: list[str]) -> int:
    role, spec, ticks = argv[0], argv[1], int(argv[2])
    if role == "node":
        bus = netns.open_bus(spec, _filters((SYNC, RPDO1, RPDO2, FW_HB)))
        rx = Receiver(bus)
        tpdo = [frame(i) for i in TPDO_IDS]
        bus.send(frame(IO_HB))
        deadline = time.monotonic() + 60
        answered = 0
        while answered < ticks and time.monotonic() < deadline:
            msg = rx.next(1.0)
            if msg is None:
                bus.send(frame(IO_HB))      # "I am here" until the master starts
            elif msg.arbitration_id == SYNC:
                for m in tpdo:
                    bus.send(m)
                answered += 1
        bus.shutdown()
        return 0
    bus = netns.open_bus(spec, _filters((*TPDO_IDS, IO_HB)))
    rx = Receiver(bus)
    while (m := rx.next(10.0)) is not None and m.arbitration_id != IO_HB:
        pass
    sync, rpdo, hb = frame(SYNC), [frame(RPDO1), frame(RPDO2)], frame(FW_HB)
    t0 = None
    for k in range(ticks):
        if k == 1:
            t0 = time.perf_counter()
        bus.send(sync)
        got = 0
        while got < 4:
            msg = rx.next(5.0)
            if msg is None:
                print("bus floor: the node stopped answering", file=sys.stderr)
                return 1
            got += msg.arbitration_id in TPDO_IDS
        for m in rpdo:
            bus.send(m)
        if k % 5 == 0:
            bus.send(hb)
    print(f"{(ticks - 1) / (time.perf_counter() - t0):.1f}")
    bus.shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
