"""`hil-plant node` through its command line, the test process playing the firmware.

Every test starts the real node in a private network namespace and talks to
it over udp_multicast with frames built by cantools from the DBC.
"""
from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import time
import tomllib

import can
import cantools
import pytest

from hil import netns
from tests.support.node_harness import (DB, HIL_PLANT, IO_HB, RPDO1, ROOT, SYNC, TPDO_IDS, Master, read_trace,
                                        start_node, stats, stop, stroke_ma, wait_ready, write_scenario)

pytestmark = pytest.mark.skipif(os.geteuid() != 0, reason="ip netns needs root")

FRANCIS = ROOT / "configs" / "plants" / "francis_medium_head.toml"
TP1, TP2, TP3, TP4 = TPDO_IDS
RATED_COUNTS = 200000
_IO = tomllib.loads(FRANCIS.read_text())["io"]
# Tolerances from the plant file's transducers: 6 sigma of noise + resolution + one A/D step.
GATE_TOL = 6 * _IO["gate"]["noise_std"] + _IO["gate"]["resolution"] + 24 / 65535 / 16
FREQ_TOL = 6 * _IO["unit_freq"]["noise_std"] * RATED_COUNTS + 1


@pytest.fixture
def ns():
    with netns.Namespace() as n:
        yield n


@pytest.fixture
def master(ns):
    m = Master(ns)
    yield m
    m.close()


def run_ticks(master, first, last, gate=None, skip_outputs=()):
    """SYNC first..last-1; outputs each tick unless in skip_outputs; returns TPDOs per tick."""
    seen = {}
    for k in range(first, last):
        got = master.sync(k)
        seen[k] = got
        if k not in skip_outputs and gate is not None:
            master.outputs(k, gate=gate(k) if callable(gate) else gate)
    return seen


def test_answers_sync_with_four_tagged_tpdos_and_follows_the_gate_command(ns, master, tmp_path):
    proc, files = start_node(ns, tmp_path, FRANCIS, "--initial", "no_load")
    wait_ready(master, proc)
    seen = run_ticks(master, 0, 150, gate=lambda k: 0.08 if k < 20 else 0.3)
    assert stop(proc) == 0
    for k, got in seen.items():
        assert set(got) == set(TPDO_IDS), f"tick {k}: got {sorted(got)}"
    rows = read_trace(files["trace"])
    assert [int(r["k"]) for r in rows] == list(range(150))
    # The A/D counts decode (DBC scale, 4-20 mA over the plant file's span 0..1) to the true gate.
    for k in (0, 60, 149):
        ma = seen[k][TP1]["GateStroke"]
        assert abs((ma - 4.0) / 16.0 - float(rows[k]["gate"])) < GATE_TOL
    # Rated speed at no load: one electrical period at 50 Hz = 200000 counts of 10 MHz.
    assert abs(seen[0][TP2]["UnitFreqCount"] - RATED_COUNTS) <= FREQ_TOL
    assert abs(seen[0][TP3]["GridFreqCount"] - RATED_COUNTS) <= 6 * _IO["grid_freq"]["noise_std"] * RATED_COUNTS + 1
    # The gate command of tick 20 is applied over [20T, 21T]: the gate opens afterwards.
    assert float(rows[20]["gate_cmd"]) == pytest.approx(0.3, abs=1e-4)
    assert float(rows[19]["gate_cmd"]) == pytest.approx(0.08, abs=1e-4)
    assert float(rows[149]["gate"]) > float(rows[20]["gate"]) + 0.01
    s = stats(files)
    assert s["sync_received"] == 150 and s["rpdo1_missing"] == 0 and s["malformed"] == 0


