"""The closed loop on a real kernel SocketCAN bus (vcan0): `make test-vcan`.

Run where the kernel has CAN (TEST_SOCKETCAN=vcan0): natively on a Linux workstation, or in
the throwaway VM of scripts/vcan_vm.py on a kernel without CAN (HIL_IN_VM=1 there: Python
runs several times slower, so the scenarios are cut to their first tens of seconds, the
bench gets longer wall-time limits, and the one realtime test is skipped). `make test`
deselects these tests (-m "not socketcan"); `make test-vcan` runs only them.

What a kernel bus does that the udp_multicast stand-in does not: frames sent before a
socket is bound are lost (the start-up race), a socket never reads its own frames back,
receive filters run in the kernel, an interface can go down, the transmit queue can
overflow (ENOBUFS), and other tools (can-utils) share the bus.
"""
from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import can
import pytest

from hil import netns
from tests.support.c_host import governor_fw_c
from tests.support.loop_harness import by_tick, csv_rows, read_rows, run_loop, tagged_frames
from tests.support.node_harness import DB, GOVERNOR_FW, HIL_PLANT, ROOT, write_scenario
from tests.support.scenario_cut import cut_scenario

IFACE = os.environ.get("TEST_SOCKETCAN", "")
IN_VM = os.environ.get("HIL_IN_VM") == "1"
pytestmark = [
    pytest.mark.socketcan,
    pytest.mark.timeout(1800),     # a TCG VM runs a bench run in minutes, not seconds
    pytest.mark.skipif(not IFACE, reason="set TEST_SOCKETCAN=vcan0 to run the SocketCAN closed-loop tests "
                                         "(make test-vcan does, natively or in a VM)"),
]

FRANCIS = ROOT / "configs" / "plants" / "francis_medium_head.toml"
SCENARIOS = ROOT / "configs" / "scenarios"
HIL_BENCH = str(Path(sys.executable).parent / "hil-bench")
# wall-time limits that hold on a TCG VM (~40 lockstep ticks/s, ~20 s to start a process)
WALL = ["--wall-timeout", "1200", "--ready-timeout", "180"]
BUS = f"socketcan:{IFACE}"
# the firmware waits this long at boot for the node (started first): a loaded TCG VM can take
# minutes to start a Python process
BOOT = ("--boot-wait", "900")


def ip(*args: str) -> None:
    subprocess.run(["ip", *args], check=True, capture_output=True, timeout=30)


def bench(scenario: Path, out: Path, *extra: str, timeout: float = 1500) -> subprocess.CompletedProcess:
    return subprocess.run([HIL_BENCH, "run", str(scenario), "--out", str(out), "--force", "--mode", "lockstep",
                           *WALL, *extra], capture_output=True, text=True, timeout=timeout, cwd=ROOT)


@pytest.fixture(autouse=True)
def healthy_interface():
    """Every test ends with the interface up and its transmit queue as it was."""
    qlen = Path(f"/sys/class/net/{IFACE}/tx_queue_len").read_text().strip() if IFACE else ""
    yield
    if IFACE:
        ip("link", "set", IFACE, "txqueuelen", qlen)
        ip("link", "set", IFACE, "up")


def test_socketcan_interface_is_there():
    assert netns.socketcan_available(IFACE), f"TEST_SOCKETCAN={IFACE}: interface cannot be opened"
    assert netns.default_bus_spec(IFACE) == f"socketcan:{IFACE}"


def test_lockstep_loop_on_socketcan_is_repeatable(tmp_path):
    """The start-up race: the firmware waits for the node's heartbeat before SYNC(0), so no
    tick is lost on a bus that drops frames sent before the peer's socket is bound; two runs
    at different pace give the same frames and traces."""
    scen = write_scenario(tmp_path / "s.toml", FRANCIS, 10.0, [{"t": 0.5, "action": "start"}])
    a = run_loop(tmp_path / "a", scen, duration=10.0, bus=BUS, timeout=900, fw_args=BOOT)
    b = run_loop(tmp_path / "b", scen, duration=10.0, speedup=20.0, bus=BUS, timeout=900, fw_args=BOOT)
    for run in (a, b):
        assert run.fw_rc == 0, run.fw_err
        assert run.node_rc == 0, run.node_err
    rows = read_rows(a.plant_trace)
    assert len(rows) == 500 and rows[0]["k"] == "0" and a.stats()["rpdo1_missing"] == 0
    assert by_tick(tagged_frames(a.plant_log)) == by_tick(tagged_frames(b.plant_log))
    assert csv_rows(a.plant_trace) == csv_rows(b.plant_trace)
    # SocketCAN never hands a socket its own frames back, and the receive filters pass only
    # what each side consumes: nothing of its own, nothing unknown
    assert "own-echo dropped 0 unknown 0" in a.fw_err, a.fw_err
    assert a.stats()["unknown_frames"] == 0


