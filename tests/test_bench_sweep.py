"""`hil-bench sweep`: sweeps of short lockstep scenarios on a 2-worker dask LocalCluster, through
the command a user types: every row of results.csv, the swept values inside the runs, restart
with the same --out, a worker killed mid-sweep (every row still there, exactly once), and
file:line errors before anything starts. Each run is a 3 s scenario (a few seconds of wall
time); the longer shipped example is configs/sweeps/robustness_francis.toml."""
from __future__ import annotations

import csv
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import psutil
import pytest

from hil.bench.sweep.cli import main as sweep_main
from tests.support.bench_cli import bench_cli

REPO = Path(__file__).resolve().parent.parent
PLANT = REPO / "configs/plants/francis_medium_head.toml"
PARAMS = REPO / "configs/params/default.parm"

needs_bench = pytest.mark.skipif(os.geteuid() != 0 or shutil.which("ip") is None,
                                 reason="needs root and iproute2 for the private network namespaces")

BASE = f"""\
[scenario]
name = "short_step"
plant = "{PLANT}"
params = "{PARAMS}"
duration = 3.0
initial = "no_load"

[param]
NL_BT = 0.5
NL_TDASH = 5.0
NL_TN = 0.5
NL_OPEN_LIMIT = 1.0

[[event]]
t = 0.0
action = "start"
[[event]]
t = 0.5
action = "load"
value = 0.1

[[criterion]]
name = "max_dev"
metric = "max_deviation"
signal = "speed"
from = 0.5
reference = "initial"
unit = "%"
max = 3.0
source = "test limit"

[[criterion]]
name = "final_speed"
metric = "final_value"
signal = "speed"
from = 2.5
min = 0.9
source = "test limit"
"""

GRID = """\
[sweep]
name = "grid4"
scenario = "base.toml"

[axes]
plant.penstock.static_head = [0.95, 1.05]
param.GOV_ALGO = [0, 1]
"""


def write_sweep(folder: Path, axes_text: str = GRID) -> Path:
    (folder / "base.toml").write_text(BASE, encoding="utf-8")
    path = folder / "sweep.toml"
    path.write_text(axes_text, encoding="utf-8")
    return path


def sweep(*args, timeout=800) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "hil.bench.cli", "sweep", *map(str, args)], capture_output=True,
                          text=True, cwd=REPO, timeout=timeout)


def rows(out: Path) -> list[dict[str, str]]:
    with open(out / "results.csv", newline="") as fh:
        return list(csv.DictReader(fh))


EXPECTED = {0: ("0.95", "0"), 1: ("0.95", "1"), 2: ("1.05", "0"), 3: ("1.05", "1")}


def check_rows(out: Path) -> list[dict[str, str]]:
    got = rows(out)
    assert sorted(int(r["point"]) for r in got) == [0, 1, 2, 3]  # every point, exactly once
    for r in got:
        assert (r["plant.penstock.static_head"], r["param.GOV_ALGO"]) == EXPECTED[int(r["point"])]
        assert r["verdict"] == "pass", r
        assert 0.0 < float(r["max_dev"]) < 3.0  # the criterion's value, named as in metrics.json
        assert float(r["max_dev.margin"]) == pytest.approx(3.0 - float(r["max_dev"]))
        assert r["max_dev.verdict"] == "pass" and r["final_speed.verdict"] == "pass"
        assert float(r["wall_time_s"]) > 0 and r["worker"].startswith("tcp://127.0.0.1:")
    return got