def test_missing_stale_and_malformed_outputs_are_counted_and_never_used(ns, master, tmp_path):
    proc, files = start_node(ns, tmp_path, FRANCIS, "--initial", "no_load", "--silent-timeout", "10")
    wait_ready(master, proc)
    for k in range(0, 60):
        master.sync(k)
        if k in (10, 11, 12):
            continue                                    # missing: hold the last command
        if k == 20:
            master.outputs(k - 1, gate=0.9)             # stale tag: must not be used
            master.outputs(k, gate=0.2)
            master.outputs(k, gate=0.95)                # a second, different copy: a conflict (issue 17),
                                                        # neither used, the last command (0.2) held
            continue
        if k == 30:
            master.send_raw(RPDO1.frame_id, b"\x1e\x00\x01")        # wrong length
            master.send_raw(0x123, b"\x00")                         # not ours
            # A datagram that is not a frame at all must not kill the receive thread.
            with ns.inside():
                s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
            s.setsockopt(socket.IPPROTO_IP, socket.IP_MULTICAST_TTL, 0)
            s.sendto(b"\xff\x00garbage", (netns.DEFAULT_GROUP, netns.DEFAULT_PORT))
            s.close()
        master.outputs(k, gate=0.1 if k < 10 else 0.2)
    got = master.sync(60)
    assert set(got) == set(TPDO_IDS), "the node stopped answering after bad frames"
    master.outputs(60, gate=0.2)
    time.sleep(0.3)
    assert stop(proc) == 0
    rows = read_trace(files["trace"])
    for k in (10, 11, 12):
        assert rows[k]["outputs"] == "missing" and rows[k]["gate_cmd_rx"] == ""
        assert float(rows[k]["gate_cmd"]) == pytest.approx(0.1, abs=1e-4)
    assert float(rows[20]["gate_cmd"]) == pytest.approx(0.2, abs=1e-4)
    s = stats(files)
    assert s["rpdo1_missing"] == 3 + 1 and s["rpdo2_missing"] == 3   # + the conflicting RPDO1 of tick 20
    assert s["outputs_stale"] == 2 and s["outputs_duplicate"] == 1 and s["outputs_conflict"] == 1
    # 0x123 is not ours: stopped by the node's receive filter before it is even counted
    assert s["malformed"] == 1 and s["unknown_frames"] == 0 and s["bus_errors"] >= 1


def test_scenario_events_apply_at_their_tick(ns, master, tmp_path):
    scen = write_scenario(tmp_path / "ev.toml", FRANCIS, 2.0, [
        {"t": 0.1, "action": "start"},
        {"t": 0.205, "action": "power_setpoint", "value": 0.5},
        {"t": 0.3, "action": "control_mode", "value": "power"},
        {"t": 0.4, "action": "load", "value": 0.1},
        {"t": 0.5, "action": "fault", "signal": "gate", "kind": "stuck"},
        {"t": 0.6, "action": "fault", "signal": "unit_freq", "kind": "open_circuit"},
        {"t": 0.7, "action": "fault", "signal": "head", "kind": "off"},
        {"t": 0.8, "action": "fault", "signal": "power", "kind": "drop"},
        {"t": 0.9, "action": "fault", "signal": "power", "kind": "ok"},
        {"t": 1.0, "action": "estop"},
    ])
    proc, files = start_node(ns, tmp_path, FRANCIS, "--initial", "no_load", scenario=scen)
    wait_ready(master, proc)
    seen = {}
    for k in range(0, 60):
        seen[k] = master.sync(k, expect=4 if not 40 <= k < 45 else 3, timeout=3.0 if not 40 <= k < 45 else 0.3)
        master.outputs(k, gate=0.08 if k < 25 else 0.5)
    assert stop(proc) == 0
    rows = read_trace(files["trace"])
    start_bits = [seen[k][TP3]["StartRequest"] for k in range(0, 30)]
    assert start_bits == [0] * 5 + [1] * 10 + [0] * 15        # t = 0.1 s -> tick 5, 0.2 s pulse
    assert seen[10][TP4]["PowerSetpoint"] == 0.0 and seen[11][TP4]["PowerSetpoint"] == pytest.approx(0.5, abs=1e-4)
    assert seen[14][TP3]["ControlModeRequest"] == 0 and seen[15][TP3]["ControlModeRequest"] == 2
    assert rows[20]["events"] == "load=0.1" and float(rows[19]["load"]) == 0.0
    assert float(rows[21]["load"]) == pytest.approx(0.1)
    stuck = seen[25][TP1]["GateStroke"]
    assert all(seen[k][TP1]["GateStroke"] == stuck for k in range(25, 40))
    assert float(rows[39]["gate"]) > float(rows[25]["gate"]) + 0.01     # the true gate moved on
    assert all(seen[k][TP2]["UnitFreqCount"] == 0 for k in range(30, 60))
    assert all(seen[k][TP2]["Head"] == 0.0 for k in range(35, 60))
    assert all(TP1 not in seen[k] for k in range(40, 45)) and TP1 in seen[45]
    assert seen[49][TP3]["EstopRequest"] == 0 and seen[50][TP3]["EstopRequest"] == 1
    assert rows[50]["events"] == "estop"
    assert stats(files)["tpdo_dropped"] == 5


