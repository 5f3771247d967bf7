"""Lockstep ticks per second of the firmware in ONE process (medians).

Three set-ups, each with the real GovernorLaw (default parameters):

* ``virtual, polled``: python-can virtual bus, the firmware's receive ISR
  and a fake I/O node both polled in this thread (SYNC -> 4 TPDOs -> 2 RPDOs
  per tick, plus the heartbeat every 5 ticks: ~7.2 frames per tick);
* ``virtual, threaded``: the same with the Notifier receive thread as the
  ISR, as ``governor-fw run --mode realtime`` (or ``--rx-thread``) does
  (thread hand-offs included), the fake node in its own receive thread;
* ``virtual, lockstep poll``: what ``governor-fw run`` does in lockstep by
  default: the super-loop runs the receive ISR itself while it waits
  (blocking poll of the controller), the fake node in its receive thread;
* ``virtual bus alone``: the same frames sent and received without any
  firmware or node code: the ceiling the virtual bus itself puts on the
  two cases above;
* ``no bus``: the firmware path alone -- the four input frames injected
  straight into the receive ISR, transmit into a null bus -- i.e. what the
  firmware itself costs per tick, without python-can's VirtualBus (which
  deep-copies every frame it delivers).

Prints the median over repeats of ticks/s (the cases interleaved, so each
repeat of every case sees the same load), each beside the floor measured
in the same run (the goal: the firmware on the bus >= 80 % of the bus's own
floor), and of the control-task execution time (PIT statistics).
"""
from __future__ import annotations

import os
import statistics
import sys
import time
from pathlib import Path

import can

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from governor_fw.hal.input_wait import ReceiveMode  # noqa: E402
from governor_fw.app import Firmware, FirmwareSettings  # noqa: E402
from governor_fw.run_cli import build_config  # noqa: E402
from governor_fw.control.governor import GovernorLaw  # noqa: E402
from governor_fw.hal import codec  # noqa: E402
from governor_fw.kernel import IRQ_CAN_RX  # noqa: E402
from governor_fw.params import ParamStore  # noqa: E402
from tests.support.fake_io_node import FakeIoNode  # noqa: E402

TICKS = 4000
REPEATS = 5


class NullBus(can.BusABC):
    """A bus that accepts every frame and delivers nothing."""

    def __init__(self) -> None:
        super().__init__(channel="null")

    def send(self, msg, timeout=None) -> None:
        pass

    def _recv_internal(self, timeout):
        return None, False


def _firmware(bus, receive: ReceiveMode, poll=None) -> Firmware:
    store = ParamStore.boot(None, str(ROOT / "configs" / "params" / "default.parm"))
    law = GovernorLaw(build_config(store, 0.02))
    s = FirmwareSettings(ticks=TICKS)
    s.watchdog_timeout = 5.0   # throughput, not supervision: a VM stall must not end the run in ESD
    return Firmware(s, bus, law, store=store, receive=receive, poll=poll)


def _timed_run(fw: Firmware) -> tuple[float, float]:
    """Boot and run ``fw`` to TICKS without a fault: (ticks/s, control task p50 in s)."""
    fw.boot()
    t0 = time.perf_counter()
    fw.run()
    dt = time.perf_counter() - t0
    try:
        assert fw.ticks_run == TICKS and fw.faults == 0, hex(fw.faults)
        return TICKS / dt, fw.pit.stats.summary()["exec_p50"]
    finally:
        fw.shutdown()


def run_virtual(threaded: bool, rep: int, rx_polled: bool = False) -> tuple[float, float]:
    ch = f"bench-{threaded}-{rx_polled}-{rep}"
    node = FakeIoNode(ch, threaded=threaded, heartbeat_every=5)
    node.follow_gate = True
    bus = can.Bus(interface="virtual", channel=ch, ignore_config=True)
    if threaded:
        fw = _firmware(bus, ReceiveMode.POLLED if rx_polled else ReceiveMode.THREADED_ISR)
    else:
        fw = _firmware(bus, ReceiveMode.SINGLE_THREAD, poll=lambda timeout=0.0: (node.poll(), fw.can.poll()))
    try:
        return _timed_run(fw)
    finally:
        node.close()