CUTS = {"default": 30.0, "sensor_fault_gate": 27.0, "load_rejection_25": 32.0}


@pytest.fixture(scope="module")
def bench_runs(tmp_path_factory):
    """{scenario: (cut scenario file, {(bus, firmware): run dir})}, each run made once, when first
    asked for (``firmware`` "c": the C build, governor-fw-c, built first)."""
    made: dict = {}

    def get(name: str, bus: str, firmware: str = "python"):
        if name not in made:
            tmp = tmp_path_factory.mktemp(name)
            made[name] = (cut_scenario(SCENARIOS / f"{name}.toml", CUTS[name], tmp / f"{name}.toml"), {})
        scen, runs = made[name]
        if (bus, firmware) not in runs:
            if firmware == "c":
                governor_fw_c()
            out = scen.parent / (bus.split(":")[0] + ("" if firmware == "python" else f"-{firmware}"))
            done = bench(scen, out, "--bus", bus, "--firmware", firmware)
            assert done.returncode in (0, 1), done.stdout + done.stderr + _logs(out)
            runs[bus, firmware] = out
        return scen, runs[bus, firmware]
    return get


def _logs(out: Path) -> str:
    return "".join(f"\n--- {p.name}:\n{p.read_text(errors='replace')[-3000:]}" for p in sorted(out.glob("*.log")))


@pytest.mark.parametrize("name", list(CUTS))
def test_lockstep_trace_is_the_same_on_vcan_and_udp_multicast(bench_runs, name):
    """Bus independence: the bench's trace.csv over socketcan:vcan0 is byte-identical to the
    same run over udp_multicast (the default run, a sensor fault, a load rejection; cut to
    their first seconds so that they fit a VM's budget)."""
    cut = CUTS[name]
    runs = {bus: bench_runs(name, bus)[1] for bus in (BUS, "udp_multicast")}
    a, b = ((runs[k] / "trace.csv").read_bytes() for k in (BUS, "udp_multicast"))
    assert len(a.splitlines()) == int(round(cut / 0.02)) + 2   # the header, then ticks 0 .. cut/T
    rows_a, rows_b = a.splitlines(), b.splitlines()
    first = next((i for i, (x, y) in enumerate(zip(rows_a, rows_b)) if x != y), min(len(rows_a), len(rows_b)))
    assert a == b, (f"{name}: trace.csv differs between {BUS} and udp_multicast from line {first + 1}: "
                    f"{rows_a[first:first + 1]} != {rows_b[first:first + 1]}")
    verdicts = {k: json.loads((v / "metrics.json").read_text())["verdict"] for k, v in runs.items()}
    assert verdicts[BUS] == verdicts["udp_multicast"] == "pass", verdicts
    # one time base for the recordings: the bus log in simulated time from the run's epoch
    epoch = json.loads((runs[BUS] / "run.json").read_text())["time_epoch"]
    stamps = [m.timestamp for m in can.LogReader(str(runs[BUS] / "bus.blf"))]
    assert all(b >= a for a, b in zip(stamps, stamps[1:])), "bus.blf time stamps go backwards"
    assert stamps[0] == pytest.approx(epoch, abs=1e-3) and stamps[-1] - stamps[0] == pytest.approx(cut, abs=0.05)


def _rpdo_payloads(blf: Path) -> list[tuple[int, bytes]]:
    """(id, payload) of every RPDO1 / RPDO2 frame of a bus log, in recorded order."""
    from governor_fw.hal import codec
    return [(m.arbitration_id, bytes(m.data)) for m in can.LogReader(str(blf))
            if m.arbitration_id in (codec.ID_RPDO1, codec.ID_RPDO2) and not m.is_error_frame]