def test_input_frame_faults_delay_and_garbage(ns, master, tmp_path):
    scen = write_scenario(tmp_path / "frames.toml", FRANCIS, 2.0, [
        {"t": 0.2, "action": "fault", "signal": "input_frames", "kind": "delay", "value": 3},
        {"t": 0.4, "action": "fault", "signal": "input_frames", "kind": "garbage"},
        {"t": 0.5, "action": "fault", "signal": "input_frames", "kind": "ok"},
    ], seed=7)
    proc, files = start_node(ns, tmp_path, FRANCIS, "--initial", "no_load", scenario=scen)
    wait_ready(master, proc)
    # Delayed frames carry the tick of their sample: tick 10..19 answer with 7..16.
    for k in range(0, 30):
        master.send(SYNC, {"SyncTick": k})
        if 10 <= k < 20:
            got = master.collect(k - 3, 3.0, 4)
            assert set(got) == set(TPDO_IDS), f"tick {k}: delayed frames of {k - 3} missing"
        elif 20 <= k < 25:
            got = master.collect(k, 0.3, 4)
            assert not any(isinstance(key, int) for key in got)
        else:
            got = master.collect(k, 3.0, 4)
            assert set(got) == set(TPDO_IDS)
        master.outputs(k, gate=0.08)
    assert stop(proc) == 0
    assert stats(files)["tpdo_garbage"] == 20


def test_silent_firmware_close_with_sync_running(ns, master, tmp_path):
    proc, files = start_node(ns, tmp_path, FRANCIS, "--initial", "no_load", "--silent-firmware", "close",
                             "--silent-timeout", "0.2")
    wait_ready(master, proc)
    run_ticks(master, 0, 20, gate=0.3)
    run_ticks(master, 20, 120)                     # SYNC goes on, outputs stop
    assert stop(proc) == 0
    rows = read_trace(files["trace"])
    # 0.2 s = 10 ticks without outputs: ticks 20..28 hold, tick 29 engages the safe reaction.
    assert [rows[k]["outputs"] for k in range(20, 29)] == ["missing"] * 9
    assert rows[29]["outputs"] == "safe_close" and "silent_firmware_close" in rows[29]["node_events"]
    assert float(rows[29]["gate_cmd"]) == 0.0
    assert float(rows[119]["gate"]) < float(rows[29]["gate"]) - 0.05
    assert stats(files)["safe_reactions"] == 1


def test_silent_firmware_hold_and_release_when_outputs_return(ns, master, tmp_path):
    proc, files = start_node(ns, tmp_path, FRANCIS, "--initial", "no_load", "--silent-firmware", "hold",
                             "--silent-timeout", "0.1")
    wait_ready(master, proc)
    run_ticks(master, 0, 40, gate=0.4)
    run_ticks(master, 40, 80)
    run_ticks(master, 80, 90, gate=0.1)
    assert stop(proc) == 0
    rows = read_trace(files["trace"])
    held = float(rows[44]["gate_cmd"])
    assert rows[44]["outputs"] == "safe_hold"
    assert held == pytest.approx(float(rows[44]["gate"]), abs=1e-12)
    assert all(float(rows[k]["gate_cmd"]) == held for k in range(44, 80))
    assert rows[80]["outputs"] == "ok" and "firmware_outputs_back" in rows[80]["node_events"]


def test_transport_delay_shifts_the_applied_command(ns, master, tmp_path):
    proc, files = start_node(ns, tmp_path, FRANCIS, "--initial", "no_load", "--transport-delay", "3")
    wait_ready(master, proc)
    run_ticks(master, 0, 30, gate=lambda k: 0.08 if k < 10 else 0.5)
    assert stop(proc) == 0
    rows = read_trace(files["trace"])
    assert float(rows[10]["gate_cmd_rx"]) == pytest.approx(0.5, abs=1e-4)
    assert [round(float(rows[k]["gate_cmd"]), 3) for k in range(9, 15)] == [0.08, 0.08, 0.08, 0.08, 0.5, 0.5]


