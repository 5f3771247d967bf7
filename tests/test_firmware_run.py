"""``governor-fw run`` through its CLI entry (governor_fw.cli.main), on the
virtual bus against the in-process fake I/O node (threaded, like a peer
process): trace, BLF log readable by python-can and cantools, lockstep
repeatability independent of --speedup, SIGTERM, configuration errors."""
from __future__ import annotations

import csv
import os
import signal
import threading
from pathlib import Path

import can
import cantools
import pytest

from governor_fw import app, run_cli, supervision
from governor_fw import trace as trace_columns
from governor_fw.cli import main as cli_main
from governor_fw.hal import codec
from governor_fw.hal.analog import ma_to_count
from tests.support.fake_io_node import DBC, FakeIoNode, pu_to_ma

PARM = Path(__file__).resolve().parents[1] / "configs" / "params" / "default.parm"


def _node(channel):
    node = FakeIoNode(channel, threaded=True, heartbeat_every=5)
    node.gate = ma_to_count(pu_to_ma(0.0))
    node.follow_gate = True
    return node


def _run(channel, tmp_path, *extra, name="fw", core="python"):
    node = _node(channel)
    trace = tmp_path / f"{name}_trace.csv"
    log = tmp_path / f"{name}.blf"
    try:
        rc = cli_main(["run", "--core", core, "--bus", f"virtual:{channel}", "--mavlink", "none", "--params", str(PARM),
                       "--trace", str(trace), "--log", str(log), *extra])
    finally:
        node.close()
    return rc, node, trace, log


