"""`hil-bench run --mode realtime` through the command a user types: a short scenario that passes
shows each process's timing figures (wake-up lateness, missed and late cycles, the realtime
hardening, the alarms) in run.json and report.md; the same run with the firmware process
stopped for 100 ms (SIGSTOP / SIGCONT, as a stalled machine would) is judged "invalid", exit 2,
the bench and not the governor named in report.md. No wall-clock figure is asserted."""
import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from tests.support.bench_cli import bench_cli

REPO = Path(__file__).resolve().parent.parent
PLANT = REPO / "configs/plants/francis_medium_head.toml"
PARAMS = REPO / "configs/params/default.parm"

pytestmark = [pytest.mark.wallclock,
              pytest.mark.skipif(os.geteuid() != 0 or shutil.which("ip") is None,
                                 reason="needs root and iproute2 for the private network namespace")]

SCENARIO = f'''[scenario]
name = "short_realtime"
description = "realtime: the unit at no load for 2.5 s"
plant = "{PLANT}"
params = "{PARAMS}"
duration = 2.5
period = 0.02
initial = "no_load"
realtime_late_limit = 0.005

[[event]]
t = 0.0
action = "start"

[[criterion]]
name = "speed_held"
metric = "max_deviation"
signal = "speed"
from = 0.5
reference = 1.0
unit = "%"
max = 1.0
source = "test"
'''


def _argv(path: Path, out: Path) -> list[str]:
    return [sys.executable, "-m", "hil.bench.cli", "run", str(path), "--out", str(out), "--mode", "realtime",
            "--gcs", "none"]


def _firmware_pid(trace: Path, bench: subprocess.Popen) -> int:
    """The pid of the `governor-fw run` the bench started for this run (its --trace names it)."""
    needle = str(trace).encode()
    while bench.poll() is None:
        for d in os.listdir("/proc"):
            if d.isdigit():
                try:
                    cmd = Path(f"/proc/{d}/cmdline").read_bytes().split(b"\0")
                except OSError:
                    continue
                if b"governor_fw.cli" in cmd and needle in cmd:
                    return int(d)
        time.sleep(0.02)
    raise AssertionError("the bench ended before its firmware was seen")


@pytest.fixture(scope="module")
def scenario(tmp_path_factory):
    path = tmp_path_factory.mktemp("rt") / "short_realtime.toml"
    path.write_text(SCENARIO, encoding="utf-8")
    return path


@pytest.fixture(scope="module")
def passed_run(scenario, tmp_path_factory):
    out = tmp_path_factory.mktemp("rt_pass") / "run"
    done = subprocess.run(_argv(scenario, out), capture_output=True, text=True, cwd=REPO, timeout=180)
    return done, out


def test_realtime_run_passes_and_reports_each_process_timing(passed_run):
    done, out = passed_run
    assert done.returncode == 0, done.stdout + done.stderr
    info = json.loads((out / "run.json").read_text())
    for name in ("firmware", "plant"):
        t = info["timing"][name]
        assert t["missed_cycles"] == 0 and t["late_cycles"] == 0
        assert 0 <= t["lateness_p50_us"] <= t["lateness_p99_us"] <= t["lateness_max_us"] <= 5000.0
        assert set(t["realtime"]) == {"sched_fifo", "mlockall", "cpu_affinity", "gc"}
    assert info["timing"]["firmware"]["alarms"] == []       # a clean run raised no alarm
    report = (out / "report.md").read_text()
    assert "**Verdict: PASS**" in report and "## Timing" in report and "### Alarms (0 changes)" in report
    assert "| firmware |" in report and "| plant |" in report
    log = (out / "firmware.log").read_text()
    assert "governor-fw run: realtime: sched_fifo" in log and "governor-fw run: timing {" in log


def test_firmware_stopped_for_100_ms_is_invalid_not_fail(scenario, tmp_path):
    out = tmp_path / "run"
    bench = subprocess.Popen(_argv(scenario, out), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                             cwd=REPO)
    try:
        pid = _firmware_pid(out / "firmware_trace.csv", bench)
        trace = out / "firmware_trace.csv"
        while bench.poll() is None and (not trace.exists() or trace.read_text().count("\n") < 40):
            time.sleep(0.02)                  # ticking (0.8 s of the 2.5 s run)
        os.kill(pid, signal.SIGSTOP)
        time.sleep(0.1)
        os.kill(pid, signal.SIGCONT)
        stdout, stderr = bench.communicate(timeout=180)
    finally:
        if bench.poll() is None:
            bench.kill()
    assert bench.returncode == 2, stdout + stderr
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["verdict"] == "invalid"
    assert "not the governor" in metrics["reason"] and "firmware:" in metrics["reason"]
    assert "missed cycle" in metrics["reason"]
    assert "the criteria alone: pass" in metrics["reason"]
    info = json.loads((out / "run.json").read_text())
    # 100 ms at T = 20 ms: 5 deadlines passed, the ones passed by a whole period skipped (3 or 4)
    assert info["timing"]["firmware"]["missed_cycles"] >= 3
    alarms = info["timing"]["firmware"]["alarms"]
    assert any("overrun" in a.get("raised", "") for a in alarms)   # the firmware saw it too, and says so
    assert any("overrun" in a.get("cleared", "") for a in alarms)
    report = (out / "report.md").read_text()
    assert "**Verdict: INVALID** — the bench could not keep time, not the governor" in report
    assert "verdict: INVALID" in stdout


def _rejudge(out: Path, tmp_path: Path, edit) -> tuple[subprocess.CompletedProcess, dict]:
    """`hil-bench report` on a copy of the run whose run.json ``edit`` changed."""
    copy = tmp_path / "copy"
    shutil.copytree(out, copy)
    info = json.loads((copy / "run.json").read_text())
    edit(info)
    (copy / "run.json").write_text(json.dumps(info))
    done = bench_cli("report", copy)
    return done, json.loads((copy / "metrics.json").read_text())


def test_lateness_beyond_the_scenarios_bound_is_invalid(passed_run, tmp_path):
    """realtime_late_limit = 5 ms: a wake-up 6 ms late (as recorded) makes the run invalid."""
    def late(info):
        info["timing"]["plant"]["lateness_max_us"] = 6000.0
    done, metrics = _rejudge(passed_run[1], tmp_path, late)
    assert done.returncode == 2 and metrics["verdict"] == "invalid"
    assert "plant: wake-up 6 ms late, beyond the scenario's 5 ms" in metrics["reason"]


def test_lockstep_watchdog_trip_is_invalid_not_fail(passed_run, tmp_path):
    """A lockstep run whose wall-clock watchdog tripped judges the machine, not the governor."""
    def tripped(info):
        info["mode"] = "lockstep"
        info["timing"]["firmware"]["watchdog_trips"] = 1
    done, metrics = _rejudge(passed_run[1], tmp_path, tripped)
    assert done.returncode == 2 and metrics["verdict"] == "invalid"
    assert "lockstep: the firmware's wall-clock watchdog tripped" in metrics["reason"]