def run_no_bus(rep: int) -> tuple[float, float]:
    msgs = {cid: can.Message(arbitration_id=cid, is_extended_id=False, data=bytearray(n))
            for cid, n in ((codec.ID_TPDO1, 8), (codec.ID_TPDO2, 8), (codec.ID_TPDO3, 8), (codec.ID_TPDO4, 6))}
    gate = 10923
    answered = [-1]

    def inject(timeout=0.0):
        # the I/O node's answer to SYNC(k): into the open window of k, once (frames that come
        # before the window opens are stale, as on the bus)
        inp = fw.inputs
        if not inp.open or inp.k == answered[0]:
            return
        k = answered[0] = inp.k
        codec.pack_tpdo1(msgs[codec.ID_TPDO1].data, k, gate, 10923, 10923)
        codec.pack_tpdo2(msgs[codec.ID_TPDO2].data, k, 200000, 29127)
        codec.pack_tpdo3(msgs[codec.ID_TPDO3].data, k, 200000, 0, 0)
        codec.pack_tpdo4(msgs[codec.ID_TPDO4].data, k, 0, 32768)
        for m in msgs.values():
            fw.pic.request(IRQ_CAN_RX, m)

    fw = _firmware(NullBus(), ReceiveMode.SINGLE_THREAD, poll=inject)
    return _timed_run(fw)


def run_bus_floor(rep: int) -> tuple[float, float]:
    """The virtual bus alone: the same 7.2 frames per tick, sent and received, no firmware."""
    a = can.Bus(interface="virtual", channel=f"floor{rep}", ignore_config=True)
    b = can.Bus(interface="virtual", channel=f"floor{rep}", ignore_config=True)
    sync = can.Message(arbitration_id=codec.ID_SYNC, is_extended_id=False, data=bytearray(4))
    tpdo = [can.Message(arbitration_id=i, is_extended_id=False, data=bytearray(8))
            for i in (codec.ID_TPDO1, codec.ID_TPDO2, codec.ID_TPDO3, codec.ID_TPDO4)]
    rpdo = [can.Message(arbitration_id=i, is_extended_id=False, data=bytearray(8)) for i in (codec.ID_RPDO1, codec.ID_RPDO2)]
    hb = can.Message(arbitration_id=codec.ID_HB_FW, is_extended_id=False, data=bytearray(1))
    t0 = time.perf_counter()
    for k in range(TICKS):
        a.send(sync)
        b.recv(0.0)
        for m in tpdo:
            b.send(m)
        for _ in tpdo:
            a.recv(0.0)
        for m in rpdo:
            a.send(m)
        if k % 5 == 0:
            a.send(hb)
        while b.recv(0.0) is not None:
            pass
    dt = time.perf_counter() - t0
    a.shutdown()
    b.shutdown()
    return TICKS / dt, 0.0


def main() -> int:
    cases = (("virtual bus alone (floor)", run_bus_floor),
             ("virtual, polled", lambda r: run_virtual(False, r)),
             ("virtual, threaded", lambda r: run_virtual(True, r)),
             ("virtual, lockstep poll", lambda r: run_virtual(True, r, rx_polled=True)),
             ("no bus (firmware path)", run_no_bus))
    print(f"lockstep, {TICKS} ticks x {REPEATS} repeats, GovernorLaw with default parameters, "
          f"load average {os.getloadavg()[0]:.2f}")
    rates = {name: [] for name, _ in cases}
    execs = {name: [] for name, _ in cases}
    for r in range(REPEATS):          # interleaved: each repeat of every case sees the same load
        for name, fn in cases:
            rate, ex = fn(r)
            rates[name].append(rate)
            execs[name].append(ex)
    floor = statistics.median(rates[cases[0][0]])   # the first case is the bus alone
    for name, _ in cases:
        med = statistics.median(rates[name])
        print(f"  {name:26s} median {med:9.0f} ticks/s  {100 * med / floor:4.0f} % of the floor   "
              f"(min {min(rates[name]):.0f}, max {max(rates[name]):.0f}; control task p50 "
              f"{statistics.median(execs[name]) * 1e6:.0f} us incl. waiting for inputs)")
    print(f"  load average at the end {os.getloadavg()[0]:.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