@needs_bench
@pytest.mark.timeout(900)  # ~40 s on 2 free cores; a shared, loaded machine is many times slower
def test_grid_sweep_on_two_workers_then_restart_skips_finished_points(tmp_path, capsys):
    path = write_sweep(tmp_path)
    out = tmp_path / "out"
    done = sweep(path, "--out", out, "--workers", "2", "--keep", "all")
    assert done.returncode == 0, done.stdout + done.stderr
    assert "4 of 4 points: 4 pass, 0 fail, 0 error" in done.stdout
    assert "hil-bench sweep" in done.stderr  # the progress bar
    first = check_rows(out)
    assert {r["attempt"] for r in first} == {"1"}
    # the swept values reached the run: the plant file, the firmware's boot parameters, the trace
    run = out / "runs" / "0001"
    assert "static_head = 0.95" in (run / "plant.toml").read_text()
    assert "GOV_ALGO 1" in (run / "params.parm").read_text()
    with open(run / "trace.csv", newline="") as fh:
        head0 = float(next(csv.DictReader(fh))["head"])
    assert head0 == pytest.approx(0.95, abs=0.01)  # the no-load head at h_0 = 0.95
    report = bench_cli("report", run)  # a kept run opens on its own (hil-bench report, in this process)
    assert report.returncode == 0 and "verdict: PASS" in report.stdout, report.stdout + report.stderr
    summary = (out / "summary.md").read_text()
    assert "**Pass rate: 4 / 4 = 100.0 %**" in summary
    assert "![margin_worst](margin_worst.png)" in summary and (out / "margin_max_dev.png").is_file()
    assert not (out / "work").exists()

    # a sweep stopped while writing its fourth row: the restart runs the missing point only
    lines = (out / "results.csv").read_text().splitlines(keepends=True)
    (out / "results.csv").write_text("".join(lines[:4]) + lines[4][:20])
    kept = {int(line.split(",")[0]) for line in lines[1:4]}
    done = sweep(path, "--out", out, "--workers", "2", "--keep", "none")
    assert done.returncode == 0, done.stdout + done.stderr
    assert "3 already finished, running 1" in done.stderr
    again = check_rows(out)
    assert {int(r["point"]) for r in again[:3]} == kept  # the finished rows are untouched, first
    # --keep none: the re-run point keeps no run directory (its earlier one is gone too)
    assert sorted(p.name for p in (out / "runs").iterdir()) == sorted(f"{p:04d}" for p in kept)
    # nothing left: no cluster is started (the command's entry point in this process: no start-up to pay)
    assert sweep_main([str(path), "--out", str(out)]) == 0
    assert "nothing to run" in capsys.readouterr().out
    assert len(rows(out)) == 4


def _worker_running_a_point(root: psutil.Process, deadline: float) -> tuple[psutil.Process, psutil.Process]:
    """(worker, its hil-bench run) once that run's plant process is up."""
    while time.monotonic() < deadline:
        for child in root.children(recursive=True):
            try:
                cmd = child.cmdline()
                if "hil.bench.cli" in cmd and "run" in cmd:
                    run_dir = Path(cmd[cmd.index("--out") + 1])
                    if (run_dir / "plant_trace.csv").is_file():
                        return child.parent(), child
            except (psutil.NoSuchProcess, psutil.ZombieProcess, ValueError, IndexError):
                continue
        time.sleep(0.1)
    raise AssertionError("no bench run started")


