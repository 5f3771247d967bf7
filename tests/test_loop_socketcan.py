"""The same closed loop on a real SocketCAN interface (vcan0 on a Linux workstation).

Gated like python-can's own CI: set TEST_SOCKETCAN=<interface> (e.g. vcan0) to run.
This machine's kernel has no CAN stack, so here it is skipped."""
from __future__ import annotations

import os

import pytest

from hil import netns
from tests.test_loop_harness import by_tick, csv_rows, read_rows, run_loop, tagged_frames
from tests.test_node_harness import ROOT, write_scenario

IFACE = os.environ.get("TEST_SOCKETCAN", "")
pytestmark = [
    pytest.mark.socketcan,
    pytest.mark.skipif(not IFACE, reason="set TEST_SOCKETCAN=vcan0 to run the SocketCAN closed-loop tests"),
]

FRANCIS = ROOT / "configs" / "plants" / "francis_medium_head.toml"


def test_socketcan_interface_is_there():
    assert netns.socketcan_available(IFACE), f"TEST_SOCKETCAN={IFACE}: interface cannot be opened"
    assert netns.default_bus_spec(IFACE) == f"socketcan:{IFACE}"


def test_lockstep_loop_on_socketcan_is_repeatable(tmp_path):
    scen = write_scenario(tmp_path / "s.toml", FRANCIS, 20.0, [{"t": 0.5, "action": "start"}])
    a = run_loop(tmp_path / "a", scen, duration=20.0, bus=f"socketcan:{IFACE}")
    b = run_loop(tmp_path / "b", scen, duration=20.0, speedup=20.0, bus=f"socketcan:{IFACE}")
    for run in (a, b):
        assert run.fw_rc == 0, run.fw_err
        assert run.node_rc == 0, run.node_err
    rows = read_rows(a.plant_trace)
    assert len(rows) == 1000 and a.stats()["rpdo1_missing"] == 0
    assert by_tick(tagged_frames(a.plant_log)) == by_tick(tagged_frames(b.plant_log))
    assert csv_rows(a.plant_trace) == csv_rows(b.plant_trace)
