"""`hil-bench suite`: shipped scenarios in parallel (each in its own private namespace), summary,
exit status. The whole folder is timed by benchmarks/bench_suite.py (make bench); CI runs this
subset so the test file stays well under a minute."""
import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent
SCEN = REPO / "configs/scenarios"

pytestmark = pytest.mark.skipif(os.geteuid() != 0 or shutil.which("ip") is None,
                                reason="needs root and iproute2 for the private network namespaces")

# CI subset (the whole folder is ~100 s of wall time on 2 cores, too long for one test file): the grid-connected
# power step, a sensor fault and its safe reaction, the Kaplan unit with its cam (a second plant), the static
# characteristic (its own plot); default.toml runs in tests/test_bench_default.py, every file is validated in
# tests/test_scenario_shipped.py, the comparison plots on a hand-made run in tests/test_bench_plots.py.
SUBSET = ("grid_power_step", "sensor_fault_gate", "kaplan_cam", "static_characteristic")


def suite(*args, timeout=240):
    return subprocess.run([sys.executable, "-m", "hil.bench.cli", "suite", *map(str, args)], capture_output=True,
                          text=True, cwd=REPO, timeout=timeout)


def test_suite_of_shipped_scenarios_passes(tmp_path):
    files = [SCEN / f"{n}.toml" for n in SUBSET]
    done = suite(*files, "--out", tmp_path / "out", "--jobs", "2")
    assert done.returncode == 0, done.stdout + done.stderr
    assert "4 scenarios: 4 pass, 0 fail, 0 error" in done.stdout
    for n in SUBSET:
        assert f"| {n} | PASS |" in done.stdout
        assert json.loads((tmp_path / "out" / n / "metrics.json").read_text())["verdict"] == "pass"
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert summary["counts"] == {"pass": 4, "fail": 0, "error": 0}
    static = tmp_path / "out" / "static_characteristic"
    assert (static / "static_characteristic.png").is_file()
    assert "![static_characteristic](static_characteristic.png)" in (static / "report.md").read_text()
    assert (tmp_path / "out" / "summary.md").is_file()
    assert "hil-bench suite" in done.stderr  # the tqdm progress bar
    # each run had its own namespace
    names = {json.loads((tmp_path / "out" / n / "run.json").read_text())["namespace"] for n in SUBSET}
    assert len(names) == 4


def test_suite_exit_nonzero_when_one_fails(tmp_path):
    folder = tmp_path / "scen"
    folder.mkdir()
    text = (SCEN / "sensor_fault_gate.toml").read_text(encoding="utf-8")
    text = text.replace('"../plants/', f'"{SCEN.parent}/plants/').replace('"../params/', f'"{SCEN.parent}/params/')
    (folder / "ok.toml").write_text(text, encoding="utf-8")
    # the same run with an impossible limit
    (folder / "strict.toml").write_text(text.replace("max = 0.5\nsource", "max = 0.001\nsource"), encoding="utf-8")
    done = suite(folder, "--out", tmp_path / "out", "--jobs", "2")
    assert done.returncode == 1, done.stdout + done.stderr
    assert "| strict | FAIL |" in done.stdout and "| ok | PASS |" in done.stdout
    assert "strict: fail" in done.stdout


def test_suite_validates_every_file_first(tmp_path):
    folder = tmp_path / "scen"
    folder.mkdir()
    (folder / "a.toml").write_text('[scenario]\nname = "a"\nduration = 1.0\n', encoding="utf-8")
    done = suite(folder, "--out", tmp_path / "out")
    assert done.returncode == 2
    assert f"{folder / 'a.toml'}:1:" in done.stderr
    assert not (tmp_path / "out").exists()


def test_parallel_runs_on_one_shared_bus_are_refused(tmp_path):
    files = [SCEN / "sensor_fault_gate.toml", SCEN / "kaplan_cam.toml"]
    done = suite(*files, "--out", tmp_path / "out", "--jobs", "2", "--bus", "socketcan:vcan0")
    assert done.returncode == 2 and "shared by every run" in done.stderr
    assert not (tmp_path / "out").exists()
