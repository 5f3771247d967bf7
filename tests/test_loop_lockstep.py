"""Closed loop, two processes (`governor-fw run` + `hil-plant node`) in lockstep over
udp_multicast in a private namespace: it runs, and it is repeatable bit for bit
whatever the speed-up and when either process is paused."""
from __future__ import annotations

import os
import signal
import subprocess
import sys
import time

import can
import pytest

from tests.support.loop_harness import by_tick, csv_rows, read_rows, run_loop, tagged_frames
from tests.support.node_harness import DB, ROOT, RPDO1, SYNC, TPDO_IDS, write_scenario

pytestmark = [pytest.mark.slow, pytest.mark.skipif(os.geteuid() != 0, reason="ip netns needs root")]

FRANCIS = ROOT / "configs" / "plants" / "francis_medium_head.toml"
DURATION = 30.0
EVENTS = [
    {"t": 0.5, "action": "start"},
    {"t": 8.0, "action": "fault", "signal": "head", "kind": "noise", "value": 0.002},
    {"t": 12.0, "action": "fault", "signal": "head", "kind": "ok"},
    {"t": 14.0, "action": "fault", "signal": "power", "kind": "drop"},   # TPDO1 of one tick lost
    {"t": 14.02, "action": "fault", "signal": "power", "kind": "ok"},
    {"t": 24.0, "action": "breaker_close"},
    {"t": 27.0, "action": "power_setpoint", "value": 0.3},
]
# Default firmware and node options in every run: in lockstep nothing but a silence of
# several seconds (plant timeout 5 s, node --lockstep-wait 5 s) is judged on the wall clock,
# and the watchdog does not count a stopped process, so a 1 s pause anywhere changes nothing.
FW_ARGS = ()


@pytest.fixture(scope="module")
def scenario(tmp_path_factory):
    d = tmp_path_factory.mktemp("scen")
    return write_scenario(d / "startup_sync.toml", FRANCIS, DURATION, EVENTS, seed=11)


@pytest.fixture(scope="module")
def reference(scenario, tmp_path_factory):
    return run_loop(tmp_path_factory.mktemp("ref"), scenario, duration=DURATION, fw_args=FW_ARGS)


def _ok(run):
    assert run.fw_rc == 0, run.fw_err
    assert run.node_rc == 0, run.node_err


def test_lockstep_closed_loop_starts_the_unit(reference):
    _ok(reference)
    rows = read_rows(reference.plant_trace)
    ticks = int(round(DURATION / 0.02))
    assert [int(r["k"]) for r in rows] == list(range(ticks))
    s = reference.stats()
    assert s["sync_received"] == ticks and s["rpdo1_missing"] == 0 and s["rpdo2_missing"] == 0
    assert s["malformed"] == 0 and s["outputs_stale"] == 0 and s["tpdo_dropped"] == 1
    assert float(rows[0]["speed"]) == 0.0
    assert rows[25]["events"] == "start" and rows[25]["di_start"] == "1"
    # The firmware opened the gate and ran the unit up to rated speed (firmware outputs applied).
    speeds = [float(r["speed"]) for r in rows]
    assert max(float(r["gate_cmd"]) for r in rows) > 0.1
    assert abs(speeds[int(23.0 / 0.02)] - 1.0) < 0.05
    fw = read_rows(reference.fw_trace)
    assert len(fw) == ticks
    # Both sides see the same gate: the firmware's measured gate (A/D) vs the plant's truth.
    for k in (300, 800, 1400):
        assert abs(float(fw[k]["gate"]) - float(rows[k]["gate"])) < 0.005
    # The firmware's hand-written codec agrees with the DBC: every RPDO it sent decodes.
    for m in can.BLFReader(str(reference.plant_log)):
        if m.arbitration_id == RPDO1.frame_id:
            d = RPDO1.decode(bytes(m.data))
            assert 0.0 <= d["GateCmd"] <= 24.0


