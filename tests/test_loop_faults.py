"""Closed loop, two processes: one of them dies mid-run and the other one reacts.

* the plant process is killed: the firmware detects the silent I/O node
  (PLANT_LOST), applies its emergency shutdown and keeps running;
* the firmware is killed: the node detects the silent firmware, applies its
  own safe reaction (guide vanes closed), lets the plant run on and exits.
"""
from __future__ import annotations

import os
import signal
import time

import pytest

from tests.support.loop_harness import read_rows, run_loop
from tests.support.node_harness import ROOT, write_scenario

pytestmark = [pytest.mark.slow, pytest.mark.skipif(os.geteuid() != 0, reason="ip netns needs root")]

FRANCIS = ROOT / "configs" / "plants" / "francis_medium_head.toml"
PLANT_LOST = 1 << 15      # governor_fw/hal/faults.py (read from the trace, not imported)
ESD_DO_BIT = 1 << 0       # DO bit 0 = emergency shutdown (DBC FW_RPDO2 bit 16)


def _wait_rows(path, n, timeout=30.0):
    """Wait until a trace file holds at least n data rows (it is written as the run goes)."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if path.exists() and path.read_text().count("\n") > n:
            return
        time.sleep(0.05)
    raise AssertionError(f"{path} did not reach {n} rows")


@pytest.fixture(scope="module")
def scenario(tmp_path_factory):
    d = tmp_path_factory.mktemp("scen")
    return write_scenario(d / "startup.toml", FRANCIS, 60.0, [{"t": 0.5, "action": "start"}])


def test_plant_killed_firmware_trips_and_keeps_running(scenario, tmp_path):
    def kill_plant(ns, node, fw, run):
        # 60 s at 5x: ~12 s of wall time. Kill the plant once the unit is turning (5 s of
        # simulated time in the trace; rows are buffered), however loaded the machine is.
        _wait_rows(run.fw_trace, 250, timeout=120.0)
        run.notes["alive"] = node.poll() is None and fw.poll() is None
        os.kill(node.pid, signal.SIGKILL)
        node.wait(5)
        time.sleep(7.0)                      # firmware: waits, then plant lost after --plant-timeout (5 s)
        run.notes["fw_alive_after"] = fw.poll() is None
        os.kill(fw.pid, signal.SIGTERM)

    run = run_loop(tmp_path / "run", scenario, duration=60.0, speedup=5.0, during=kill_plant)
    assert run.notes["alive"], "the run ended before the kill"
    assert run.notes["fw_alive_after"], f"the firmware died with the plant: {run.fw_err}"
    assert run.fw_rc == 0, run.fw_err
    fw = read_rows(run.fw_trace)
    lost = [i for i, r in enumerate(fw) if int(r["faults"]) & PLANT_LOST]
    assert lost, "the firmware never flagged PLANT_LOST"
    first = lost[0]
    # From then on: latched, emergency shutdown DO energised, gate D/A at its closed end, ticks go on.
    assert all(int(r["faults"]) & PLANT_LOST for r in fw[first:])
    assert all(int(r["do"]) & ESD_DO_BIT for r in fw[first + 1:])
    assert all(float(r["gate_cmd_count"]) <= 10923 for r in fw[first + 1:])   # 4 mA = stroke 0
    assert len(fw) > first + 1
    before = fw[first - 60]
    assert float(before["speed"]) > 0.0      # the unit was running when the plant died


def test_firmware_killed_node_closes_the_gates_and_exits(scenario, tmp_path):
    def kill_firmware(ns, node, fw, run):
        _wait_rows(run.plant_trace, 600)     # trace rows are buffered: wait for a good part
        time.sleep(0.5)
        run.notes["alive"] = node.poll() is None and fw.poll() is None
        os.kill(fw.pid, signal.SIGKILL)

    run = run_loop(tmp_path / "run", scenario, duration=60.0, speedup=5.0, during=kill_firmware,
                   node_args=("--lockstep-wait", "0.5", "--exit-after", "3", "--free-run-speedup", "20",
                              "--silent-firmware", "close"))
    assert run.notes["alive"]
    assert run.fw_rc == -signal.SIGKILL
    assert run.node_rc == 3, run.node_err
    rows = read_rows(run.plant_trace)
    free = [i for i, r in enumerate(rows) if r["outputs"] == "free_run"]
    assert free, "the node never took over"
    first = free[0]
    assert "firmware_silent_no_sync" in rows[first]["node_events"]
    assert "silent_firmware_close" in rows[first]["node_events"]
    assert all(rows[i]["outputs"] == "free_run" for i in range(first, len(rows)))
    assert all(float(rows[i]["gate_cmd"]) == 0.0 for i in free)
    gate0 = float(rows[first]["gate"])
    assert gate0 > 0.05, "the gate was already closed: nothing to close"
    assert float(rows[-1]["gate"]) < gate0 / 2        # the plant ran on and the vanes closed
    s = run.stats()
    assert s["exit"] == 3 and s["safe_reactions"] == 1 and s["free_run_ticks"] == len(free)


@pytest.mark.wallclock
def test_firmware_killed_in_realtime_node_holds(tmp_path):
    scen = write_scenario(tmp_path / "rt.toml", FRANCIS, 20.0, [{"t": 0.2, "action": "start"}])

    def kill_firmware(ns, node, fw, run):
        time.sleep(4.0)
        run.notes["alive"] = node.poll() is None and fw.poll() is None
        os.kill(fw.pid, signal.SIGKILL)
        time.sleep(1.5)                      # the plant keeps running on the wall clock
        os.kill(node.pid, signal.SIGTERM)

    run = run_loop(tmp_path / "run", scen, mode="realtime", duration=20.0, during=kill_firmware,
                   node_args=("--silent-firmware", "hold", "--silent-timeout", "0.2"))
    assert run.notes["alive"]
    assert run.node_rc == 0, run.node_err
    rows = read_rows(run.plant_trace)
    # The free run after the kill is the last one (a loaded machine can stall the realtime
    # firmware beyond the 0.2 s silent timeout earlier: a free run that ends with firmware_back).
    last = max(i for i, r in enumerate(rows) if r["outputs"] == "free_run")
    first = last
    while first > 0 and rows[first - 1]["outputs"] == "free_run":
        first -= 1
    free = list(range(first, last + 1))
    assert last == len(rows) - 1 and len(free) > 25   # >= 0.5 s of free run at T = 20 ms, to the end
    held = float(rows[free[0]]["gate_cmd"])
    assert "silent_firmware_hold" in rows[free[0]]["node_events"]
    assert all(float(rows[i]["gate_cmd"]) == held for i in free)
    assert held == pytest.approx(float(rows[free[0]]["gate"]), abs=1e-12)
    ks = [int(r["k"]) for r in rows]
    assert ks == list(range(ks[0], ks[0] + len(ks)))   # one row per period, no gap
