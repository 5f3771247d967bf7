"""Watching a bench run live: `hil-bench run ... --mode realtime --gcs udpout:127.0.0.1:PORT` with the bus in a
private namespace; a separate pymavlink ground-station process on the host's own loopback (outside any namespace)
receives HEARTBEAT and telemetry through the relay while the run goes on, and reads a parameter."""
import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from tests.support.ports import free_port

REPO = Path(__file__).resolve().parent.parent
PLANT = REPO / "configs/plants/francis_medium_head.toml"
PARAMS = REPO / "configs/params/default.parm"

pytestmark = [pytest.mark.wallclock,
              pytest.mark.skipif(os.geteuid() != 0 or shutil.which("ip") is None,
                                 reason="needs root and iproute2 for the private network namespace")]

SCENARIO = f'''[scenario]
name = "live"
plant = "{PLANT}"
params = "{PARAMS}"
duration = 8.0
period = 0.02
initial = "no_load"

[[event]]
t = 0.0
action = "start"
[[event]]
t = 2.0
action = "param"
name = "NL_BT"
value = 0.6

[[criterion]]
name = "speed_held"
metric = "max_deviation"
signal = "speed"
from = 2.0
reference = 1.0
unit = "%"
max = 2.0
source = "test"
'''

# The engineer's ground station: MAVProxy's `--master=udpin:127.0.0.1:PORT`, here as a pymavlink script.
CLIENT = r'''
import json, os, sys, time
os.environ["MAVLINK20"] = "1"
from pymavlink import mavutil
port, param = int(sys.argv[1]), sys.argv[2]
gcs = mavutil.mavlink_connection(f"udpin:127.0.0.1:{port}", source_system=255)
print("listening", flush=True)
out = {"heartbeat": None, "telemetry": [], "param": None}
hb = gcs.recv_match(type="HEARTBEAT", blocking=True, timeout=60)
if hb is not None:
    out["heartbeat"] = {"sys": hb.get_srcSystem(), "type": hb.type}
    while len(out["telemetry"]) < 20:
        m = gcs.recv_match(type=["NAMED_VALUE_FLOAT", "DEBUG_FLOAT_ARRAY"], blocking=True, timeout=5)
        if m is None:
            break
        out["telemetry"].append([m.get_type(), getattr(m, "name", "")])
    for _ in range(10):
        gcs.mav.param_request_read_send(hb.get_srcSystem(), 1, param.encode(), -1)
        until = time.monotonic() + 2.0
        while out["param"] is None and time.monotonic() < until:
            m = gcs.recv_match(type="PARAM_VALUE", blocking=True, timeout=0.5)
            if m is not None and m.param_id.rstrip("\x00") == param:
                out["param"] = {"value": m.param_value, "count": m.param_count}
        if out["param"]:
            break
print(json.dumps(out), flush=True)
'''


def test_realtime_run_is_watchable_from_the_host_loopback(tmp_path):
    path = tmp_path / "live.toml"
    path.write_text(SCENARIO, encoding="utf-8")
    port, bench_port = free_port(), free_port()
    client = subprocess.Popen([sys.executable, "-c", CLIENT, str(port), "GATE_RATE_MAX"], stdout=subprocess.PIPE,
                              stderr=subprocess.PIPE, text=True)
    try:
        assert client.stdout.readline().strip() == "listening"   # bound before the run starts
        done = subprocess.run([sys.executable, "-m", "hil.bench.cli", "run", str(path), "--out", str(tmp_path / "run"),
                               "--mode", "realtime", "--gcs", f"udpout:127.0.0.1:{port}",
                               "--bench-port", str(bench_port)],
                              capture_output=True, text=True, cwd=REPO, timeout=120)
        out, err = client.communicate(timeout=60)
    finally:
        if client.poll() is None:
            client.kill()
            client.wait()
    assert done.returncode == 0, done.stdout + done.stderr
    seen = json.loads(out.strip().splitlines()[-1])
    assert seen["heartbeat"] == {"sys": 1, "type": 0}, err          # MAV_TYPE_GENERIC, system 1
    kinds = {k for k, _ in seen["telemetry"]}
    assert len(seen["telemetry"]) == 20 and kinds & {"NAMED_VALUE_FLOAT", "DEBUG_FLOAT_ARRAY"}
    assert "speed" in {n for _, n in seen["telemetry"]} or "DEBUG_FLOAT_ARRAY" in kinds
    # a live firmware answered with the value of its table (default 1.0 pu/s)
    assert seen["param"] is not None and seen["param"]["count"] > 0
    assert seen["param"]["value"] == pytest.approx(1.0)
    run = json.loads((tmp_path / "run" / "run.json").read_text())
    # both processes in realtime (the node judges silence on the wall clock)
    for proc in run["processes"]:
        assert proc["argv"][proc["argv"].index("--mode") + 1] == "realtime"
    # the bench's own link is one of the relay's endpoints, next to the live one; the host's 14550 stays free
    assert run["mavlink"]["relay_endpoints"][1] == f"udpout:127.0.0.1:{port}"
    assert run["mavlink"]["relay_endpoints"][0] == run["mavlink"]["bench_link"].replace("udpin", "udpout")
    assert run["mavlink"]["bench_link"] == f"udpin:127.0.0.1:{bench_port}"     # --bench-port
    assert run["firmware_events"][0]["accepted"] and run["firmware_events"][0]["name"] == "NL_BT"
    assert not any("next boot" in n for n in run.get("notes", []))     # NL_BT applies live
    # the audit trail in realtime: the scenario's change, a tick or more after its t; the live
    # station only read a parameter, so the run was not modified from outside
    assert [(a["source"], a["name"]) for a in run["audit"]] == [("scenario", "NL_BT")]
    assert run["audit"][0]["tick"] >= 100
    assert "modified run" not in (tmp_path / "run" / "report.md").read_text()
    assert run["mavlink"]["relay_counters"]["to_firmware"] >= 1
