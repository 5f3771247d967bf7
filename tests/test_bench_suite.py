"""`hil-bench suite`: the shipped scenarios in parallel (each in its own private namespace), summary,
exit status. The issue asks that the suite runs in CI: the first test runs the whole
configs/scenarios/ folder (about 70-120 s of wall time on 2 cores, the longest test of the suite);
benchmarks/bench_suite.py (make bench) times it."""
import json
import os
import shutil
import subprocess
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent
SCEN = REPO / "configs/scenarios"

pytestmark = pytest.mark.skipif(os.geteuid() != 0 or shutil.which("ip") is None,
                                reason="needs root and iproute2 for the private network namespaces")


def suite(*args, timeout=240):
    return subprocess.run([sys.executable, "-m", "hil.bench.cli", "suite", *map(str, args)], capture_output=True,
                          text=True, cwd=REPO, timeout=timeout)


@pytest.mark.e2e
@pytest.mark.timeout(3600)  # ~3 x 180 s on 2 free cores (both cores, float32); the suite's own limit is 900 s
def test_suite_of_all_shipped_scenarios_passes(tmp_path):
    names = sorted(p.stem for p in SCEN.glob("*.toml"))
    assert len(names) >= 16
    done = suite(SCEN, "--out", tmp_path / "out", "--jobs", "2", timeout=900)
    assert done.returncode == 0, done.stdout + done.stderr
    n = len(names)
    assert f"{n} scenarios: {n} pass, 0 fail, 0 error" in done.stdout
    for name in names:
        assert f"| {name} | PASS |" in done.stdout
        assert json.loads((tmp_path / "out" / name / "metrics.json").read_text())["verdict"] == "pass"
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert summary["counts"] == {"pass": n, "fail": 0, "error": 0, "invalid": 0}
    static = tmp_path / "out" / "static_characteristic"
    assert (static / "static_characteristic.png").is_file()
    assert "![static_characteristic](static_characteristic.png)" in (static / "report.md").read_text()
    assert (tmp_path / "out" / "summary.md").is_file()
    assert "hil-bench suite" in done.stderr  # the tqdm progress bar
    # each run had its own network namespace (ip netns as root, else an unprivileged user namespace):
    # runs that overlapped in time never shared one (the kernel reuses the identity of a freed one)
    infos = [json.loads((tmp_path / "out" / name / "run.json").read_text()) for name in names]
    spans = [(i["time_epoch"], i["time_epoch"] + i["wall_time_s"], i["network_namespace"]) for i in infos]
    overlapping = [(a, b) for i, a in enumerate(spans) for b in spans[i + 1:] if a[0] < b[1] and b[0] < a[1]]
    assert overlapping, "--jobs 2: no two runs overlapped in time"
    assert all(a[2] != b[2] for a, b in overlapping), "two runs at the same time shared a network namespace"
    # issue 11: every scenario passes with the C application in the loop, and its trace.csv is
    # byte for byte the Python core's (governor-fw run --core c; tests/test_core_c.py in make test)
    done = suite(SCEN, "--out", tmp_path / "c", "--jobs", "2", "--core", "c", timeout=900)
    assert done.returncode == 0, done.stdout + done.stderr
    assert f"{n} scenarios: {n} pass, 0 fail, 0 error" in done.stdout
    differ = [name for name in names if (tmp_path / "c" / name / "trace.csv").read_bytes()
              != (tmp_path / "out" / name / "trace.csv").read_bytes()]
    assert not differ, f"--core c traces differ from the Python core's: {differ}"
    assert all(json.loads((tmp_path / "c" / name / "run.json").read_text())["core"] == "c" for name in names)
    # issue 12: every scenario passes with the float32 build of the C firmware in the loop
    # (--c-build float32; its default run against the double's: tests/test_core_c_float32.py)
    done = suite(SCEN, "--out", tmp_path / "f32", "--jobs", "2", "--core", "c", "--c-build", "float32", timeout=900)
    assert done.returncode == 0, done.stdout + done.stderr
    assert f"{n} scenarios: {n} pass, 0 fail, 0 error" in done.stdout
    assert all(json.loads((tmp_path / "f32" / name / "run.json").read_text())["core_build"] == "float32"
               for name in names)


def test_suite_exit_nonzero_when_one_fails(tmp_path):
    folder = tmp_path / "scen"
    folder.mkdir()
    text = (SCEN / "sensor_fault_gate.toml").read_text(encoding="utf-8")
    text = text.replace('"../plants/', f'"{SCEN.parent}/plants/').replace('"../params/', f'"{SCEN.parent}/params/')
    (folder / "ok.toml").write_text(text, encoding="utf-8")
    # the same run with an impossible limit
    (folder / "strict.toml").write_text(text.replace("max = 0.5\nsource", "max = 0.001\nsource"), encoding="utf-8")
    done = suite(folder, "--out", tmp_path / "out", "--jobs", "2", "--junit", tmp_path / "junit.xml")
    assert done.returncode == 1, done.stdout + done.stderr
    assert "| strict | FAIL |" in done.stdout and "| ok | PASS |" in done.stdout
    assert "strict: fail" in done.stdout
    # the JUnit XML a CI system reads: one testcase per scenario, the failing one a failure with its criterion
    root = ET.parse(tmp_path / "junit.xml").getroot()
    assert root.tag == "testsuites" and (root.get("tests"), root.get("failures"), root.get("errors")) == ("2", "1", "0")
    cases = {c.get("name"): c for c in root.iter("testcase")}
    assert set(cases) == {"ok", "strict"}
    assert not list(cases["ok"]) or [e.tag for e in cases["ok"]] == ["system-out"]
    failure = cases["strict"].find("failure")
    assert failure is not None and cases["strict"].find("error") is None
    assert "failed:" in failure.get("message") and "limit 0.001" in failure.text
    assert str(tmp_path / "out" / "strict" / "report.md") in cases["strict"].find("system-out").text


def test_suite_validates_every_file_first(tmp_path):
    """A scenario that does not validate is its own error row (file:line), never a run directory."""
    folder = tmp_path / "scen"
    folder.mkdir()
    (folder / "a.toml").write_text('[scenario]\nname = "a"\nduration = 1.0\n', encoding="utf-8")
    done = suite(folder, "--out", tmp_path / "out", "--junit", tmp_path / "junit.xml")
    assert done.returncode == 2
    assert f"{folder / 'a.toml'}:1:" in done.stderr
    case = ET.parse(tmp_path / "junit.xml").getroot().find("testsuite/testcase")
    assert case.get("name") == "a" and case.find("failure") is None
    assert f"{folder / 'a.toml'}:1:" in case.find("error").get("message")
    assert "| a | ERROR |" in done.stdout and "1 scenarios: 0 pass, 0 fail, 1 error" in done.stdout
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert summary["counts"] == {"pass": 0, "fail": 0, "error": 1, "invalid": 0}
    assert not (tmp_path / "out" / "a").exists()


def test_parallel_runs_on_one_shared_bus_are_refused(tmp_path):
    files = [SCEN / "sensor_fault_gate.toml", SCEN / "kaplan_cam.toml"]
    done = suite(*files, "--out", tmp_path / "out", "--jobs", "2", "--bus", "socketcan:vcan0")
    assert done.returncode == 2 and "shared by every run" in done.stderr
    assert not (tmp_path / "out").exists()