def test_lockstep_repeatable_across_speedup_and_pauses(reference, scenario, tmp_path):
    _ok(reference)

    def pause_both(ns, node, fw, run):
        # 30 s simulated at 10x takes ~3 s of wall time: pause the plant, then the firmware.
        time.sleep(0.8)
        run.notes["alive_at_node_pause"] = node.poll() is None and fw.poll() is None
        os.kill(node.pid, signal.SIGSTOP)
        time.sleep(1.0)
        os.kill(node.pid, signal.SIGCONT)
        time.sleep(0.3)
        run.notes["alive_at_fw_pause"] = fw.poll() is None
        os.kill(fw.pid, signal.SIGSTOP)
        time.sleep(1.0)
        os.kill(fw.pid, signal.SIGCONT)

    paused = run_loop(tmp_path / "paused", scenario, duration=DURATION, speedup=10.0, fw_args=FW_ARGS,
                      during=pause_both)
    _ok(paused)
    assert paused.notes["alive_at_node_pause"] and paused.notes["alive_at_fw_pause"], \
        "the run ended before the pauses: nothing was tested"
    ref_frames = tagged_frames(reference.plant_log)
    new_frames = tagged_frames(paused.plant_log)
    assert len(ref_frames) == int(round(DURATION / 0.02)) * 7 - 1
    assert by_tick(new_frames) == by_tick(ref_frames)
    assert by_tick(tagged_frames(paused.fw_log)) == by_tick(tagged_frames(reference.fw_log))
    assert csv_rows(paused.plant_trace) == csv_rows(reference.plant_trace)
    assert csv_rows(paused.fw_trace) == csv_rows(reference.fw_trace)


def test_lockstep_repeatable_run_to_run(reference, scenario, tmp_path):
    again = run_loop(tmp_path / "again", scenario, duration=DURATION, fw_args=FW_ARGS)
    _ok(again)
    assert by_tick(tagged_frames(again.plant_log)) == by_tick(tagged_frames(reference.plant_log))
    assert csv_rows(again.plant_trace) == csv_rows(reference.plant_trace)
    assert csv_rows(again.fw_trace) == csv_rows(reference.fw_trace)


def _ok_same(run, reference):
    _ok(run)
    assert by_tick(tagged_frames(run.plant_log)) == by_tick(tagged_frames(reference.plant_log))
    assert by_tick(tagged_frames(run.fw_log)) == by_tick(tagged_frames(reference.fw_log))
    assert csv_rows(run.plant_trace) == csv_rows(reference.plant_trace)
    assert csv_rows(run.fw_trace) == csv_rows(reference.fw_trace)


@pytest.mark.e2e
def test_lockstep_repeatable_on_a_loaded_machine(reference, scenario, tmp_path):
    """Two runs while two busy processes load both cores: identical frames and traces.

    In `make test-e2e`, not `make test`: its two busy processes take both cores for the length of
    two runs (about a minute of CPU, and they slow every test beside it). What it claims, that
    the wall clock never reaches the frames or traces in lockstep, `make test` checks harder in
    test_lockstep_repeatable_across_speedup_and_pauses (each process stopped for a second,
    same frames and traces bit for bit) and test_lockstep_repeatable_run_to_run."""
    _ok(reference)
    hogs = [subprocess.Popen([sys.executable, "-c", "while True: pass"]) for _ in range(2)]
    try:
        runs = [run_loop(tmp_path / f"hog{i}", scenario, duration=DURATION, fw_args=FW_ARGS) for i in range(2)]
    finally:
        for h in hogs:
            h.kill()
            h.wait(5)
    for run in runs:
        _ok_same(run, reference)
        s = run.stats()
        assert s["outputs_stale"] == 0 and s["rpdo1_missing"] == 0 and s["tpdo_dropped"] == 1


def test_lockstep_identical_with_the_receive_spin(reference, scenario, tmp_path):
    """The adaptive spin-then-block receive (the default on both sides: the firmware's polled
    driver, the node's receive thread) against the plain blocking receive (--rx-spin 0 on both
    sides): same frames, same traces."""
    _ok(reference)
    spun = run_loop(tmp_path / "spin", scenario, duration=DURATION, fw_args=FW_ARGS + ("--rx-spin", "0"),
                    node_args=("--rx-spin", "0"))
    _ok_same(spun, reference)