def test_firmware_gone_in_lockstep_free_run_safe_reaction_then_exit(ns, master, tmp_path):
    proc, files = start_node(ns, tmp_path, FRANCIS, "--initial", "no_load", "--lockstep-wait", "0.5",
                             "--exit-after", "2.5", "--free-run-speedup", "20", "--silent-firmware", "close")
    wait_ready(master, proc)
    run_ticks(master, 0, 30, gate=0.3)
    assert proc.wait(20) == 3
    rows = read_trace(files["trace"])
    assert "firmware_silent_no_sync" in rows[30]["node_events"]
    free = [r for r in rows if r["outputs"] == "free_run"]
    assert len(free) > 50                           # the plant kept running on its own clock
    assert all(float(r["gate_cmd"]) == 0.0 for r in free)
    assert float(free[-1]["gate"]) < float(rows[29]["gate"]) - 0.05
    s = stats(files)
    assert s["exit"] == 3 and s["free_run_ticks"] == len(free)


def test_sigterm_flushes_trace_and_a_log_that_cantools_decodes(ns, master, tmp_path):
    proc, files = start_node(ns, tmp_path, FRANCIS, "--initial", "no_load")
    wait_ready(master, proc)
    run_ticks(master, 0, 40, gate=0.2)
    time.sleep(0.3)                                # let the outputs of tick 39 arrive
    os.kill(proc.pid, signal.SIGTERM)
    assert proc.wait(10) == 0
    assert len(read_trace(files["trace"])) == 40
    frames = list(can.BLFReader(str(files["log"])))
    ids = [m.arbitration_id for m in frames]
    assert ids.count(SYNC.frame_id) == 40 and all(ids.count(i) == 40 for i in TPDO_IDS)
    assert ids.count(RPDO1.frame_id) == 40
    # cantools decodes every cycle frame of the recording with the DBC.
    for m in frames:
        if m.arbitration_id in TPDO_IDS + [SYNC.frame_id, RPDO1.frame_id]:
            DB.decode_message(m.arbitration_id, bytes(m.data))
    # python -m can.logconvert -> candump log -> `cantools decode` (the command-line tool).
    candump = tmp_path / "bus.log"
    subprocess.run([sys.executable, "-m", "can.logconvert", str(files["log"]), str(candump)], check=True,
                   capture_output=True)
    cantools_cli = os.path.join(os.path.dirname(sys.executable), "cantools")
    decoded = subprocess.run([cantools_cli, "decode", str(ROOT / "configs" / "governor.dbc")],
                             input=candump.read_text(), capture_output=True, text=True, check=True).stdout
    assert decoded.count("IO_TPDO1_Analog(") == 40 and "GateStroke:" in decoded
    assert decoded.count("SYNC(") == 40
    # python -m can.player replays the recording onto a bus (here: the namespace's).
    while master.bus.recv(0.05) is not None:
        pass
    player = ns.popen([sys.executable, "-m", "can.player", "-i", "udp_multicast", "-c", netns.DEFAULT_GROUP,
                       "--bus-kwargs", "hop_limit=0", "fd=False", "--ignore-timestamps", "-g", "0.001",
                       str(files["log"])], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    replayed = []
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline:          # read while it plays: the socket buffer is small
        m = master.bus.recv(0.5)
        if m is not None:
            replayed.append(m.arbitration_id)
        elif player.poll() is not None:
            break
    assert player.wait(10) == 0, player.stderr.read()
    assert replayed.count(SYNC.frame_id) == 40 and replayed.count(TP1) == 40


def test_asc_log(ns, master, tmp_path):
    proc, files = start_node(ns, tmp_path, FRANCIS, "--initial", "no_load", log="bus.asc")
    wait_ready(master, proc)
    run_ticks(master, 0, 10, gate=0.2)
    assert stop(proc) == 0
    frames = list(can.ASCReader(str(files["log"])))
    assert sum(m.arbitration_id == SYNC.frame_id for m in frames) == 10


def test_bad_configuration_is_a_clear_error(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text("[plant]\nname = 'x'\n")
    done = subprocess.run([HIL_PLANT, "node", "--plant", str(bad), "--bus", "virtual"], capture_output=True, text=True)
    assert done.returncode == 2 and "bad.toml" in done.stderr
    done = subprocess.run([HIL_PLANT, "node", "--plant", str(FRANCIS), "--bus", "udp_multicast:10.1.1.1"],
                          capture_output=True, text=True)
    assert done.returncode == 2 and "multicast" in done.stderr
    # udp_multicast outside a private namespace is refused (nothing may leave loopback).
    done = subprocess.run([HIL_PLANT, "node", "--plant", str(FRANCIS), "--bus", "udp_multicast"],
                          capture_output=True, text=True)
    assert done.returncode == 2 and "namespace" in done.stderr
    # without --bus the node picks udp_multicast here (no vcan), so the same refusal
    done = subprocess.run([HIL_PLANT, "node", "--plant", str(FRANCIS)], capture_output=True, text=True)
    assert done.returncode == 2 and "udp_multicast" in done.stderr and "namespace" in done.stderr
    scen = write_scenario(tmp_path / "s.toml", FRANCIS, 1.0, [
        {"t": 0.1, "action": "fault", "signal": "input_frames", "kind": "bias", "value": 0.1}])
    done = subprocess.run([HIL_PLANT, "node", "--plant", str(FRANCIS), "--bus", "virtual", "--scenario", str(scen)],
                          capture_output=True, text=True)
    assert done.returncode == 2 and "s.toml" in done.stderr and "bias" in done.stderr
    done = subprocess.run([HIL_PLANT, "node", "--plant", str(FRANCIS), "--bus", "virtual", "--rx-spin", "-1"],
                          capture_output=True, text=True)
    assert done.returncode == 2 and "--rx-spin" in done.stderr
    # a CAN database that does not load: exit 2 like every other bad input (was 1, issue 17)
    (tmp_path / "bad.dbc").write_text("garbage\n")
    done = subprocess.run([HIL_PLANT, "node", "--plant", str(FRANCIS), "--bus", "virtual", "--dbc",
                           str(tmp_path / "bad.dbc")], capture_output=True, text=True)
    assert done.returncode == 2 and "bad.dbc: cannot load the CAN database" in done.stderr


def test_synchronizer_grid_ramp_breaker_open_and_emergency_shutdown(ns, master, tmp_path):
    scen = write_scenario(tmp_path / "sync.toml", FRANCIS, 2.0, [
        {"t": 0.0, "action": "grid_freq", "value": 1.01},
        {"t": 0.1, "action": "breaker_close"},
        {"t": 0.3, "action": "grid_freq", "value": 1.0, "ramp": 0.05},
        {"t": 0.8, "action": "breaker_open"},
    ])
    proc, files = start_node(ns, tmp_path, FRANCIS, "--initial", "no_load", scenario=scen)
    wait_ready(master, proc)
    seen = {}
    permit_from = 28       # the governor's SyncPermit DO, sent in RPDO2 of ticks >= 28
    for k in range(60):
        seen[k] = master.sync(k)
        if k < 50:
            master.outputs(k, gate=0.08, SyncPermit=int(k >= permit_from))
        else:
            master.outputs(k, gate=0.3, EmergencyShutdown=1)
    assert stop(proc) == 0
    rows = read_trace(files["trace"])
    # State columns at kT; an input an event changes at tick k acts over [kT, (k+1)T]: row k+1.
    grid = [float(r["grid_freq"]) for r in rows]
    assert grid[0] == 1.0 and grid[1] == 1.01 and grid[16] == 1.01
    assert grid[17] == pytest.approx(1.01 - 0.05 * 0.02) and grid[40] == 1.0     # 0.05 pu/s ramp from tick 15
    assert abs(seen[1][TP3]["GridFreqCount"] - RATED_COUNTS / 1.01) <= 6 * _IO["grid_freq"]["noise_std"] * RATED_COUNTS + 1
    closed = [k for k in range(60) if seen[k][TP3]["GenBreakerClosed"]]
    assert closed, "the synchronizer never closed the breaker"
    first = closed[0]
    # Not before the slip is within the window AND the governor permits (its DO of tick k is
    # seen at tick k + 1), then after the 0.1 s dwell (5 ticks).
    in_window = next(k for k in range(59) if abs(float(rows[k]["speed"]) - grid[k + 1]) <= 0.004)
    assert in_window < permit_from, "the slip must be in the window before the permit for this test"
    assert first == permit_from + 1 + 4
    assert rows[permit_from]["do_sync_permit"] == "1" and rows[permit_from - 1]["do_sync_permit"] == "0"
    assert "breaker_closed_by_synchronizer" in rows[first]["node_events"]
    assert closed == list(range(first, 40))                       # breaker_open at t = 0.8 s
    assert rows[40]["events"] == "breaker_open" and rows[40]["breaker"] == "1" and rows[41]["breaker"] == "0"
    # Emergency shutdown DO: the guide vanes close whatever the D/A command says.
    assert float(rows[55]["gate_cmd_rx"]) == pytest.approx(0.3, abs=1e-4)
    assert all(float(rows[k]["gate_cmd"]) == 0.0 for k in range(50, 60))
    assert rows[50]["do_emergency_shutdown"] == "1"


def test_missed_duplicate_and_restarted_sync(ns, master, tmp_path):
    proc, files = start_node(ns, tmp_path, FRANCIS, "--initial", "no_load", "--silent-timeout", "10")
    wait_ready(master, proc)
    run_ticks(master, 0, 10, gate=0.1)
    assert set(master.sync(12)) == set(TPDO_IDS)        # SYNC 10 and 11 lost: integrated through
    master.outputs(12, gate=0.1)
    assert master.sync(12, timeout=0.3) == {}            # duplicate: no second answer
    run_ticks(master, 13, 15, gate=0.1)
    assert master.sync(3, timeout=0.3) == {}             # a jump without a boot-up: refused (issue 17)
    assert master.sync(15 + 5000, timeout=0.3) == {}     # ... forward too (a second SYNC producer)
    master.send_raw(0x701, bytes([0x00]))                # the firmware restarted: boot-up heartbeat,
    assert set(master.sync(3)) == set(TPDO_IDS)          # then its new count: follow it
    master.outputs(3, gate=0.1)
    assert stop(proc) == 0
    rows = read_trace(files["trace"])
    assert [int(r["k"]) for r in rows] == list(range(15)) + [3]
    assert [rows[k]["outputs"] for k in (10, 11)] == ["missing", "missing"]
    assert "sync_restart:14->3" in rows[15]["node_events"]
    assert float(rows[15]["t"]) == pytest.approx(0.3)   # plant time goes on, one period per SYNC taken
    s = stats(files)
    assert s["sync_missed"] == 2 and s["sync_duplicate"] == 1 and s["sync_restart"] == 1
    assert s["sync_refused"] == 2


def test_conflicting_rpdo_copies_are_not_used(ns, master, tmp_path):
    """Two different RPDO1 tagged k after SYNC(k) (a spoofed one first): neither drives the plant,
    the last command is held; an identical second copy is only a duplicate (issue 17)."""
    proc, files = start_node(ns, tmp_path, FRANCIS, "--initial", "no_load", "--silent-timeout", "10")
    wait_ready(master, proc)
    run_ticks(master, 0, 5, gate=0.2)
    master.sync(5)
    master.outputs(5, gate=1.0)                          # the spoofer, faster than the firmware
    master.outputs(5, gate=0.2)                          # the firmware's own
    master.sync(6)
    master.outputs(6, gate=0.2)
    master.outputs(6, gate=0.2)                          # an identical copy: duplicate
    master.sync(7)
    assert stop(proc) == 0
    rows = read_trace(files["trace"])
    assert float(rows[5]["gate_cmd"]) == pytest.approx(0.2, abs=1e-3) and rows[5]["outputs"] == "missing"
    assert "outputs_conflict:rpdo1" in rows[5]["events"]
    assert all(float(r["gate_cmd"]) < 0.25 for r in rows)
    s = stats(files)
    assert s["outputs_conflict"] >= 1 and s["outputs_duplicate"] >= 1


def test_seed_option_changes_the_transducer_noise(ns, master, tmp_path):
    def gate_counts(sub, *extra):
        (tmp_path / sub).mkdir()
        proc, files = start_node(ns, tmp_path / sub, FRANCIS, "--initial", "no_load", *extra)
        wait_ready(master, proc)
        seen = run_ticks(master, 0, 20, gate=0.08)
        assert stop(proc) == 0
        return [seen[k][TP1]["GateStroke"] for k in range(20)]

    default = gate_counts("a")
    seeded = gate_counts("b", "--seed", "5")
    assert default != seeded                       # another noise realisation
    # both are the same true gate plus the plant file's noise (std 0.0005 pu)
    assert all(abs(a - b) < 16 * 2 * GATE_TOL for a, b in zip(default, seeded))


def test_can_viewer_shows_the_run_live(ns, master, tmp_path):
    """`python -m can.viewer` (curses: run under a pseudo-terminal) on the namespace's bus
    shows the node's frames while a run goes on, and quits on 'q'."""
    import pty
    import select as _select
    proc, files = start_node(ns, tmp_path, FRANCIS, "--initial", "no_load")
    wait_ready(master, proc)
    mfd, sfd = pty.openpty()
    env = dict(os.environ, TERM="xterm", LINES="40", COLUMNS="120")
    viewer = ns.popen([sys.executable, "-m", "can.viewer", "-i", "udp_multicast", "-c", netns.DEFAULT_GROUP,
                       "--bus-kwargs", "hop_limit=0", "fd=False"],
                      stdin=sfd, stdout=sfd, stderr=sfd, env=env, start_new_session=True)
    os.close(sfd)
    screen = b""
    try:
        deadline = time.monotonic() + 30.0
        k = 0
        while time.monotonic() < deadline and not (b"0x182" in screen and b"0x080" in screen):
            master.sync(k)
            master.outputs(k, gate=0.08)
            k += 1
            while _select.select([mfd], [], [], 0.02)[0]:
                try:
                    screen += os.read(mfd, 65536)
                except OSError:
                    break
        assert viewer.poll() is None, screen.decode(errors="replace")[-2000:]
        os.write(mfd, b"q")
        assert viewer.wait(10) == 0
    finally:
        if viewer.poll() is None:
            viewer.kill()
            viewer.wait(5)
        os.close(mfd)
        stop(proc)
    for cid in (b"0x080", b"0x182", b"0x282", b"0x382", b"0x482", b"0x202"):
        assert cid in screen, f"can.viewer did not show {cid.decode()}"


def test_receiver_delivers_in_order_survives_errors_and_produces_heartbeats_when_idle():
    """The node's receive thread: frames reach the listener in bus order, a recv() that raises
    (a malformed datagram) is counted through on_error and the thread goes on, a bus with
    nothing to read ends in the blocking recv, the heartbeat goes out from this thread every
    100 ms only once what was received is handled, stop() ends the thread."""
    import threading
    from hil.node import HEARTBEAT_PERIOD, NMT_PREOP, _Receiver

    class Node:
        def __init__(self):
            self.lock = threading.RLock()
            self.last_sync_wall = None
            self.beats = []

        def send_heartbeat(self, state):
            self.beats.append((state, len(box.got)))

    class Box(can.Listener):
        def __init__(self):
            self.got, self.errors = [], []

        def on_message_received(self, msg):
            self.got.append(msg.arbitration_id)

        def on_error(self, exc):
            self.errors.append(exc)

        __call__ = on_message_received

    bus = can.Bus(interface="virtual", channel="node-spin-rx", ignore_config=True)
    peer = can.Bus(interface="virtual", channel="node-spin-rx", ignore_config=True)
    real_recv = bus._recv_internal
    state = {"n": 0, "blocking": 0}

    def flaky(timeout):
        state["n"] += 1
        if timeout:
            state["blocking"] += 1
        if state["n"] in (3, 4):
            raise can.CanOperationError("malformed datagram")
        return real_recv(timeout)

    bus._recv_internal = flaky
    box = Box()
    node = Node()
    rx = _Receiver(bus, box, spin=5, node=node, timeout=0.02)
    try:
        for fid in (0x080, 0x202, 0x302):
            peer.send(can.Message(arbitration_id=fid, is_extended_id=False, data=bytes(4)))
        deadline = time.monotonic() + 5.0
        while len(box.got) < 3 and time.monotonic() < deadline:
            time.sleep(0.01)
        assert box.got == [0x080, 0x202, 0x302]
        assert len(box.errors) == 2 and all(isinstance(e, can.CanOperationError) for e in box.errors)
        time.sleep(0.1)
        assert state["blocking"] >= 2          # idle: it blocks in recv(timeout), not spinning
        assert rx._thread.is_alive()
        time.sleep(3 * HEARTBEAT_PERIOD)
        assert len(node.beats) >= 2 and all(st == NMT_PREOP for st, _ in node.beats)
        assert node.beats[-1][1] == 3          # sent after every received frame was handled
    finally:
        rx.stop()
        bus.shutdown()
        peer.shutdown()
    assert not rx._thread.is_alive()


def test_receiver_spin_adapts_to_whether_the_next_frame_comes_during_it(monkeypatch):
    """--rx-spin N: after a frame the receive thread polls without blocking, SPIN_MIN times at
    first; a spin that finds the next frame doubles the next one (up to N), a spin that finds
    nothing halves it (not below SPIN_MIN), then the thread blocks; --rx-spin 0 never spins."""
    import threading
    from hil.node import receive
    from hil.node.receive import SPIN_MIN, _Receiver
    monkeypatch.setattr(receive, "HEARTBEAT_PERIOD", 3600.0)   # no heartbeat poll among the counted ones

    class Node:
        lock = threading.RLock()
        last_sync_wall = None

        def send_heartbeat(self, state):
            pass

    for spin in (8, 0):
        bus = can.Bus(interface="virtual", channel=f"node-adapt-{spin}", ignore_config=True)
        peer = can.Bus(interface="virtual", channel=f"node-adapt-{spin}", ignore_config=True)
        for fid in (0x080, 0x202, 0x302, 0x080):     # queued before the thread starts: each spin finds one
            peer.send(can.Message(arbitration_id=fid, is_extended_id=False, data=bytes(4)))
        real_recv = bus._recv_internal
        calls, got = [], []

        def counting(timeout, calls=calls, real_recv=real_recv):
            calls.append(timeout)
            return real_recv(timeout)

        bus._recv_internal = counting
        rx = _Receiver(bus, got.append, spin, Node(), timeout=0.02)
        try:
            deadline = time.monotonic() + 5.0
            while (len(got) < 4 or len(calls) < (13 if spin else 2)) and time.monotonic() < deadline:
                time.sleep(0.01)
            time.sleep(0.05)
            first = list(calls)
            peer.send(can.Message(arbitration_id=0x202, is_extended_id=False, data=bytes(4)))
            while len(got) < 5 and time.monotonic() < deadline:
                time.sleep(0.01)
            time.sleep(0.05)
            later = calls[len(first):]
        finally:
            rx.stop()
            bus.shutdown()
            peer.shutdown()
        # a frame that came while the thread slept: then a spin of the halved number, nothing found
        assert later.count(0.0) == (4 if spin else 0) and (rx.budget == 2 if spin else rx.budget == 0)
        calls = first
        assert [m.arbitration_id for m in got][:4] == [0x080, 0x202, 0x302, 0x080]
        # the first frame from a blocking recv; then spins of 2 (found), 4 (found), 8 (found),
        # 16 -> capped at 8 (nothing), then blocked again; without a spin: blocking recvs only
        assert calls[0] > 0.0
        if spin:
            assert calls[1:4] == [0.0, 0.0, 0.0] and calls[4:12] == [0.0] * 8 and calls[12] > 0.0
        else:
            assert all(t > 0.0 for t in calls)


def test_node_for_a_controller_that_was_already_running(ns, master, tmp_path):
    """`--tick-origin first-sync --exit-at-end` (hil-bench run --firmware external): scenario
    time starts at the first SYNC heard (here k = 5000), events apply relative to it, the trace
    counts ticks from 0, and the node leaves once the scenario's last row is written although
    SYNC goes on."""
    scen = write_scenario(tmp_path / "s.toml", FRANCIS, 1.0, [{"t": 0.4, "action": "start"}])
    proc, files = start_node(ns, tmp_path, FRANCIS, "--initial", "no_load", "--tick-origin", "first-sync",
                             "--exit-at-end", scenario=scen)
    wait_ready(master, proc)
    k = 5000
    while proc.poll() is None and k < 5200:
        master.sync(k, timeout=1.0)
        master.outputs(k, gate=0.1)
        k += 1
    assert proc.wait(10) == 0
    assert 5050 <= k < 5200, "the node did not leave at the end of the scenario"
    rows = read_trace(files["trace"])
    assert [int(r["k"]) for r in rows][:50] == list(range(50))
    assert float(rows[10]["t"]) == pytest.approx(0.2)
    starts = [int(r["k"]) for r in rows if r["di_start"] == "1"]
    assert starts and starts[0] == 20          # t = 0.4 s after the first SYNC heard



@pytest.mark.parametrize("option, path, says", [
    ("--trace", "/nonexistent-dir/plant_trace.csv", "--trace /nonexistent-dir/plant_trace.csv: No such file"),
    ("--log", "{tmp}/bus.unknownformat", "No write support for unknown log format"),
    ("--log", "/nonexistent-dir/bus.blf", "--log /nonexistent-dir/bus.blf: No such file"),
])
def test_unwritable_trace_or_unknown_log_format_is_a_clear_error(tmp_path, option, path, says):
    """Issue 17, point 4: one line saying what is wrong, exit status 2 (bad configuration), no
    traceback, nothing left behind."""
    p = subprocess.run([HIL_PLANT, "node", "--plant", str(FRANCIS), "--bus", "virtual", option,
                        path.format(tmp=tmp_path), "--exit-after", "1"], capture_output=True, text=True, timeout=60)
    assert p.returncode == 2, p.stderr
    assert says in p.stderr and "Traceback" not in p.stderr, p.stderr
    assert not list(tmp_path.iterdir())
