"""Closed loop, two processes (`governor-fw run` + `hil-plant node`, lockstep, udp_multicast in a
private namespace) with a third sender on the bus: the CAN trust findings of issue 17.

* one I/O-node heartbeat saying NMT "stopped" (spoofed, or the node restarting): PLANT_LOST at
  once, and the node, which goes on answering, is taken up again; an e-stop reset then clears
  the latch (the polled lockstep receive path used to go deaf for good);
* a second SYNC producer (one SYNC(k+5000), one SYNC(0)): the plant node refuses the jump (plant
  time does not move) and the firmware, which sees a frame with its own SYNC identifier that it
  did not send, raises BUS_CONFLICT with its emergency shutdown (it used to take it for its echo);
* a spoofed RPDO1 answering every SYNC before the firmware does: the node uses neither copy,
  the firmware raises BUS_CONFLICT (the plant used to apply the spoofed command);
* a wrong-length TPDO4 after every SYNC: discarded and flagged, the wait for the valid set goes
  on, the unit keeps running (it used to end the wait early and e-stop the unit).
"""
from __future__ import annotations

import os
import threading
import time

import can
import pytest

from hil import netns
from tests.support.loop_harness import read_rows, run_loop
from tests.support.node_harness import ROOT, write_scenario

pytestmark = [pytest.mark.slow, pytest.mark.skipif(os.geteuid() != 0, reason="ip netns needs root")]

FRANCIS = ROOT / "configs" / "plants" / "francis_medium_head.toml"
PLANT_LOST = 1 << 15      # governor_fw/hal/faults.py (read from the trace, not imported)
EV_ESD_RESET = 1 << 2     # governor_fw/supervision.py fw_events (read from the trace, not imported)
ID_HB_IO = 0x702
NMT_STOPPED = 0x04


def _wait_rows(path, n, timeout=60.0):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if path.exists() and path.read_text().count("\n") > n:
            return
        time.sleep(0.02)
    raise AssertionError(f"{path} did not reach {n} rows")


def _send_inside(ns, frames):
    """Send raw frames on the namespace's bus from a third sender (the attacker)."""
    with ns.inside():
        bus = can.Bus(**netns.bus_kwargs("udp_multicast"))
    try:
        for can_id, data in frames:
            bus.send(can.Message(arbitration_id=can_id, is_extended_id=False, data=data))
    finally:
        bus.shutdown()


BUS_CONFLICT = 1 << 24
ESD_LATCHED = 1 << 23
FRAME_LENGTH = 1 << 4
ID_SYNC, ID_RPDO1, ID_TPDO4 = 0x080, 0x202, 0x482
MODE_EMERGENCY_STOP = 8     # governor_fw/control/codes.py
PERIOD = 0.02


class Spoofer:
    """A third node on the namespace's bus: on each firmware SYNC(k) it hears, ``react(k)``
    returns the frames it sends at once (None: nothing)."""

    def __init__(self, ns, react):
        with ns.inside():
            self.bus = can.Bus(**netns.bus_kwargs("udp_multicast"))
        self.react = react
        self.sent = 0
        self._stop = threading.Event()
        self._mine: set[bytes] = set()
        self.thread = threading.Thread(target=self._run, daemon=True)
        self.thread.start()

    def _run(self):
        while not self._stop.is_set():
            try:
                msg = self.bus.recv(0.1)
            except can.CanOperationError:
                continue
            if msg is None or msg.arbitration_id != ID_SYNC or bytes(msg.data) in self._mine:
                continue
            k = int.from_bytes(bytes(msg.data[:4]), "little")
            for can_id, data in self.react(k) or ():
                if can_id == ID_SYNC:
                    self._mine.add(bytes(data))      # our own SYNC, echoed back to us
                self.bus.send(can.Message(arbitration_id=can_id, is_extended_id=False, data=data))
                self.sent += 1

    def close(self):
        self._stop.set()
        self.thread.join(2)
        self.bus.shutdown()


def _spoofed_run(tmp_path, events, react, duration=16.0):
    scen = write_scenario(tmp_path / "spoof.toml", FRANCIS, duration, events)
    box = {}

    def during(ns, node, fw, run):
        box["spoofer"] = Spoofer(ns, react)
        try:
            fw.wait(120)
        finally:
            box["spoofer"].close()

    run = run_loop(tmp_path / "run", scen, duration=duration, speedup=4.0, during=during)
    assert run.fw_rc == 0, run.fw_err
    assert box["spoofer"].sent > 0
    return run, read_rows(run.fw_trace), read_rows(run.plant_trace)