@pytest.mark.parametrize("name", list(CUTS))
def test_c_firmware_on_vcan_matches_the_python_firmware(bench_runs, name):
    """`hil-bench run --firmware c`: the C build (governor-fw-c, the C application over the SocketCAN
    HAL) in the Python firmware's place, the same scenario on the same bus: plant_trace.csv byte for
    byte and the payload of every RPDO frame (0x202 gate / blade commands, 0x302 DO, mode, fault
    word), in order, are the Python firmware's; the verdicts agree; run.json says the C build ran."""
    scen, py = bench_runs(name, BUS)
    _, c = bench_runs(name, BUS, "c")
    a, b = ((d / "plant_trace.csv").read_bytes() for d in (py, c))
    rows_a, rows_b = a.splitlines(), b.splitlines()
    first = next((i for i, (x, y) in enumerate(zip(rows_a, rows_b)) if x != y), min(len(rows_a), len(rows_b)))
    assert a == b, (f"{name}: plant_trace.csv of the C firmware differs from line {first + 1}: "
                    f"{rows_b[first:first + 1]} != {rows_a[first:first + 1]}" + _logs(c))
    ticks = int(round(CUTS[name] / 0.02)) + 1          # the firmware runs the scenario's ticks + 1
    frames_py, frames_c = _rpdo_payloads(py / "bus.blf"), _rpdo_payloads(c / "bus.blf")
    assert len(frames_py) == 2 * ticks, len(frames_py)
    diff = next((i for i, (x, y) in enumerate(zip(frames_py, frames_c)) if x != y), None)
    assert frames_c == frames_py, (f"{name}: RPDO frame {diff} of the C firmware: "
                                   f"{frames_c[diff] if diff is not None else len(frames_c)} != "
                                   f"{frames_py[diff] if diff is not None else len(frames_py)}")
    verdicts = [json.loads((d / "metrics.json").read_text())["verdict"] for d in (py, c)]
    assert verdicts == ["pass", "pass"], verdicts
    info = json.loads((c / "run.json").read_text())
    assert info["firmware"] == "c" and info["firmware_build"]["program"] == "governor-fw-c"
    assert info["processes"][1]["argv"][0].endswith("governor-fw-c")
    assert info["timing"]["firmware"]["ticks"] == ticks and info["timing"]["firmware"]["watchdog_trips"] == 0
    assert not (c / "firmware_trace.csv").exists() and "governor-fw-c" in (c / "report.md").read_text()
    assert "own-echo dropped 0 unknown 0 rx errors 0 bus conflicts 0" in (c / "firmware.log").read_text()


def test_c_firmware_boots_a_corrupt_eeprom_on_defaults_with_params_fault(tmp_path):
    """A corrupt EEPROM image (one bit flipped): governor-fw-c says so, boots on the table's
    defaults and reports PARAMS_FAULT in every RPDO2 of the run (latched; that the C store's faults
    and values are the Python store's for the same images: tests/test_c_host.py)."""
    from governor_fw.hal import codec
    from governor_fw.hal import faults as F
    from governor_fw.params import FAULT_EEPROM_CORRUPT, ParamStore
    program = governor_fw_c()
    ee = tmp_path / "eeprom.bin"
    store = ParamStore(str(ee))
    assert store.set("GC_BT", 0.6)[0] and store.save()
    image = bytearray(ee.read_bytes())
    image[30] ^= 0x10
    ee.write_bytes(bytes(image))
    assert ParamStore.boot(str(ee)).faults & FAULT_EEPROM_CORRUPT      # the Python store's verdict on it
    scen = write_scenario(tmp_path / "s.toml", FRANCIS, 3.0, [{"t": 0.5, "action": "start"}])
    log = tmp_path / "bus.blf"
    with open(tmp_path / "node.err", "w") as node_err:
        node = subprocess.Popen([HIL_PLANT, "node", "--plant", str(FRANCIS), "--bus", BUS, "--scenario", str(scen),
                                 "--mode", "lockstep", "--log", str(log), "--boot-wait", "900"],
                                stdout=subprocess.DEVNULL, stderr=node_err)
    try:
        fw = subprocess.run([str(program), "--bus", BUS, "--eeprom", str(ee), "--ticks", "150", *BOOT],
                            capture_output=True, text=True, timeout=900)
    finally:
        time.sleep(1.0)
        node.send_signal(signal.SIGTERM)
        node.wait(60)
    assert fw.returncode == 0, fw.stderr
    assert f"EEPROM {ee} corrupt (CRC mismatch): booted on defaults" in fw.stderr
    assert fw.stderr.count("governor-fw-c: 150 ticks, faults 0x") == 1 and "params_fault" in fw.stderr
    rpdo2 = [m for m in can.LogReader(str(log)) if m.arbitration_id == codec.ID_RPDO2]
    assert len(rpdo2) == 150
    assert all(int.from_bytes(bytes(m.data)[4:8], "little") & F.PARAMS_FAULT for m in rpdo2)
    assert ee.read_bytes() == bytes(image)      # the C application never rewrites the image at boot


