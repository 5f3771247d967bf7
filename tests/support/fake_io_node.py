"""In-process fake I/O node for the firmware tests and the benchmark (its own tests:
tests/test_firmware_ionode.py check its frames against the DBC with cantools).

The real plant process is the package hil/node/; this node only answers SYNC(k) with
the four TPDOs of tick k carrying counts the test sets, records the
firmware's RPDOs, and injects link faults on demand. It packs with the
firmware codec's *input* packers (the firmware itself only unpacks them).
"""
from __future__ import annotations

import threading
from pathlib import Path

import can

from governor_fw.hal import codec
from governor_fw.hal.analog import ma_to_count

DBC = Path(__file__).resolve().parents[2] / "configs" / "governor.dbc"

RATED_COUNT = 200_000        # 10 MHz / 50 Hz


def pu_to_ma(pu: float, lo: float = 0.0, hi: float = 1.0) -> float:
    return 4.0 + 16.0 * (pu - lo) / (hi - lo)


class FakeIoNode:
    """Answers SYNC(k) with TPDO1..4 of tick k; polled (``poll()``) or threaded."""

    def __init__(self, channel: str, threaded: bool = False, heartbeat_every: int = 0, bus=None) -> None:
        self.bus = bus if bus is not None else can.Bus(interface="virtual", channel=channel, ignore_config=True)
        self.gate = ma_to_count(pu_to_ma(0.0))
        self.blade = ma_to_count(4.0)
        self.power = ma_to_count(4.0)
        self.head = ma_to_count(pu_to_ma(1.0, 0.0, 1.5))
        self.unit_count = RATED_COUNT
        self.grid_count = RATED_COUNT
        self.di = 0
        self.di2 = 0
        self.power_sp = codec.power_setpoint_to_raw(0.0)
        self.freq_sp = codec.freq_setpoint_to_raw(1.0)
        self.follow_gate = False            # measured gate stroke = last gate command (ideal servo)
        self.heartbeat_every = heartbeat_every
        self.silent = False                 # plant process "crashed": sends nothing
        # fault injection, per tick k: callables or sets consulted when answering SYNC(k)
        self.drop: dict[int, set[int]] = {}         # k -> ids withheld
        self.delay: dict[int, set[int]] = {}        # k -> ids sent (tagged k) after SYNC(k+1)
        self.duplicate: dict[int, set[int]] = {}    # k -> ids sent twice
        self.stale: dict[int, int] = {}             # k -> tag offset for TPDO1 (e.g. -5)
        self.bad_length: dict[int, int] = {}        # k -> id sent with DLC - 1 (instead of the right one)
        self.unknown: set[int] = set()              # ticks where an unknown id 0x123 is sent
        self.hook = None                            # hook(node, k) before answering
        self.syncs: list[int] = []
        self.outputs: dict[int, tuple] = {}         # tick tag -> (gate_cmd, blade_cmd)
        self.status: dict[int, tuple] = {}          # tick tag -> (do, mode, faults)
        self.heartbeats: list[int] = []
        self._delayed: list[can.Message] = []
        self._bufs = {i: bytearray(n) for i, n in ((codec.ID_TPDO1, 8), (codec.ID_TPDO2, 8),
                                                    (codec.ID_TPDO3, 8), (codec.ID_TPDO4, 6))}
        # one reusable Message per TPDO (the buses copy or serialise on send)
        self._msgs = {i: can.Message(arbitration_id=i, is_extended_id=False, data=b) for i, b in self._bufs.items()}
        for i, m in self._msgs.items():
            m.data = self._bufs[i]
        self._notifier = can.Notifier(self.bus, [self._on_msg], timeout=0.05) if threaded else None
        self.lock = threading.Lock()
        self._hb_stop = threading.Event()
        self._hb_thread = None

    def start_heartbeat(self, period: float) -> None:
        """Heartbeat producer on the wall clock (like the real node's), under the node lock."""
        def run():
            while not self._hb_stop.wait(period):
                with self.lock:
                    if not self.silent:
                        self._send(codec.ID_HB_IO, bytes([codec.NMT_OPERATIONAL]))
        self._hb_thread = threading.Thread(target=run, daemon=True)
        self._hb_thread.start()

    def close(self) -> None:
        """Stop, after taking the frames already on the bus: the firmware's last frames (its
        'stopped' heartbeat) were sent before it returned, and a peer reads what was sent
        before it goes away (the Notifier thread may not have got to them on a loaded machine)."""
        self._hb_stop.set()
        if self._hb_thread is not None:
            self._hb_thread.join(2.0)
        if self._notifier is not None:
            self._notifier.stop()
            self.poll()         # what the receive thread had not yet taken
        self.bus.shutdown()

    def poll(self) -> None:
        while True:
            msg = self.bus.recv(0.0)
            if msg is None:
                return
            self._on_msg(msg)

    def _send(self, can_id: int, data) -> None:
        self.bus.send(can.Message(arbitration_id=can_id, is_extended_id=False, data=data))

    def _on_msg(self, msg: can.Message) -> None:
        cid = msg.arbitration_id
        if cid == codec.ID_SYNC:
            self._answer(codec.SYNC.unpack_from(msg.data)[0])
        elif cid == codec.ID_RPDO1:
            tag, g, b = codec.RPDO1.unpack_from(msg.data)
            self.outputs[tag] = (g, b)
            if self.follow_gate:
                self.gate = g
        elif cid == codec.ID_RPDO2:
            tag, do, mode, faults = codec.RPDO2.unpack_from(msg.data)
            self.status[tag] = (do, mode, faults)
        elif cid == codec.ID_HB_FW:
            self.heartbeats.append(msg.data[0])
            if msg.data[0] == codec.NMT_BOOT_UP and not self.silent:
                with self.lock:       # like the real node: answer the firmware's boot-up at once
                    self._send(codec.ID_HB_IO, bytes([codec.NMT_PRE_OPERATIONAL]))

    def _answer(self, k: int) -> None:
        with self.lock:
            self.syncs.append(k)
            if self.hook is not None:
                self.hook(self, k)
            if self.silent:
                return
            for m in self._delayed:
                self.bus.send(m)
            self._delayed = []
            b = self._bufs
            codec.pack_tpdo1(b[codec.ID_TPDO1], k + self.stale.get(k, 0), self.gate, self.blade, self.power)
            codec.pack_tpdo2(b[codec.ID_TPDO2], k, self.unit_count, self.head)
            codec.pack_tpdo3(b[codec.ID_TPDO3], k, self.grid_count, self.di, self.di2)
            codec.pack_tpdo4(b[codec.ID_TPDO4], k, self.power_sp, self.freq_sp)
            drop = self.drop.get(k, ())
            delay = self.delay.get(k, ())
            dup = self.duplicate.get(k, ())
            short = self.bad_length.get(k, -1)
            if not (drop or delay or dup or short >= 0):
                send = self.bus.send
                for m in self._msgs.values():
                    send(m)
            for cid, data in (b.items() if (drop or delay or dup or short >= 0) else ()):
                if cid in drop:
                    continue
                payload = bytes(data[:-1]) if cid == short else bytes(data)
                if cid in delay:
                    self._delayed.append(can.Message(arbitration_id=cid, is_extended_id=False, data=payload))
                    continue
                self._send(cid, payload)
                if cid in dup:
                    self._send(cid, payload)
            if k in self.unknown:
                self._send(0x123, b"\x00\x01")
            if self.heartbeat_every and k % self.heartbeat_every == 0:
                self._send(codec.ID_HB_IO, bytes([codec.NMT_OPERATIONAL]))
