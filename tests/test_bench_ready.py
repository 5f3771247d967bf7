"""The bench starts the firmware only once the plant node's heartbeat (0x702) is on the bus: a node that is slow
to start still gets SYNC(0) (the trace starts at tick 0), a node that never sends one ends the run with
verdict error before the firmware is started. Also the bad-option paths of `hil-bench run` (no process starts)."""
import csv
import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from hil.bench import commands, mavlink_wiring
from hil.bench import run as R
from tests.support.bench_cli import bench_cli

REPO = Path(__file__).resolve().parent.parent
PLANT = REPO / "configs/plants/francis_medium_head.toml"
PARAMS = REPO / "configs/params/default.parm"

needs_ns = pytest.mark.skipif(os.geteuid() != 0 or shutil.which("ip") is None,
                              reason="needs root and iproute2 for the private network namespace")

SCENARIO = f'''[scenario]
name = "ready"
plant = "{PLANT}"
params = "{PARAMS}"
duration = 3.0
period = 0.02
initial = "no_load"

[[event]]
t = 0.0
action = "start"

[[criterion]]
name = "speed_held"
metric = "max_deviation"
signal = "speed"
reference = 1.0
unit = "%"
max = 2.0
source = "test"
'''

SLOW_START = ("import runpy, sys, time; time.sleep(float(sys.argv[1])); sys.argv = ['hil-plant'] + sys.argv[2:]; "
              "runpy.run_module('hil.plant.cli', run_name='__main__')")


@pytest.fixture(autouse=True)
def in_process_namespace(monkeypatch):
    """These tests patch the bench in this process (commands.plant_command, ...): the root namespace path
    keeps the run here, where the unprivileged one would start the bench again in a new process
    (that path: tests/test_bench_netns.py)."""
    monkeypatch.setenv("HIL_NETNS", "root")


@pytest.fixture
def scenario(tmp_path):
    path = tmp_path / "ready.toml"
    path.write_text(SCENARIO, encoding="utf-8")
    return path


@needs_ns
def test_slow_node_still_gets_sync_zero(scenario, tmp_path, monkeypatch, capsys):
    real = commands.plant_command

    def slow(*a, **kw):   # the node's interpreter takes 3 s before it even opens the bus
        argv = real(*a, **kw)
        assert argv[1:3] == ["-m", "hil.plant.cli"]
        return [argv[0], "-c", SLOW_START, "3.0", *argv[3:]]

    monkeypatch.setattr(commands, "plant_command", slow)
    out = tmp_path / "run"
    assert R.main([str(scenario), "--out", str(out)]) == 0, capsys.readouterr()
    run = json.loads((out / "run.json").read_text())
    assert run["node_ready"]["nmt_state"] in ("boot-up", "pre-operational")
    plant_argv = run["processes"][0]["argv"]
    assert plant_argv[plant_argv.index("--mode") + 1] == "lockstep"
    with (out / "plant_trace.csv").open() as fh:
        ks = [int(r["k"]) for r in csv.DictReader(fh)]
    assert ks[:3] == [0, 1, 2]             # SYNC(0) reached the node: its trace starts at tick 0
    with (out / "trace.csv").open() as fh:
        assert [int(r["k"]) for r in csv.DictReader(fh)] == list(range(int(3.0 / 0.02) + 1))


@needs_ns
def test_node_without_heartbeat_is_an_error_and_the_firmware_never_starts(scenario, tmp_path, monkeypatch, capsys):
    monkeypatch.setattr(commands, "plant_command", lambda *a, **kw: [sys.executable, "-c", "import time; time.sleep(60)"])
    out = tmp_path / "run"
    assert R.main([str(scenario), "--out", str(out), "--ready-timeout", "2"]) == 2
    assert "no heartbeat (0x702)" in capsys.readouterr().out
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["verdict"] == "error" and "heartbeat" in metrics["reason"]
    run = json.loads((out / "run.json").read_text())
    assert run["processes"][1]["ended"] == "not started" and "exit_code" not in run["processes"][1]
    assert not (out / "firmware.log").exists()
    assert (out / "report.md").is_file()


@needs_ns
def test_node_that_dies_before_its_heartbeat_is_an_error(scenario, tmp_path, monkeypatch, capsys):
    monkeypatch.setattr(commands, "plant_command", lambda *a, **kw: [sys.executable, "-c", "raise SystemExit(7)"])
    out = tmp_path / "run"
    assert R.main([str(scenario), "--out", str(out)]) == 2
    metrics = json.loads((out / "metrics.json").read_text())
    assert "exited with code 7 before its first heartbeat" in metrics["reason"]


