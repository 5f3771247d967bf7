"""`hil-bench run|suite --firmware c` (the C build, governor-fw-c) without a bus: what the bench
refuses before anything starts or is written, since the C build cannot take it (firmware-side
MAVLink events, a live ground station, a bus other than SocketCAN, a criterion on a column of the
firmware's own trace, a missing or stale program), the command lines of the run, the EEPROM image
the scenario's parameters become and where the timing line is read from. The runs themselves need
a kernel CAN bus: tests/test_loop_socketcan.py (make test-vcan)."""
from __future__ import annotations

import os
import time
from pathlib import Path

import pytest

from hil.bench import c_firmware, commands
from hil.bench.inputs import write_firmware_params
from hil.bench.timing import read_timing
from hil.scenario import load_scenario
from tests.support.bench_cli import bench_cli

ROOT = Path(__file__).resolve().parent.parent
SCENARIOS = ROOT / "configs" / "scenarios"


def _refused(tmp_path, *argv, env=None):
    out = tmp_path / "out"
    old = {k: os.environ.get(k) for k in (env or {})}
    os.environ.update(env or {})
    try:
        done = bench_cli("run", *argv, "--out", out, "--firmware", "c")
    finally:
        for k, v in old.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v
    assert done.returncode == 2, done.stdout + done.stderr
    assert not out.exists(), "a refused run wrote its directory"
    return done.stderr


def test_scenario_with_mavlink_events_is_refused_not_skipped(tmp_path):
    """algorithm_comparison switches the algorithm over MAVLink mid-run: the C build has no MAVLink, so the run is
    refused naming the first event's line, never played without them."""
    scen = SCENARIOS / "algorithm_comparison.toml"
    first = load_scenario(scen).firmware_events()[0]
    said = _refused(tmp_path, scen, "--bus", "socketcan:vcan0")
    assert f"{scen}:{first.line}: --firmware c:" in said and "no MAVLink" in said and "--firmware python" in said


def test_bus_other_than_socketcan_and_a_ground_station_are_refused(tmp_path):
    scen = SCENARIOS / "sensor_fault_gate.toml"
    assert "runs on SocketCAN only" in _refused(tmp_path, scen, "--bus", "udp_multicast")
    said = _refused(tmp_path, scen, "--bus", "socketcan:vcan0", "--gcs", "udpout:127.0.0.1:14550")
    assert "--gcs" in said and "no MAVLink" in said


def test_criteria_on_firmware_trace_columns_are_named_before_the_run():
    """sensor_fault_freq judges `law_faults` and load_rejection_25 reads the steady-state speed from
    fw_freq_setpoint: columns only the Python firmware's trace has. With the C build the bench says
    so before the run (and the judge gives those criteria an error: never a silent pass)."""
    from hil.bench import report as R
    from hil.bench.trace_columns import firmware_trace_reads
    said = {}
    for name in ("sensor_fault_freq", "load_rejection_25", "sensor_fault_gate"):
        scenario, criteria = R.load_checked(SCENARIOS / f"{name}.toml")
        said[name] = firmware_trace_reads(scenario, criteria, R.param_values(scenario))
    assert any("criterion 'speed_source_switched_within': signal = 'law_faults'" in s for s in said["sensor_fault_freq"])
    assert any("'peaks_over_3pc': final_signal = 'fw_freq_setpoint'" in s for s in said["load_rejection_25"])
    assert all("firmware_trace.csv" in s and s.startswith(str(SCENARIOS)) for v in said.values() for s in v)
    assert said["sensor_fault_gate"] == []


def test_settling_ratio_without_final_reads_the_firmware_set_point(tmp_path):
    """A settling_ratio with neither `final` nor `final_signal` reads fw_freq_setpoint (criteria.py)."""
    from hil.bench import report as R
    from hil.bench.trace_columns import firmware_trace_reads
    base = (SCENARIOS / "sensor_fault_gate.toml").read_text(encoding="utf-8")
    crit = ('\n[[criterion]]\nname = "ratio"\nmetric = "settling_ratio"\nsignal = "speed"\nfrom = 30.0\n'
            'band = 0.01\nmax = 8.0\nsource = "design value: test"\n')
    scen = tmp_path / "ratio.toml"
    scen.write_text(base.replace('"../', f'"{SCENARIOS.parent}/') + crit, encoding="utf-8")
    scenario, criteria = R.load_checked(scen)
    said = firmware_trace_reads(scenario, criteria, R.param_values(scenario))
    assert len(said) == 1 and "criterion 'ratio': metric = 'fw_freq_setpoint'" in said[0]