@pytest.mark.skipif(IN_VM, reason="realtime cannot keep a 20 ms period in a TCG VM (Python runs several times "
                                  "slower there); runs where vcan is native")
def test_realtime_default_run_on_vcan_passes(tmp_path):
    scen = cut_scenario(SCENARIOS / "default.toml", 60.0, tmp_path / "default60.toml")
    out = tmp_path / "rt"
    done = subprocess.run([HIL_BENCH, "run", str(scen), "--out", str(out), "--bus", BUS, "--mode", "realtime",
                           "--gcs", "none"], capture_output=True, text=True, timeout=400, cwd=ROOT)
    assert done.returncode == 0, done.stdout + done.stderr
    assert json.loads((out / "metrics.json").read_text())["verdict"] == "pass"


def _fw_and_node_ids() -> tuple[set[int], set[int]]:
    from governor_fw.hal import codec
    node = {DB.get_message_by_name(n).frame_id for n in ("SYNC", "FW_RPDO1_Actuators", "FW_RPDO2_DigitalOut",
                                                         "FW_Heartbeat")}
    return set(codec.FW_RX_IDS), node


def wait_running(timeout: float = 300.0, ticks: int = 25) -> set[int]:
    """Block until both processes have their sockets on the bus (their kernel receive filters
    are registered) and the loop is past its boot: SYNC(k) with k >= ``ticks`` seen on the bus;
    returns the filter ids. (A TCG VM needs ~20 s to start a Python process and the firmware
    then waits for the node: fixed sleeps do not hold there.)"""
    fw_ids, node_ids = _fw_and_node_ids()
    deadline = time.monotonic() + timeout
    while True:
        ids = _kernel_filters(IFACE)
        if fw_ids | node_ids <= ids:
            break
        if time.monotonic() > deadline:
            raise AssertionError(f"the processes did not open the bus within {timeout:g} s (filters {sorted(ids)})")
        time.sleep(0.2)
    sync_id = DB.get_message_by_name("SYNC").frame_id
    with can.Bus(interface="socketcan", channel=IFACE, can_filters=[{"can_id": sync_id, "can_mask": 0x7FF}]) as mon:
        while time.monotonic() < deadline:
            msg = mon.recv(timeout=0.5)
            if msg is not None and len(msg.data) >= 4 and int.from_bytes(msg.data[:4], "little") >= ticks:
                return ids
    raise AssertionError(f"the loop did not reach tick {ticks} within {timeout:g} s")


def _kernel_filters(iface: str) -> set[int]:
    """CAN ids with a receive filter registered on ``iface`` (/proc/net/can/rcvlist_fil)."""
    ids = set()
    with open("/proc/net/can/rcvlist_fil", encoding="ascii") as f:
        for line in f:
            parts = line.split()
            if len(parts) >= 3 and parts[0] == iface:
                try:
                    ids.add(int(parts[1], 16))
                except ValueError:
                    pass
    return ids


def test_kernel_receive_filters_and_injected_frames(tmp_path):
    """Each side's socket has kernel filters for exactly what it consumes; frames injected by
    can-utils' cansend while the loop runs: an unknown id never reaches either side (the
    acceptance filter), a consumed id with a wrong DLC and a stale tick tag are counted as the
    firmware's faults, and nothing crashes."""
    from governor_fw.hal import codec
    from governor_fw.hal import faults as F
    scen = write_scenario(tmp_path / "s.toml", FRANCIS, 16.0, [{"t": 0.5, "action": "start"}])
    seen = {}

    def during(ns, node, fw, run):
        seen["filters"] = wait_running()
        for frame in ("123#00", f"{codec.ID_TPDO1:03X}#0102", f"{codec.ID_TPDO2:03X}#F0FF0000000000E0",
                      "7FF#DEADBEEF"):
            subprocess.run(["cansend", IFACE, frame], check=True, timeout=30)
            time.sleep(0.3)
    r = run_loop(tmp_path / "inj", scen, duration=16.0, bus=BUS, during=during, timeout=900, log=False,
                 fw_args=BOOT)
    assert r.fw_rc == 0 and r.node_rc == 0, r.fw_err + r.node_err
    assert "Traceback" not in r.fw_err + r.node_err
    fw_ids, node_ids = _fw_and_node_ids()
    assert fw_ids | node_ids <= seen["filters"], seen["filters"]
    assert not ({0x123, 0x7FF} & seen["filters"])
    faults = [int(row["faults"]) for row in read_rows(r.fw_trace)]
    assert len(faults) == 800
    assert any(f & F.FRAME_LENGTH for f in faults), "the wrong-DLC TPDO1 was not counted"
    assert any(f & F.INPUT_STALE for f in faults), "the stale-tag TPDO2 was not counted"
    assert not any(f & F.FRAME_UNKNOWN_ID for f in faults), "an unknown id passed the acceptance filter"
    assert r.stats()["unknown_frames"] == 0


