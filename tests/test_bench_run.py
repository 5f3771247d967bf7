"""`hil-bench run` / `hil-bench report` end to end: the real plant and firmware processes on
udp_multicast in a private namespace, a short scenario, the run directory, exit codes."""
import csv
import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import can
import pytest

from tests.support.bench_cli import bench_cli

REPO = Path(__file__).resolve().parent.parent
PLANT = REPO / "configs/plants/francis_medium_head.toml"
PARAMS = REPO / "configs/params/default.parm"

pytestmark = pytest.mark.skipif(os.geteuid() != 0 or shutil.which("ip") is None,
                                reason="needs root and iproute2 for the private network namespace")

SCENARIO = f'''[scenario]
name = "short"
description = "no load, synchronize, 30 % power"
plant = "{PLANT}"
params = "{PARAMS}"
duration = 14.0
period = 0.02
initial = "no_load"

[param]
CTRL_MODE = 2
PSP_RAMP = 0.2
PW_BT = 0.125
PW_TDASH = 1.0

[[event]]
t = 0.0
action = "start"
[[event]]
t = 1.0
action = "breaker_close"
[[event]]
t = 2.0
action = "power_setpoint"
value = 0.3
[[event]]
t = 4.0
action = "param"
name = "GATE_RATE_MAX"
value = 0.5

[[criterion]]
name = "power_reached"
metric = "final_value"
signal = "power"
min = 0.27
max = 0.33
source = "test"

[[criterion]]
name = "speed_held"
metric = "max_deviation"
signal = "speed"
from = 2.0
reference = 1.0
unit = "%"
max = LIMIT
source = "test"
'''


def bench(*args, timeout=120):
    return subprocess.run([sys.executable, "-m", "hil.bench.cli", *map(str, args)], capture_output=True,
                          text=True, cwd=REPO, timeout=timeout)


@pytest.fixture(scope="module")
def passed_run(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("benchrun")
    path = tmp / "short.toml"
    path.write_text(SCENARIO.replace("LIMIT", "1.0"), encoding="utf-8")
    out = tmp / "run"
    done = bench("run", path, "--out", out)
    return done, path, out


def test_run_passes_and_prints_verdict_figures_report(passed_run):
    done, _, out = passed_run
    assert done.returncode == 0, done.stdout + done.stderr
    assert "verdict: PASS" in done.stdout
    assert "power_reached" in done.stdout and "speed_held" in done.stdout
    assert f"report: {out / 'report.md'}" in done.stdout


def test_run_directory_layout(passed_run):
    _, _, out = passed_run
    for name in ("trace.csv", "plant_trace.csv", "firmware_trace.csv", "bus.blf", "telemetry.tlog", "metrics.json",
                 "report.md", "run.json", "timeseries.png", "scenario.toml", "plant.toml", "params.parm"):
        assert (out / name).is_file(), name
    with (out / "trace.csv").open() as fh:
        rows = list(csv.DictReader(fh))
    for col in ("t", "k", "speed", "gate", "gate_cmd", "power", "head", "load", "mode"):
        assert col in rows[0], col
    # every tick of the scenario, merged on k, t = k T
    assert len(rows) == 14.0 / 0.02 + 1
    assert [int(r["k"]) for r in rows] == list(range(len(rows)))
    assert float(rows[100]["t"]) == pytest.approx(2.0)
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["verdict"] == "pass"
    for c in metrics["criteria"]:
        assert {"name", "value", "limit", "unit", "passed"} <= set(c)
    run = json.loads((out / "run.json").read_text())
    assert [p["name"] for p in run["processes"]] == ["plant", "firmware"]
    assert all(p["exit_code"] == 0 for p in run["processes"])
    assert "--bus" in run["processes"][1]["argv"] and run["bus"] == "udp_multicast"
    assert run["versions"]["python"]
    # the firmware link's own counters (issue 17): what it handled and what it dropped
    link = run["mavlink"]["firmware_link_counters"]
    assert link["rx_packets"] > 0 and link["tx_packets"] > 0 and "dropped" in link
    # the firmware-side event went over MAVLink and was acknowledged
    assert run["firmware_events"][0]["name"] == "GATE_RATE_MAX" and run["firmware_events"][0]["accepted"]
    assert run["firmware_events"][0]["ack_sim_t"] >= 4.0
    # GATE_RATE_MAX applies only at boot: the firmware says so, and the run notes it
    assert any("next boot" in text for text in run["firmware_events"][0]["status"])
    assert any("GATE_RATE_MAX" in n and "only at the next boot" in n for n in run["notes"])
    # the bus recording holds SYNC frames, readable by python-can
    ids = {m.arbitration_id for m in can.BLFReader(str(out / "bus.blf"))}
    assert 0x080 in ids
    assert (out / "telemetry.tlog").stat().st_size > 1000
    report = (out / "report.md").read_text()
    assert "**Verdict: PASS**" in report and "![timeseries](timeseries.png)" in report
    assert "- MAVLink event at t = 4 s: param GATE_RATE_MAX = 0.5, accepted" in report


def test_report_rejudges_without_rerunning(passed_run, tmp_path):
    _, _, out = passed_run
    copy = tmp_path / "copy"
    shutil.copytree(out, copy)
    trace_before = (copy / "trace.csv").read_bytes()
    text = (copy / "scenario.toml").read_text().replace("min = 0.27", "min = 0.32")
    (copy / "scenario.toml").write_text(text)
    done = bench_cli("report", copy)
    assert done.returncode == 1, done.stdout + done.stderr
    assert "verdict: FAIL" in done.stdout
    metrics = json.loads((copy / "metrics.json").read_text())
    assert metrics["verdict"] == "fail"
    assert [c["passed"] for c in metrics["criteria"]] == [False, True]
    assert (copy / "trace.csv").read_bytes() == trace_before
    assert bench_cli("report", tmp_path / "nothing").returncode == 2


def test_failing_criterion_exits_1_and_never_overwrites(tmp_path):
    path = tmp_path / "short.toml"
    path.write_text(SCENARIO.replace("LIMIT", "1.0").replace("min = 0.27", "min = 0.32"), encoding="utf-8")
    out = tmp_path / "run"
    done = bench("run", path, "--out", out)
    assert done.returncode == 1, done.stdout + done.stderr
    assert json.loads((out / "metrics.json").read_text())["verdict"] == "fail"
    again = bench("run", path, "--out", out)
    assert again.returncode == 2 and "--force" in again.stderr


def test_a_parameter_the_firmware_refuses_stops_the_run_before_it_starts(tmp_path):
    # an out-of-range parameter: checked by the firmware's own rules (governor-fw params check)
    # before any process starts: exit 2, one message naming it, no run directory. (A run that
    # errors once started keeps what it recorded: tests/test_bench_ready.py, test_bench_files.py.)
    path = tmp_path / "bad_param.toml"
    path.write_text(SCENARIO.replace("LIMIT", "1.0").replace("PSP_RAMP = 0.2", "PSP_RAMP = 50.0"), encoding="utf-8")
    out = tmp_path / "run"
    done = bench("run", path, "--out", out)
    assert done.returncode == 2, done.stdout + done.stderr
    assert "PSP_RAMP" in done.stderr and "outside" in done.stderr and "Traceback" not in done.stderr
    assert not out.exists()
