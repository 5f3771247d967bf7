"""The C application in the loop (issue 11, "proof in the loop"): `hil-bench run --core c` starts
`governor-fw run --core c`, whose every tick is the C application's cycle (governor_fw/c/gfw_app.c,
through ctypes on the Python super-loop and bus), and the recorded trace.csv is byte for byte the
Python core's.

In `make test`: the 30 s default run against the golden trace (which the Python core makes), and a
fault scenario and the default one with ground-station events (live parameters, the algorithm by
PARAM_SET and by command, a set point, a reset: the bench's MAVLink link and the firmware's
lockstep hold go through the C core's mailbox and live parameter path) run with both cores.
In `make test-e2e`: every shipped scenario with both cores (tests/test_bench_suite.py).
"""
from __future__ import annotations

import gzip
import json
import os
import shutil

import pytest

from tests.golden.default_trace import GOLDEN, ROOT, first_difference
from tests.support.bench_cli import bench_cli
from tests.support.scenario_cut import cut_scenario

pytestmark = pytest.mark.skipif(os.geteuid() != 0 and shutil.which("unshare") is None,
                                reason="needs a private network namespace for the udp_multicast bus")

SCEN = ROOT / "configs" / "scenarios"


def _run(tmp_path, scenario, core: str, name: str):
    out = tmp_path / name
    done = bench_cli("run", scenario, "--out", out, "--force", "--mode", "lockstep", "--gcs", "none", "--core", core)
    assert done.returncode == 0, done.stdout + done.stderr
    return out


def test_default_run_with_the_c_core_is_byte_identical_to_the_golden_trace(tmp_path):
    scen = cut_scenario(SCEN / "default.toml", 30.0, tmp_path / "default_30s.toml")
    out = _run(tmp_path, scen, "c", "c")
    got = (out / "trace.csv").read_bytes()
    want = gzip.decompress(GOLDEN.read_bytes())
    assert got == want, first_difference(got, want)
    log = (out / "firmware.log").read_text()
    assert "governor-fw run: control application: C (libgfw-" in log       # the C cycle ran, not the Python
    info = json.loads((out / "run.json").read_text())
    assert info["core"] == "c"
    assert any("--core" in p["argv"] and "c" in p["argv"] for p in info["processes"] if p.get("argv"))


# the ground station's part, played by the bench's MAVLink link on its ticks (lockstep hold): a live
# parameter (the grid gain set), the algorithm switched by PARAM_SET and by command (incremental, the
# analog-equivalent structure, pseudo-incremental: no shipped scenario runs the analog one), a power
# set point by command, a fault reset
LINK_EVENTS = """
[[event]]
t = 44.0
action = "param"
name = "GC_BT"
value = 0.5
[[event]]
t = 46.0
action = "param"
name = "GOV_ALGO"
value = 1
[[event]]
t = 50.0
action = "command"
name = "user_4"
value = 3
[[event]]
t = 52.0
action = "command"
name = "user_3"
value = 0.6
[[event]]
t = 54.0
action = "command"
name = "user_4"
value = 2
[[event]]
t = 56.0
action = "command"
name = "user_1"
value = 5
"""


@pytest.mark.parametrize("stem, seconds, extra", [("sensor_fault_gate", 50.0, ""), ("default", 60.0, LINK_EVENTS)],
                         ids=["sensor_fault_gate", "default_with_link_events"])
def test_c_core_trace_is_byte_identical_to_the_python_core(tmp_path, stem, seconds, extra):
    scen = cut_scenario(SCEN / f"{stem}.toml", seconds, tmp_path / f"{stem}.toml")
    scen.write_text(scen.read_text() + extra)
    py = (_run(tmp_path, scen, "python", "py") / "trace.csv").read_bytes()
    out = _run(tmp_path, scen, "c", "c")
    c = (out / "trace.csv").read_bytes()
    events = json.loads((out / "run.json").read_text()).get("firmware_events", [])
    assert all(e["accepted"] for e in events) and len(events) == extra.count("[[event]]")
    assert len(py.splitlines()) > 1000
    assert c == py, first_difference(c, py)


def test_core_c_with_another_firmware_is_refused(tmp_path):
    done = bench_cli("run", SCEN / "default.toml", "--out", tmp_path / "x", "--core", "c", "--firmware", "external")
    assert done.returncode == 2 and "--core c: only with --firmware python" in done.stderr
    assert not (tmp_path / "x").exists()