def test_interface_down_mid_run_is_a_fault_with_a_safe_action_then_recovers(tmp_path):
    """`ip link set vcan0 down` for 3 s mid-run: sends fail (ENETDOWN, counted), the
    firmware declares the plant lost and latches the emergency shutdown, no traceback; when
    the interface is up again the loop runs on and the plant comes back."""
    from governor_fw.supervision import EV_PLANT_BACK
    from governor_fw.hal import faults as F
    scen = write_scenario(tmp_path / "s.toml", FRANCIS, 30.0, [{"t": 0.5, "action": "start"}])

    def during(ns, node, fw, run):
        wait_running()
        ip("link", "set", IFACE, "down")
        time.sleep(3.0)
        ip("link", "set", IFACE, "up")
    r = run_loop(tmp_path / "down", scen, duration=30.0, bus=BUS, during=during, timeout=900, log=False,
                 fw_args=("--plant-timeout", "1.0", *BOOT))
    assert "Traceback" not in r.fw_err + r.node_err, r.fw_err + r.node_err
    assert r.fw_rc == 0, r.fw_err
    rows = read_rows(r.fw_trace)
    assert len(rows) == 1500
    faults = [int(row["faults"]) for row in rows]
    lost = [i for i, f in enumerate(faults) if f & F.PLANT_LOST]
    assert lost and all(faults[i] & F.ESD_LATCHED for i in lost), "plant lost without the safe action"
    assert any(f & F.CAN_TX_ERROR for f in faults), "failed sends on the downed interface were not counted"
    # a frame still queued when the interface went down may take the plant up once more before the
    # outage is over: the recovery is the last time the plant came back
    back = [i for i, row in enumerate(rows) if int(row["fw_events"]) & EV_PLANT_BACK]
    assert back and back[-1] > lost[0], "the plant did not come back after the interface came up"
    assert all(int(row["rx_present"]) == 0xF for row in rows[back[-1] + 5:]), "inputs incomplete after recovery"


def _shape(*tbf: str) -> None:
    """A token-bucket queue on the interface (vcan has none of its own: it transmits at once,
    so its txqueuelen never fills); frames beyond its limit are refused with ENOBUFS, as on
    a real adapter whose transmit queue is full."""
    subprocess.run(["tc", "qdisc", "replace", "dev", IFACE, "root", "tbf", *tbf], check=True, capture_output=True)


@pytest.fixture
def shaped_interface():
    yield _shape
    subprocess.run(["tc", "qdisc", "del", "dev", IFACE, "root"], capture_output=True)


def test_full_transmit_queue_is_counted_not_a_crash(tmp_path, shaped_interface):
    """A full transmit queue (a 1 kbit/s token bucket of 1 frame): a burst gets ENOBUFS, which
    the firmware's controller counts as transmit errors (the frame stays queued, retried) -- no
    crash; a loop on a queue that refuses bursts beyond 8 frames still completes every tick."""
    from governor_fw.hal.busspec import open_bus
    from governor_fw.hal.can_controller import CanController, TxMailbox
    from governor_fw.kernel import Clock, InterruptController
    shaped_interface("rate", "1kbit", "burst", "16", "limit", "16")
    bus = open_bus(BUS, [])
    ctrl = CanController(bus, InterruptController(), Clock(0.02), (0x080,), tx_depth=4)
    boxes = [TxMailbox(0x080 + i, 8) for i in range(4)]
    try:
        for _ in range(2000):
            for mb in boxes:
                ctrl.transmit(mb)
    finally:
        ctrl.shutdown()
    assert ctrl.tx_frames > 0 and ctrl.tx_errors > 0, "no ENOBUFS from a full transmit queue"
    shaped_interface("rate", "10mbit", "burst", "128", "limit", "128")
    scen = write_scenario(tmp_path / "s.toml", FRANCIS, 10.0, [{"t": 0.5, "action": "start"}])
    r = run_loop(tmp_path / "q1", scen, duration=10.0, bus=BUS, timeout=900, log=False, fw_args=BOOT)
    assert r.fw_rc == 0 and r.node_rc == 0, r.fw_err + r.node_err
    assert "Traceback" not in r.fw_err + r.node_err
    assert len(read_rows(r.fw_trace)) == 500
    # what the kernel refused was counted: every tick either complete or flagged
    from governor_fw.hal import faults as F
    for row in read_rows(r.fw_trace):
        assert int(row["rx_present"]) == 0xF or int(row["faults"]) & (F.INPUT_MISSING | F.CAN_TX_ERROR) \
            or int(row["fw_events"]) & 1