def test_second_sync_producer_is_refused_by_the_node_and_a_conflict_for_the_firmware(tmp_path):
    def react(k):
        if k == 150:
            return [(ID_SYNC, (k + 5000).to_bytes(4, "little"))]
        if k == 250:
            return [(ID_SYNC, (0).to_bytes(4, "little"))]
        return None
    run, fw, plant = _spoofed_run(tmp_path, [{"t": 0.5, "action": "start"}], react)
    ticks = [int(r["k"]) for r in plant]
    assert ticks == list(range(len(ticks))) and len(ticks) >= 790
    jumps = [(r["k"], r["t"]) for r in plant if abs(float(r["t"]) - int(r["k"]) * PERIOD) > 1e-6]
    assert not jumps, jumps[:5]                          # plant time never jumped
    conflict = [int(r["k"]) for r in fw if int(r["faults"]) & BUS_CONFLICT]
    assert conflict and 150 <= conflict[0] <= 160, conflict[:5]
    assert int(fw[conflict[0]]["faults"]) & ESD_LATCHED


def test_spoofed_rpdo_is_not_applied_and_is_a_bus_conflict(tmp_path):
    full_open = (65535 * 20 // 24).to_bytes(2, "little")       # 20 mA: full stroke

    def react(k):
        if 150 <= k < 250:
            return [(ID_RPDO1, (k & 0xFFFF).to_bytes(2, "little") + full_open + full_open)]
        return None
    run, fw, plant = _spoofed_run(tmp_path, [], react)         # the unit stays stopped
    assert max(float(r["gate_cmd"]) for r in plant) < 0.01     # the spoofed command never applied
    conflict = [int(r["k"]) for r in fw if int(r["faults"]) & BUS_CONFLICT]
    assert conflict and 150 <= conflict[0] <= 160, conflict[:5]


def test_wrong_length_tpdo4_does_not_end_the_wait_for_the_valid_set(tmp_path):
    def react(k):
        if 150 <= k < 400:
            return [(ID_TPDO4, bytes([k & 0xFF, 0, 0]))]
        return None
    run, fw, plant = _spoofed_run(tmp_path, [{"t": 0.5, "action": "start"}], react)
    assert len(fw) == 800
    incomplete = [r["k"] for r in fw if int(r["rx_present"]) != 15]
    assert not incomplete, incomplete[:10]
    assert sum(1 for r in fw if int(r["faults"]) & FRAME_LENGTH) > 100
    assert not any(int(r["mode"]) == MODE_EMERGENCY_STOP or int(r["faults"]) & ESD_LATCHED for r in fw)


def test_stopped_heartbeat_then_the_node_is_taken_up_again(tmp_path):
    scen = write_scenario(tmp_path / "stopped.toml", FRANCIS, 16.0,
                          [{"t": 0.5, "action": "start"}, {"t": 10.0, "action": "estop_reset"}])

    def during(ns, node, fw, run):
        _wait_rows(run.fw_trace, 150)
        _send_inside(ns, [(ID_HB_IO, bytes([NMT_STOPPED]))])

    run = run_loop(tmp_path / "run", scen, duration=16.0, speedup=0.0, during=during)
    assert run.fw_rc == 0, run.fw_err
    rows = read_rows(run.fw_trace)
    assert len(rows) == 800
    lost = [int(r["k"]) for r in rows if int(r["faults"]) & PLANT_LOST]
    assert lost and 150 <= lost[0] < 400, lost[:5]              # tripped at once by the spoof
    reset = [int(r["k"]) for r in rows if int(r["fw_events"]) & EV_ESD_RESET]
    assert reset and 500 <= reset[0] <= 510, reset              # the e-stop reset of t = 10 s seen
    after = rows[reset[0]:]
    assert not any(int(r["faults"]) & PLANT_LOST for r in after)  # PLANT_LOST cleared
    back = rows[lost[0] + 3:]
    assert all(int(r["rx_present"]) == 15 for r in back), \
        [(r["k"], r["rx_present"]) for r in back if int(r["rx_present"]) != 15][:10]
