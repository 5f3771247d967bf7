"""The audit trail and exact-tick firmware-side events of `hil-bench run` (issue 14, items 2 and 7):
the real plant and firmware processes in lockstep, the bench's own ground link, and a separate
ground-station process on the MAVLink relay (--gcs) that changes a parameter during the run."""
import csv
import json
import os
import shutil
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

from governor_fw.control.codes import EV_ALGORITHM_SWITCH, EV_RECONFIGURED
from governor_fw.supervision import EV_COMMAND
from tests.support.mavlink_gcs import run_gcs
from tests.support.ports import free_port
from tests.support.bench_cli import bench_cli

REPO = Path(__file__).resolve().parent.parent
PLANT = REPO / "configs/plants/francis_medium_head.toml"
PARAMS = REPO / "configs/params/default.parm"

pytestmark = pytest.mark.skipif(os.geteuid() != 0 or shutil.which("ip") is None,
                                reason="needs root and iproute2 for the private network namespace")

# a parameter at t = 3.02 (tick 151) and a command at t = 4.0 (tick 200): nothing on the plant side
# happens then, so only the firmware's own timing could move them
EXACT = f'''[scenario]
name = "exact_ticks"
plant = "{PLANT}"
params = "{PARAMS}"
duration = 4.5
period = 0.02
initial = "no_load"

[[event]]
t = 0.0
action = "start"
[[event]]
t = 3.02
action = "param"
name = "NL_BT"
value = 0.6
[[event]]
t = 4.0
action = "command"
name = "user_4"
value = 1

[[criterion]]
name = "speed_held"
metric = "max_deviation"
signal = "speed"
from = 2.0
reference = 1.0
unit = "%"
max = 5.0
source = "test"
'''

# paced at real time (10 s of wall time), so that the outside station speaks while the run goes on
MODIFIED = f'''[scenario]
name = "modified"
plant = "{PLANT}"
params = "{PARAMS}"
duration = 10.0
period = 0.02
initial = "no_load"
speedup = 1.0

[[event]]
t = 0.0
action = "start"
[[event]]
t = 1.0
action = "param"
name = "NL_TDASH"
value = 6.0

[[criterion]]
name = "speed_held"
metric = "max_deviation"
signal = "speed"
from = 2.0
reference = 1.0
unit = "%"
max = 5.0
source = "test"
'''


def bench_run(tmp_path: Path, text: str, name: str, *extra: str) -> tuple[subprocess.CompletedProcess, Path]:
    path = tmp_path / f"{name}.toml"
    path.write_text(text, encoding="utf-8")
    out = tmp_path / name
    done = subprocess.run([sys.executable, "-m", "hil.bench.cli", "run", str(path), "--out", str(out), *extra],
                          capture_output=True, text=True, cwd=REPO, timeout=240)
    return done, out


