"""Closed loop, two processes (`governor-fw run` + `hil-plant node`, lockstep, udp_multicast in a
private namespace) with a third sender on the bus: the CAN trust findings of issue 17.

* one I/O-node heartbeat saying NMT "stopped" (spoofed, or the node restarting): PLANT_LOST at
  once, and the node, which goes on answering, is taken up again; an e-stop reset then clears
  the latch (the polled lockstep receive path used to go deaf for good);
"""
from __future__ import annotations

import os
import time

import can
import pytest

from hil import netns
from tests.test_loop_harness import read_rows, run_loop
from tests.test_node_harness import ROOT, write_scenario

pytestmark = [pytest.mark.slow, pytest.mark.skipif(os.geteuid() != 0, reason="ip netns needs root")]

FRANCIS = ROOT / "configs" / "plants" / "francis_medium_head.toml"
PLANT_LOST = 1 << 15      # governor_fw/hal/faults.py (read from the trace, not imported)
EV_ESD_RESET = 1 << 2     # governor_fw/app.py fw_events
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