def test_candump_log_of_a_run_decodes_with_cantools(tmp_path):
    """can-utils' `candump -L` records a run; `cantools decode` reads the log with the DBC."""
    scen = write_scenario(tmp_path / "s.toml", FRANCIS, 6.0, [{"t": 0.5, "action": "start"}])
    dump = tmp_path / "candump.log"
    with open(dump, "w") as fh:
        rec = subprocess.Popen(["candump", "-L", IFACE], stdout=fh, stderr=subprocess.DEVNULL)
        try:
            r = run_loop(tmp_path / "cd", scen, duration=6.0, bus=BUS, timeout=900, log=False, fw_args=BOOT)
        finally:
            rec.send_signal(signal.SIGINT)
            rec.wait(10)
    assert r.fw_rc == 0 and r.node_rc == 0, r.fw_err + r.node_err
    frames = list(can.LogReader(str(dump)))
    syncs = [f for f in frames if f.arbitration_id == 0x080]
    assert len(syncs) == 300
    done = subprocess.run([sys.executable, "-m", "cantools", "decode", str(ROOT / "configs" / "governor.dbc")],
                          stdin=open(dump), capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    assert done.stdout.count("SYNC(") == 300 and "IO_TPDO1_Analog(" in done.stdout and "GateCmd" in done.stdout


def test_bench_against_a_governor_it_did_not_start(tmp_path, bench_runs):
    """`hil-bench run --firmware external`: a `governor-fw run` started by this test plays
    the external controller on vcan; the bench starts only the plant node, waits for the
    controller's heartbeat, plays the plant-side events, records, judges and reports; the
    plant trace equals the one of an ordinary bench run with the bench's own firmware."""
    from hil.bench.inputs import write_firmware_params
    from hil.scenario import load_scenario
    scen, ref = bench_runs("sensor_fault_gate", BUS)
    params = write_firmware_params(load_scenario(scen), tmp_path)
    ticks = int(round(CUTS["sensor_fault_gate"] / 0.02)) + 1
    fw = subprocess.Popen([GOVERNOR_FW, "run", "--bus", BUS, "--mode", "lockstep", "--params", str(params),
                           "--ticks", str(ticks + 200), "--mavlink", "none", "--boot-wait", "900"],
                          stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True, cwd=tmp_path)
    try:
        out = tmp_path / "ext"
        done = bench(scen, out, "--bus", BUS, "--firmware", "external")
    finally:
        fw.send_signal(signal.SIGTERM)
        err = fw.communicate(timeout=60)[1]
    logs = "".join(f"\n--- {p.name}:\n{p.read_text(errors='replace')[-3000:]}" for p in sorted(out.glob("*.log")))
    assert done.returncode == 0, done.stdout + done.stderr + "\n--- governor-fw:\n" + err[-3000:] + logs
    assert "Traceback" not in err
    info = json.loads((out / "run.json").read_text())
    assert info["firmware"] == "external" and info["controller_ready"]["nmt_state"] in ("pre-operational",
                                                                                        "operational")
    assert [p["name"] for p in info["processes"]] == ["plant", "firmware"] and info["processes"][1]["external"]
    assert (out / "report.md").is_file() and (out / "bus.blf").is_file()
    assert json.loads((out / "metrics.json").read_text())["verdict"] == "pass"
    # the scenario's rows (k < ticks): the external controller runs on past the end
    n = ticks
    assert csv_rows(out / "plant_trace.csv")[:n] == csv_rows(ref / "plant_trace.csv")[:n]