def _rows(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def _start_script(node):
    """A start request at tick 3 (pulse), then the breaker closes at tick 40."""
    def hook(n, k):
        n.di = codec.DI_START if 3 <= k < 6 else (codec.DI_BREAKER_CLOSED if k >= 40 else 0)
        n.unit_count = 200_000 if k >= 2 else 0
    node.hook = hook


@pytest.mark.parametrize("core", ("python", "c"))
def test_cli_run_writes_trace_and_a_bus_log_tools_can_read(tmp_path, core):
    rc, node, trace, log = _run("cli-basic", tmp_path, "--ticks", "60", core=core)
    assert rc == 0
    rows = _rows(trace)
    assert [r["k"] for r in rows] == [str(k) for k in range(60)]
    assert list(rows[0]) == list(trace_columns.TRACE_COLUMNS)
    assert float(rows[59]["t"]) == pytest.approx(59 * 0.02)
    assert all(r["faults"] == "0" for r in rows)
    assert node.syncs == list(range(60))
    assert node.heartbeats[0] == codec.NMT_BOOT_UP and node.heartbeats[-1] == codec.NMT_STOPPED
    # the BLF log: python-can reads it, cantools decodes every frame from the DBC
    db = cantools.database.load_file(str(DBC))
    msgs = list(can.LogReader(str(log)))
    ids = {m.arbitration_id for m in msgs}
    assert ids == {codec.ID_SYNC, codec.ID_TPDO1, codec.ID_TPDO2, codec.ID_TPDO3, codec.ID_TPDO4,
                   codec.ID_RPDO1, codec.ID_RPDO2, codec.ID_HB_FW, codec.ID_HB_IO}
    syncs = [db.decode_message(m.arbitration_id, m.data)["SyncTick"] for m in msgs if m.arbitration_id == codec.ID_SYNC]
    assert syncs == list(range(60))
    for m in msgs:
        db.decode_message(m.arbitration_id, m.data)     # raises on any disagreement
    rp1 = [db.decode_message(m.arbitration_id, m.data) for m in msgs if m.arbitration_id == codec.ID_RPDO1]
    assert [d["Tick"] for d in rp1] == list(range(60))
    assert all(3.9 <= d["GateCmd"] <= 20.1 for d in rp1)


def test_lockstep_is_repeatable_and_independent_of_speedup(tmp_path):
    """Also independent of the receive path: the super-loop polling the controller
    (lockstep default, blocking), the same spinning before it blocks (--rx-spin 50) and
    the Notifier receive thread (--rx-thread) give the same trace."""
    traces = []
    for i, extra in enumerate((["--ticks", "80"], ["--ticks", "80", "--speedup", "40"],
                               ["--ticks", "80", "--rx-thread"], ["--ticks", "80", "--rx-spin", "50"])):
        node = _node(f"cli-repeat{i}")
        _start_script(node)
        trace = tmp_path / f"t{i}.csv"
        try:
            rc = cli_main(["run", "--bus", f"virtual:cli-repeat{i}", "--mavlink", "none", "--params", str(PARM), "--trace", str(trace),
                           *extra])
        finally:
            node.close()
        assert rc == 0
        traces.append(trace.read_text())
    assert traces[0] == traces[1] == traces[2] == traces[3]
    rows = list(csv.DictReader(traces[0].splitlines()))
    assert [int(r["k"]) for r in rows] == list(range(80))   # every row, the last (written at close) too
    assert len({r["mode"] for r in rows}) > 1          # the start script really moved the law
    assert any(float(r["gate_cmd"]) > 0.0 for r in rows)


@pytest.mark.parametrize("core", ("python", "c"))
def test_sigterm_ends_the_run_cleanly(tmp_path, core):
    channel = "cli-sigterm"
    node = _node(channel)
    trace = tmp_path / "sig.csv"
    log = tmp_path / "sig.blf"

    def killer():
        for _ in range(3000):
            if len(node.syncs) >= 25:
                break
            threading.Event().wait(0.005)
        os.kill(os.getpid(), signal.SIGTERM)    # in any case: the run has no tick limit

    t = threading.Thread(target=killer)
    t.start()
    try:
        rc = cli_main(["run", "--core", core, "--bus", f"virtual:{channel}", "--mavlink", "none", "--trace", str(trace), "--log", str(log),
                       "--speedup", "5"])
    finally:
        t.join()
        node.close()
    assert rc == 0
    rows = _rows(trace)
    assert len(rows) >= 25 and rows[-1]["k"] == str(len(rows) - 1)
    assert list(can.LogReader(str(log)))               # the log was closed properly
    assert node.heartbeats[-1] == codec.NMT_STOPPED
    assert signal.getsignal(signal.SIGTERM) is signal.SIG_DFL   # handlers restored


@pytest.mark.parametrize("core", ("python", "c"))
def test_realtime_mode_runs_and_reports_timing(tmp_path, capsys, core):
    rc, node, trace, _ = _run("cli-realtime", tmp_path, "--mode", "realtime", "--duration", "0.4",
                              "--period", "0.01", name="rt", core=core)
    assert rc == 0
    rows = _rows(trace)
    assert 1 <= len(rows) <= 40 and int(rows[-1]["k"]) < 40
    err = capsys.readouterr().err
    assert "jitter p50" in err and "missed" in err


def test_bad_bus_spec_and_unavailable_socketcan(capsys):
    assert cli_main(["run", "--bus", "nosuchcan:0", "--ticks", "1"]) == 2
    assert "python-can has no interface 'nosuchcan'" in capsys.readouterr().err
    # a missing channel (here: no AF_CAN at all, or no such interface in a VM): one line, exit 2
    assert cli_main(["run", "--bus", "socketcan:vcan_absent7", "--ticks", "1"]) == 2
    err = capsys.readouterr().err
    assert "cannot open the socketcan bus" in err and ("no SocketCAN" in err or "no interface vcan_absent7" in err)


def test_bad_parameter_file_is_a_clear_error(tmp_path, capsys):
    bad = tmp_path / "bad.parm"
    bad.write_text("GOV_BP not_a_number\n")
    assert cli_main(["run", "--bus", "virtual:cli-badparm", "--params", str(bad), "--ticks", "1"]) == 2
    assert "bad.parm" in capsys.readouterr().err


def test_bad_rx_spin_is_a_clear_error(capsys):
    assert cli_main(["run", "--bus", "virtual:cli-badspin", "--mavlink", "none", "--rx-spin", "-1",
                     "--ticks", "1"]) == 2
    assert "--rx-spin" in capsys.readouterr().err


def test_mailbox_codes_match_the_telemetry_link():
    link = pytest.importorskip("governor_fw.telemetry.link")
    assert (link.CMD_POWER_SETPOINT, link.CMD_FREQ_SETPOINT) == (app.CMD_POWER_SETPOINT, app.CMD_FREQ_SETPOINT)


@pytest.mark.parametrize("bus_args", [["--bus", "udp_multicast"], []], ids=["explicit", "default-bus"])
def test_udp_multicast_in_a_private_namespace(tmp_path, bus_args):
    """The deployment path without SocketCAN: firmware process and I/O node on
    udp_multicast inside a loopback-only namespace; own frames come back and
    are dropped by identifier. Without --bus the firmware picks udp_multicast
    here (no vcan on this machine)."""
    import subprocess
    import sys

    netns = pytest.importorskip("hil.netns")
    try:
        ns = netns.Namespace().open()
    except OSError as exc:
        pytest.skip(f"no private network namespace here: {exc}")
    node = None
    try:
        box = {}

        def make_bus():
            with ns.inside():
                box["bus"] = can.Bus(interface="udp_multicast", channel="239.74.163.2", port=43113, fd=False,
                                     hop_limit=0, ignore_config=True)

        t = threading.Thread(target=make_bus)
        t.start()
        t.join()
        node = FakeIoNode("udp", threaded=True, heartbeat_every=5, bus=box["bus"])
        trace = tmp_path / "udp.csv"
        log = tmp_path / "udp.blf"
        proc = ns.run([sys.executable, "-m", "governor_fw.cli", "run", *bus_args, "--ticks", "50", "--mavlink", "none",
                       "--params", str(PARM), "--trace", str(trace), "--log", str(log)],
                      capture_output=True, text=True, timeout=120, cwd=str(Path(__file__).resolve().parents[1]))
        assert proc.returncode == 0, proc.stderr
        rows = _rows(trace)
        assert [r["k"] for r in rows] == [str(k) for k in range(50)]
        assert all(r["faults"] == "0" for r in rows), proc.stderr
        own = int(proc.stderr.split("own-echo dropped ")[1].split()[0])
        assert own >= 50 * 3            # SYNC, RPDO1, RPDO2 of every tick came back and were dropped
        assert sorted(node.outputs) == list(range(50))
    finally:
        if node is not None:
            node.close()
        ns.close()


def test_params_fault_bits_match_the_parameter_store():
    from governor_fw.params import store
    assert supervision.PARAMS_FAULT_BITS == (store.FAULT_EEPROM_CORRUPT | store.FAULT_EEPROM_INVALID
                                     | store.FAULT_EEPROM_WRITE)
    assert not supervision.PARAMS_FAULT_BITS & store.FAULT_EEPROM_MISSING


@pytest.mark.parametrize("core", ("python", "c"))
def test_corrupted_eeprom_boots_on_defaults_with_params_fault(tmp_path, core):
    from governor_fw.hal import faults as F
    ee = tmp_path / "eeprom.bin"
    ee.write_bytes(b"\x00garbage" * 10)
    rc, node, trace, _ = _run("cli-eeprom", tmp_path, "--ticks", "5", "--eeprom", str(ee), name="ee", core=core)
    assert rc == 0
    rows = _rows(trace)
    assert len(rows) == 5 and all(int(r["faults"]) == F.PARAMS_FAULT for r in rows)
    assert all(st[2] == F.PARAMS_FAULT for st in node.status.values())     # on the bus too (RPDO2 FaultMask)


@pytest.mark.parametrize("core", ("python", "c"))
def test_fresh_eeprom_file_is_a_first_boot_not_a_params_fault(tmp_path, core):
    """A missing EEPROM image (first boot) boots on defaults without PARAMS_FAULT; the image
    is formatted by the background save."""
    ee = tmp_path / "fresh.bin"
    rc, node, trace, _ = _run("cli-eeprom-fresh", tmp_path, "--ticks", "80", "--eeprom", str(ee), name="fresh", core=core)
    assert rc == 0
    rows = _rows(trace)
    assert len(rows) == 80 and all(int(r["faults"]) == 0 for r in rows)
    assert all(st[2] == 0 for st in node.status.values())
    assert ee.exists()


@pytest.mark.parametrize("core", ("python", "c"))
def test_eeprom_value_refused_at_this_period_boots_on_its_default_with_params_fault(tmp_path, capsys, core):
    """The parameter store's boot rule through the CLI: a saved GC_TN the law refuses at
    T = 10 ms boots on its default, PARAMS_FAULT on every tick, the message on stderr."""
    from governor_fw.hal import faults as F
    from governor_fw.params import ParamStore
    ee = tmp_path / "eeprom.bin"
    s = ParamStore.boot(str(ee))
    for name, v in (("GC_TN", 0.1), ("GC_BT", 0.6)):
        assert s.set(name, v)[0], name
    assert s.flush()
    rc, node, trace, _ = _run("cli-eeprom-refused", tmp_path, "--ticks", "5", "--period", "0.01", "--eeprom", str(ee),
                              name="refused", core=core)
    assert rc == 0
    assert all(int(r["faults"]) == F.PARAMS_FAULT for r in _rows(trace))
    assert "GC_TN" in capsys.readouterr().err


def test_degenerate_converter_span_names_the_parameters(tmp_path, capsys):
    bad = tmp_path / "span.parm"
    bad.write_text("AI_HEAD_4MA 1.0\nAI_HEAD_20MA 1.0\n")
    assert cli_main(["run", "--bus", "virtual:cli-span", "--params", str(bad), "--ticks", "1"]) == 2
    err = capsys.readouterr().err
    assert "AI_HEAD" in err and "span.parm" in err      # refused by the parameter store or by the firmware


def test_mavlink_endpoint_defaults_to_the_ground_station_port():
    """Issue contract: without --mavlink the firmware talks udpout:127.0.0.1:14550."""
    args = run_cli.build_parser().parse_args(["--bus", "virtual:x"])
    assert args.mavlink == "udpout:127.0.0.1:14550"


def test_run_help_is_a_short_usage_that_points_to_the_design(capsys):
    """`governor-fw run --help`: the synopsis and every option; the long explanation of the loop
    is in docs/DESIGN.md, which it names (and which has it)."""
    with pytest.raises(SystemExit) as done:
        cli_main(["run", "--help"])
    assert done.value.code == 0
    out = capsys.readouterr().out
    assert out.startswith("usage: governor-fw run") and "--plant-timeout" in out and "--rx-spin" in out
    assert 'docs/DESIGN.md, "Firmware application"' in out
    head = out.split("options:")[0]
    assert len(head.splitlines()) < 25, head
    design = (Path(__file__).resolve().parent.parent / "docs" / "DESIGN.md").read_text(encoding="utf-8")
    section = design.split("## Firmware application")[1].split("\n## ")[0]
    for topic in ("PLANT_LOST", "BUS_CONFLICT", "WATCHDOG", "--rx-spin", "IN_MISS_S", "link.service"):
        assert topic in section, topic


@pytest.mark.parametrize("core", ("python", "c"))
def test_lcu_estop_reset_acknowledges_a_corrupt_eeprom_without_a_ground_link(tmp_path, core):
    """A latched EEPROM fault is cleared by a fault reset that reaches the control task
    even with --mavlink none: here the LCU's EstopReset DI edge at tick 10."""
    from governor_fw.hal import faults as F
    ee = tmp_path / "eeprom.bin"
    ee.write_bytes(b"\x00garbage" * 10)
    node = _node("cli-eeprom-reset")

    def hook(n, k):
        n.di2 = codec.DI2_ESTOP_RESET if 10 <= k < 13 else 0
    node.hook = hook
    trace = tmp_path / "reset_trace.csv"
    try:
        rc = cli_main(["run", "--core", core, "--bus", "virtual:cli-eeprom-reset", "--mavlink", "none", "--params", str(PARM),
                       "--trace", str(trace), "--ticks", "30", "--eeprom", str(ee)])
    finally:
        node.close()
    assert rc == 0
    faults = [int(r["faults"]) for r in _rows(trace)]
    assert all(f & F.PARAMS_FAULT for f in faults[:10])       # latched from boot until the reset
    assert not any(f & F.PARAMS_FAULT for f in faults[15:])   # acknowledged by the reset


@pytest.mark.wallclock
@pytest.mark.parametrize("core", ("python", "c"))
def test_sync_waits_for_a_node_that_starts_later(tmp_path, core):
    """The start-up race of a kernel CAN bus (frames sent before a socket is bound are lost;
    the virtual bus behaves the same: a bus opened later never sees earlier frames): the
    firmware sends pre-operational heartbeats and no SYNC until the I/O node's heartbeat is
    heard, so the node that comes up 0.6 s later still gets SYNC(0) first."""
    trace = tmp_path / "late.csv"
    box = {}

    def late_node():
        threading.Event().wait(0.6)
        box["node"] = node = _node("cli-late")
        node.start_heartbeat(0.05)    # a node started after the firmware's boot-up heartbeat
    t = threading.Thread(target=late_node)
    t.start()
    try:
        box["rc"] = cli_main(["run", "--core", core, "--bus", "virtual:cli-late", "--mavlink", "none", "--params", str(PARM),
                              "--trace", str(trace), "--ticks", "20", "--boot-wait", "10"])
    finally:
        t.join(10)
        box["node"].close()
    node = box["node"]
    assert box["rc"] == 0
    assert node.syncs == list(range(20))
    assert codec.NMT_PRE_OPERATIONAL in node.heartbeats[:node.heartbeats.index(codec.NMT_OPERATIONAL)]
    assert [r["k"] for r in _rows(trace)] == [str(k) for k in range(20)]


@pytest.mark.parametrize("core", ("python", "c"))
def test_no_node_at_boot_starts_after_the_boot_wait(tmp_path, capsys, core):
    assert cli_main(["run", "--core", core, "--bus", "virtual:cli-nonode", "--mavlink", "none", "--params", str(PARM),
                     "--ticks", "3", "--boot-wait", "0.3", "--plant-timeout", "0.2"]) == 0
    assert "no I/O node heartbeat within --boot-wait 0.3 s; starting anyway" in capsys.readouterr().err


def _settings_read(s):
    return (s.input_window, s.input_miss_time, s.plant_timeout, s.heartbeat_timeout, dict(s.ai_spans),
            dict(s.ao_spans), s.fcap_clock_hz, s.rated_hz)


def test_firmware_settings_default_to_the_table_and_read_every_hal_and_kernel_parameter():
    """The settings come from the parameter table through params/mapping.py settings(): the defaults
    are the table's, and each hal / kernel parameter changed in the store moves what it feeds."""
    from governor_fw.kernel import REALTIME
    from governor_fw.params import PARAMS, ParamStore
    from governor_fw.settings import FirmwareSettings
    lockstep = FirmwareSettings()
    assert _settings_read(lockstep) == (0.01, 0.06, 5.0, 5.0, {"gate": (0.0, 1.0), "blade": (0.0, 1.0), "power": (0.0, 1.25),
                                                            "head": (0.0, 1.5)},
                                        {"gate": (0.0, 1.0), "blade": (0.0, 1.0)}, 10e6, 50.0)
    base = _settings_read(FirmwareSettings(mode=REALTIME))
    assert base[2:4] == (1.5, 1.5)          # realtime: PEER_HB_MS
    names = [d for d in PARAMS if d.target in ("hal", "kernel")]
    for d in names:
        store = ParamStore.boot(None, None)
        v = d.default + 1 if d.ptype != "float32" else d.default + 0.1 * (d.max - d.default)
        assert store.set(d.name, v)[0], d.name
        assert _settings_read(FirmwareSettings(mode=REALTIME).apply_params(store)) != base, d.name