def test_missing_program_is_refused(tmp_path):
    said = _refused(tmp_path, SCENARIOS / "sensor_fault_gate.toml", "--bus", "socketcan:vcan0",
                    env={c_firmware.ENV: str(tmp_path / "nothing-here")})
    assert c_firmware.ENV in said and "not an executable file" in said


def test_a_build_older_than_its_sources_is_refused(tmp_path, monkeypatch):
    src = tmp_path / "governor_fw" / "c"
    (src / "host").mkdir(parents=True)
    (src / "gfw_law.c").write_text("/* */\n")
    built = tmp_path / "build" / "c-host" / "governor-fw-c"
    built.parent.mkdir(parents=True)
    built.write_text("#!/bin/sh\n")
    built.chmod(0o755)
    monkeypatch.delenv(c_firmware.ENV, raising=False)
    monkeypatch.setattr(c_firmware, "ROOT", tmp_path)
    monkeypatch.setattr(c_firmware, "BUILT", built)
    monkeypatch.setattr(c_firmware, "SOURCES", src)
    now = time.time()
    os.utime(src / "gfw_law.c", (now - 100, now - 100))
    os.utime(built, (now - 50, now - 50))
    assert c_firmware.program() == built
    (src / "mcu").mkdir()
    (src / "mcu" / "golden_runner.c").write_text("/* not part of this build */\n")
    os.utime(src / "mcu" / "golden_runner.c", (now, now))
    assert c_firmware.program() == built
    (src / "host" / "main.c").write_text("/* edited after the build */\n")
    os.utime(src / "host" / "main.c", (now, now))
    with pytest.raises(c_firmware.CFirmwareError, match=r"older than governor_fw/c/host/main.c: run `make governor-fw-c`"):
        c_firmware.program()


def test_suite_refuses_a_bus_other_than_socketcan(tmp_path):
    done = bench_cli("suite", SCENARIOS / "default.toml", "--out", tmp_path / "s", "--firmware", "c",
                     "--bus", "udp_multicast", "--jobs", "1")
    assert done.returncode == 2 and "runs on SocketCAN only" in done.stderr


def test_command_lines_and_eeprom_image(tmp_path):
    """The C build's argv (what the Python firmware's gets that the C build has), the plant node
    recording the bus, and DIR/eeprom.bin holding exactly the values of DIR/params.parm."""
    from governor_fw.params import ParamStore
    from governor_fw.params.parmfile import load_parm
    scenario = load_scenario(SCENARIOS / "default.toml")
    params = write_firmware_params(scenario, tmp_path)
    eeprom = c_firmware.write_eeprom(scenario, params, tmp_path)
    store = ParamStore.boot(str(eeprom))
    wanted = load_parm(str(params))
    assert store.faults == 0 and {n for n in wanted} == {d for d, s in zip(_names(), store.saved) if s}
    assert all(store.get(n) == v for n, v in wanted.items())
    argv = c_firmware.command(Path("/x/governor-fw-c"), scenario, "socketcan:vcan0", "lockstep", 0.0, eeprom)
    assert argv == ["/x/governor-fw-c", "--bus", "socketcan:vcan0", "--mode", "lockstep", "--speedup", "0",
                    "--period", "0.02", "--ticks", str(scenario.ticks + 1), "--eeprom", str(eeprom)]
    rt = c_firmware.command(Path("/x/governor-fw-c"), scenario, "socketcan:vcan0", "realtime", 1.0, eeprom)
    assert rt[:len(argv)] == [*argv[:4], "realtime", "--speedup", "1", *argv[7:]]
    assert rt[len(argv):] == commands.realtime_options(scenario, commands.FIRMWARE_CPU)
    plant = commands.plant_command(scenario, "socketcan:vcan0", tmp_path, "lockstep", 0.0, log_bus=True)
    assert plant[plant.index("--log") + 1] == str(tmp_path / "bus.blf") and "--exit-at-end" not in plant
    assert "--log" not in commands.plant_command(scenario, "socketcan:vcan0", tmp_path, "lockstep", 0.0)


def _names():
    from governor_fw.params.table import PARAMS
    return [d.name for d in PARAMS]


def test_timing_line_of_the_c_build_is_read(tmp_path):
    (tmp_path / "firmware.log").write_text('governor-fw-c: 3 ticks, faults 0x00000000 ()\n'
                                           'governor-fw-c: timing {"mode": "lockstep", "ticks": 3, '
                                           '"watchdog_trips": 0, "alarms": []}\n', encoding="utf-8")
    assert read_timing(tmp_path) == {"firmware": {"mode": "lockstep", "ticks": 3, "watchdog_trips": 0, "alarms": []}}