@needs_bench
@pytest.mark.timeout(900)
def test_worker_killed_mid_run_still_gives_every_row_exactly_once(tmp_path):
    path = write_sweep(tmp_path)
    out = tmp_path / "out"
    proc = subprocess.Popen([sys.executable, "-m", "hil.bench.cli", "sweep", str(path), "--out", str(out),
                             "--workers", "2"], cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        worker, bench_run = _worker_running_a_point(psutil.Process(proc.pid), time.monotonic() + 600)
        os.kill(worker.pid, signal.SIGKILL)
        stdout, stderr = proc.communicate(timeout=800)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 0, stdout + stderr
    got = check_rows(out)
    assert [r["attempt"] for r in got].count("2") == 1  # the killed point ran again, once
    assert not psutil.pid_exists(bench_run.pid) or bench_run.status() == psutil.STATUS_ZOMBIE
    assert not (out / "runs").exists()  # --keep failed (the default): all passed


BAD = [
    ("[axes]\nfoo.bar = [1]\n", 6, "unknown axis 'foo.bar'"),
    ("[axes]\nplant.penstock.T_ww = [1.0]\n", 6, "has no key 'T_ww'"),
    ("[axes]\nplant.penstock.T_w = [1.0, -1.0]\n", 6, "axis plant.penstock.T_w = -1.0: plant.toml: penstock.T_w: must be > 0 s"),
    ("[axes]\nparam.GOV_ALGO = [0, 7]\n", 6, "axis param.GOV_ALGO = 7: the firmware refuses it"),
    ("[axes]\n\nplant.unit.T_a = {dist = \"uniform\", low = 8.0, high = 7.0}\n", 7, "needs low < high"),
    ("[axes]\nevent.9.value = [0.1]\n", 6, "has 2 [[event]] tables"),
    ("[axes]\nscenario.duration = [3.0, 0.0]\n", 6, "[scenario].duration: must be > 0 s"),
    ("[axes]\nplant.turbine.gate_no_load = [0.08, 0.5]\nplant.turbine.gate_full_load = [0.913, 0.45]\n", 5,
     "point 3 (plant.turbine.gate_no_load = 0.5, plant.turbine.gate_full_load = 0.45): plant.toml: turbine.gate_no_load"),
    ("[axes]\nplant.penstock.T_w = [1.0, 1.0]\n", 6, "a value is listed twice"),
    ("[axes]\nplant.penstock.T_w = 1.0\n", 6, "expected a list of values (grid) or a table"),
]


@pytest.mark.parametrize("axes, line, message", BAD, ids=[b[2][:30] for b in BAD])
def test_bad_sweep_file_is_refused_with_file_and_line(tmp_path, capsys, axes, line, message):
    path = write_sweep(tmp_path, '[sweep]\nname = "bad"\nscenario = "base.toml"\n\n' + axes)
    assert sweep_main([str(path), "--out", str(tmp_path / "out"), "--workers", "1"]) == 2
    err = capsys.readouterr().err
    assert f"{path}:{line}: " in err and message in err, err
    assert not (tmp_path / "out").exists()  # nothing started, nothing written


def test_sweep_header_errors(tmp_path, capsys):
    path = write_sweep(tmp_path, '[sweep]\nscenario = "base.toml"\nsamples = 3\n\n[axes]\nparam.GOV_ALGO = [0, 1]\n')
    assert sweep_main([str(path), "--out", str(tmp_path / "o")]) == 2
    assert f"{path}:3: samples = 3 needs a random axis" in capsys.readouterr().err
    path = write_sweep(tmp_path, '[sweep]\nscenario = "nothere.toml"\n\n[axes]\nparam.GOV_ALGO = [0]\n')
    assert sweep_main([str(path), "--out", str(tmp_path / "o")]) == 2
    assert f"{path}:2: base scenario" in capsys.readouterr().err
    # an --out that holds something else is never written into
    path = write_sweep(tmp_path)
    other = tmp_path / "other"
    other.mkdir()
    (other / "notes.txt").write_text("mine")
    assert sweep_main([str(path), "--out", str(other)]) == 2
    assert "not a sweep folder" in capsys.readouterr().err
    assert sorted(p.name for p in other.iterdir()) == ["notes.txt"]


def test_random_axes_expand_reproducibly(tmp_path):
    from hil.bench.sweep.spec import load_sweep
    path = write_sweep(tmp_path, '[sweep]\nscenario = "base.toml"\nseed = 7\nsamples = 3\n\n[axes]\n'
                                 'param.GOV_ALGO = [0, 2]\n'
                                 'plant.unit.T_a = {dist = "normal", mean = 7.0, std = 0.5, low = 6.5, high = 7.5}\n'
                                 'plant.penstock.T_w = {dist = "choice", values = [1.0, 1.25]}\n')
    a, b = load_sweep(path).points(), load_sweep(path).points()
    assert [p.inputs for p in a] == [p.inputs for p in b]
    assert [p.inputs["param.GOV_ALGO"] for p in a] == [0, 0, 0, 2, 2, 2]
    assert [p.sample for p in a] == [0, 1, 2, 0, 1, 2]
    assert all(6.5 <= p.inputs["plant.unit.T_a"] <= 7.5 for p in a)
    assert len({p.inputs["plant.unit.T_a"] for p in a}) == 6
    assert {p.inputs["plant.penstock.T_w"] for p in a} <= {1.0, 1.25}


@pytest.mark.parametrize("path", sorted((REPO / "configs/sweeps").glob("*.toml")), ids=lambda p: p.stem)
def test_shipped_sweeps_are_valid(path):
    from hil.bench.sweep.check import check_sweep
    from hil.bench.sweep.spec import load_sweep
    s = load_sweep(path)
    points = s.points()
    files = check_sweep(s, points)
    assert len(points) >= 4 and "swept: " in files.build(points[-1])["plant.toml"]