@pytest.mark.parametrize("args, message", [
    (["--gcs", "udpout:10.0.0.1:14550"], "--gcs: "),
    (["--gcs", "tcp:127.0.0.1:5760"], "--gcs: "),
    (["--bus", "virtual"], "virtual bus lives inside one process"),
])
def test_bad_options_exit_2_before_any_process(scenario, tmp_path, args, message):
    out = tmp_path / "run"
    done = subprocess.run([sys.executable, "-m", "hil.bench.cli", "run", str(scenario), "--out", str(out), *args],
                          capture_output=True, text=True, cwd=REPO, timeout=60)
    assert done.returncode == 2 and message in done.stderr
    assert not (out / "run.json").exists()


def test_live_ground_station_defaults():
    assert mavlink_wiring.resolve_gcs(None, "realtime") == ["udpout:127.0.0.1:14550"]
    assert mavlink_wiring.resolve_gcs(None, "lockstep") == []
    assert mavlink_wiring.resolve_gcs(["none"], "realtime") == []
    assert mavlink_wiring.resolve_gcs(["udpin:127.0.0.1:14560", "udpout:127.0.0.1:14550"], "lockstep") == \
        ["udpin:127.0.0.1:14560", "udpout:127.0.0.1:14550"]
    with pytest.raises(ValueError):
        mavlink_wiring.resolve_gcs(["udpout:192.168.1.2:14550"], "realtime")


@pytest.mark.skipif(__import__("hil.netns").netns.socketcan_available("vcan0"), reason="this machine has vcan0")
def test_unopenable_bus_is_one_line_and_no_run_directory(scenario, tmp_path):
    """socketcan on a kernel without AF_CAN (or without that interface), a python-can
    interface that does not exist, an adapter that is not there: exit 2, one line naming the
    problem and the fix, nothing written."""
    for bus, words in (("socketcan:vcan0", ("no SocketCAN", "no interface vcan0")),
                       ("nosuchcan:0", ("python-can has no interface 'nosuchcan'",)),
                       ("socketcan", ("expected socketcan:CHANNEL",)),
                       ("pcan:PCAN_USBBUS1,bitrate=500000", ("pcan", "driver"))):
        out = tmp_path / bus.replace(":", "_").replace(",", "_")
        done = bench_cli("run", scenario, "--out", out, "--bus", bus)   # in-process: 4 start-ups spared
        assert done.returncode == 2, done.stdout + done.stderr
        lines = [line for line in done.stderr.splitlines() if line.startswith("hil-bench run:")]
        assert len(lines) == 1 and any(w in lines[0] for w in words), done.stderr
        assert not out.exists(), f"{bus}: the run directory was written"


@needs_ns
@pytest.mark.parametrize("sig", ["SIGINT", "SIGTERM"])
def test_interrupted_run_stops_everything_and_keeps_what_was_recorded(tmp_path, sig):
    import signal
    import time
    path = tmp_path / "long.toml"
    path.write_text(SCENARIO.replace("duration = 3.0", "duration = 60.0").replace('name = "ready"', 'name = "long"')
                    + "", encoding="utf-8")
    out = tmp_path / "run"
    bench = subprocess.Popen([sys.executable, "-m", "hil.bench.cli", "run", str(path), "--out", str(out),
                              "--speedup", "1"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=REPO)
    try:
        trace = out / "plant_trace.csv"
        for _ in range(600):               # until the plant has recorded some ticks (at most 60 s)
            if trace.is_file() and trace.read_text().count("\n") > 20:
                break
            time.sleep(0.1)
        assert bench.poll() is None, bench.communicate()
        bench.send_signal(getattr(signal, sig))
        stdout, stderr = bench.communicate(timeout=60)
    finally:
        if bench.poll() is None:
            bench.kill()
            bench.wait()
    assert bench.returncode == 2, stdout + stderr
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["verdict"] == "error" and f"interrupted by {sig}" in metrics["reason"]
    run = json.loads((out / "run.json").read_text())
    assert all(p["ended"] in ("terminated", "killed", "exited") for p in run["processes"])
    with (out / "trace.csv").open() as fh:
        assert len(list(csv.DictReader(fh))) > 20      # what was recorded is kept
    listed = subprocess.run(["ip", "netns", "list"], capture_output=True, text=True).stdout
    assert run["namespace"] not in listed