def wait_until_bound(port: int, timeout: float = 60.0) -> None:
    """Until a process holds UDP 127.0.0.1:PORT (the ground station listens before the run starts)."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
            try:
                s.bind(("127.0.0.1", port))
            except OSError:
                return
        time.sleep(0.05)
    raise AssertionError(f"the ground station did not bind udp port {port} within {timeout} s")


def firmware_rows(out: Path) -> list[dict[str, str]]:
    with (out / "firmware_trace.csv").open() as fh:
        return list(csv.DictReader(fh))


def first_tick(rows, column: str, bit: int) -> int:
    return next(int(r["k"]) for r in rows if int(r[column]) & bit)


def test_lockstep_events_land_on_their_tick_and_runs_repeat_bit_for_bit(tmp_path):
    runs = [bench_run(tmp_path, EXACT, f"run{i}") for i in (1, 2)]
    for done, out in runs:
        assert done.returncode == 0, done.stdout + done.stderr
        rows = firmware_rows(out)
        # the law took NL_BT over in the control task of tick round(3.02 / 0.02) = 151, the
        # algorithm command in that of tick 200: the trace shows the effect on the tick itself
        assert first_tick(rows, "events", EV_RECONFIGURED) == 151
        assert first_tick(rows, "events", EV_ALGORITHM_SWITCH) == 200
        assert first_tick(rows, "fw_events", EV_COMMAND) == 200
        run = json.loads((out / "run.json").read_text())
        assert "--lockstep-hold" in run["processes"][1]["argv"]
        assert [(e["name"], e["held_at"], e["applied_tick"]) for e in run["firmware_events"]] == \
            [("NL_BT", 151, 151), ("user_4", 200, 200)]
        # the audit trail lists the scenario's own changes, and the verdict stays plain
        assert [(a["tick"], a["source"], a["what"], a["name"], a["value"]) for a in run["audit"]] == \
            [(151, "scenario", "param", "NL_BT", 0.6), (200, "scenario", "command", "user_4", 1.0)]
        report = (out / "report.md").read_text()
        assert "## Audit trail" in report
        assert "| 151 | 3.02 | scenario (line 12) | NL_BT = 0.6 |" in report
        assert "| 200 | 4 | scenario (line 17) | command user_4 1 |" in report
        assert "modified run" not in report and "modified run" not in done.stdout
    assert (runs[0][1] / "trace.csv").read_bytes() == (runs[1][1] / "trace.csv").read_bytes()


def test_a_ground_station_on_the_relay_changes_a_parameter_and_the_report_says_so(tmp_path):
    port = free_port()
    seen: dict = {}

    def station():   # the engineer's ground station, its own process (MAVProxy's --master=udpin:...)
        try:
            seen["steps"] = run_gcs(port, [   # once the run is 2 s in (its telemetry's tick), NL_BT 0.6
                {"op": "wait_value", "name": "tick", "above": 100, "timeout": 60.0},
                {"op": "set", "name": "NL_BT", "value": 0.6, "timeout": 10.0}], timeout=300, heartbeat_timeout=150.0)
        except Exception as exc:  # reported by the assertions below
            seen["error"] = repr(exc)

    gcs = threading.Thread(target=station)
    gcs.start()
    try:
        wait_until_bound(port)
        done, out = bench_run(tmp_path, MODIFIED, "run", "--gcs", f"udpout:127.0.0.1:{port}")
    finally:
        gcs.join(320)
    assert "error" not in seen, seen
    assert seen["steps"][0].get("value") is not None, seen   # it heard the run's telemetry
    answer = seen["steps"][1]["value"]
    assert answer is not None and answer[0] == "NL_BT" and answer[1] == pytest.approx(0.6)
    # the verdict is the criteria's (exit 0 on a pass), with the words
    assert done.returncode == 0, done.stdout + done.stderr
    assert "judged on a modified run" in done.stdout
    run = json.loads((out / "run.json").read_text())
    outside = [a for a in run["audit"] if a["source"] != "scenario"]
    assert len(outside) == 1, run["audit"]
    change = outside[0]
    assert (change["source"], change["what"], change["name"], change["value"]) == \
        ("ground station 255/190", "param", "NL_BT", 0.6)
    assert 100 < change["tick"] < 500                                # while the run went on
    # the tick the audit names is the one whose control task took the value over
    reconfigured = [int(r["k"]) for r in firmware_rows(out) if int(r["events"]) & EV_RECONFIGURED]
    assert change["tick"] in reconfigured and 50 in reconfigured     # and NL_TDASH's, the scenario's
    assert [(a["tick"], a["name"]) for a in run["audit"] if a["source"] == "scenario"] == [(50, "NL_TDASH")]
    report = (out / "report.md").read_text()
    verdict = next(line for line in report.splitlines() if line.startswith("**Verdict: PASS**"))
    assert "judged on a modified run" in verdict and f"at tick {change['tick']}" in verdict
    assert "ground station 255/190" in verdict
    assert f"| {change['tick']} | {change['t']:g} | **ground station 255/190** | NL_BT = 0.6 |" in report
    # `hil-bench report` re-judges from run.json and says the same
    again = bench_cli("report", out)
    assert again.returncode == 0, again.stdout + again.stderr
    assert "judged on a modified run" in (out / "report.md").read_text()
