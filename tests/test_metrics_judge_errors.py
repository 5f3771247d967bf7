"""A run that goes wrong is judged, never crashes the judge: error rows with their reasons,
metrics.json, report.md and the plot written, exit status 2 (`hil-bench report` on a
hand-made run directory whose unit tripped)."""
import csv
import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from hil.bench import criteria as C
from hil.bench import report as R
from hil.scenario import load_scenario
from tests.support.bench_cli import bench_cli

REPO = Path(__file__).resolve().parent.parent
SCENARIOS = REPO / "configs/scenarios"
T = 0.02


def tripped_trace(duration: float, trip_at: float, rejection_at: float) -> dict[str, np.ndarray]:
    """A realtime run whose unit tripped before the load rejection it was to be judged on:
    speed coasting to 0 after the emergency shutdown, guide vanes closed, head static."""
    t = np.arange(0.0, duration + T / 2, T)
    run = t < trip_at
    speed = np.where(run, 1.0, np.maximum(0.0, 1.0 - (t - trip_at) / 3.0))
    gate = np.where(run, 0.9, np.maximum(0.0, 0.9 - 0.2 * (t - trip_at)))
    return {"t": t, "k": np.round(t / T), "speed": speed, "gate": gate, "gate_cmd": np.where(run, 0.9, 0.0),
            "power": np.where(run, 1.0, 0.0), "head": np.where(run, 0.98, 1.0), "load": np.where(t < rejection_at, 1.0, 0.0),
            "mode": np.where(run, 3.0, 8.0), "breaker": np.where(run, 1.0, 0.0),
            "fw_freq_setpoint": np.ones_like(t)}


def write_run_dir(out: Path, scenario_file: Path, trace: dict[str, np.ndarray]) -> Path:
    """A run directory as `hil-bench run` leaves it: the scenario's copy with its plant and
    parameter files beside it, and trace.csv."""
    out.mkdir()
    text = scenario_file.read_text(encoding="utf-8")
    text = text.replace('plant = "../plants/francis_medium_head.toml"', 'plant = "plant.toml"')
    text = text.replace('params = "../params/default.parm"', 'params = "params_defaults.parm"')
    (out / "scenario.toml").write_text(text, encoding="utf-8")
    shutil.copy(REPO / "configs/plants/francis_medium_head.toml", out / "plant.toml")
    shutil.copy(REPO / "configs/params/default.parm", out / "params_defaults.parm")
    names = list(trace)
    with (out / "trace.csv").open("w", newline="", encoding="utf-8") as fh:
        w = csv.writer(fh)
        w.writerow(names)
        for row in zip(*(trace[n] for n in names)):
            w.writerow([repr(float(v)) for v in row])
    return out


def test_speed_zero_at_the_reference_is_an_error_row_not_a_division(tmp_path):
    """The realtime run that tripped: speed 0 at the rejection, the criterion relative to it."""
    s = load_scenario(SCENARIOS / "load_rejection_100.toml")
    crits = C.parse_criteria(s, R.param_values(s))
    trace = tripped_trace(s.duration, trip_at=20.0, rejection_at=30.0)
    out = C.judge(crits, s, trace)
    by = {r["name"]: r for r in out["criteria"]}
    rise = by["max_speed_rise"]
    assert rise["value"] is None and not rise["passed"]
    assert "relative to a reference of 0.0 speed" in rise["error"] and "did the unit trip" in rise["error"]
    assert out["verdict"] == "error" and rise["error"] in out["reason"]
    # what could be computed still is: the unit did not carry its load when the breaker opened
    assert by["power_before_rejection"]["value"] == pytest.approx(0.0) and not by["power_before_rejection"]["passed"]


def test_empty_window_nan_and_missing_column_are_error_rows(tmp_path):
    (tmp_path / "plant.toml").write_text("")
    path = tmp_path / "s.toml"
    path.write_text('''[scenario]
name = "s"
plant = "plant.toml"
duration = 10.0
[[criterion]]
name = "late_window"
metric = "swing"
from = 9.995
to = 9.999
max = 1.0
[[criterion]]
name = "nan_speed"
metric = "settling_time"
from = 1.0
final = 1.0
band = 0.01
max = 5.0
[[criterion]]
name = "no_column"
metric = "final_value"
signal = "blade"
max = 1.0
''', encoding="utf-8")
    s = load_scenario(path)
    t = np.arange(0.0, 10.0 + T / 2, T)
    speed = np.ones_like(t)
    speed[300] = np.nan     # one sample at t = 6 s that is not a number
    out = C.judge(C.parse_criteria(s), s, {"t": t, "speed": speed})
    by = {r["name"]: r for r in out["criteria"]}
    assert "no samples of 'speed' in the window 9.995 .. 9.999 s" in by["late_window"]["error"]
    assert "1 of 451 samples in the window are NaN" in by["nan_speed"]["error"]
    assert "no column 'blade'" in by["no_column"]["error"]
    assert all(r["value"] is None and not r["passed"] and r["bound"] == "max" for r in by.values())
    assert out["verdict"] == "error"


def bench(*args):
    return subprocess.run([sys.executable, "-m", "hil.bench.cli", *map(str, args)], capture_output=True, text=True,
                          cwd=REPO, timeout=120)


def test_report_on_a_tripped_run_writes_everything_and_exits_2(tmp_path):
    s = load_scenario(SCENARIOS / "load_rejection_100.toml")
    out = write_run_dir(tmp_path / "run", SCENARIOS / "load_rejection_100.toml",
                        tripped_trace(s.duration, trip_at=20.0, rejection_at=30.0))
    done = bench_cli("report", out)
    assert done.returncode == 2, done.stderr
    assert "Traceback" not in done.stderr
    assert done.stdout.startswith("verdict: ERROR (")
    assert "ERR  max_speed_rise" in done.stdout
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["verdict"] == "error" and "did the unit trip" in metrics["reason"]
    rows = {r["name"]: r for r in metrics["criteria"]}
    assert rows["max_speed_rise"]["error"] and rows["max_speed_rise"]["value"] is None
    assert not rows["power_before_rejection"]["passed"] and "error" not in rows["power_before_rejection"]
    report = (out / "report.md").read_text()
    assert "**Verdict: ERROR**" in report and "| max_speed_rise | — (criterion 'max_speed_rise': relative" in report
    assert (out / "timeseries.png").stat().st_size > 0 and "![timeseries](timeseries.png)" in report


def test_report_on_a_nan_trace_exits_2_with_every_row(tmp_path):
    s = load_scenario(SCENARIOS / "no_load_freq_step.toml")
    trace = tripped_trace(s.duration, trip_at=s.duration + 1, rejection_at=s.duration + 1)
    trace["speed"] = np.full_like(trace["t"], np.nan)   # a transducer that gave no number
    out = write_run_dir(tmp_path / "run", SCENARIOS / "no_load_freq_step.toml", trace)
    done = bench_cli("report", out)
    assert done.returncode == 2, done.stderr
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["verdict"] == "error"
    assert metrics["criteria"] and all("NaN" in r["error"] for r in metrics["criteria"] if r["signal"] == "speed")
    assert (out / "report.md").is_file() and (out / "timeseries.png").is_file()


STEP = """[scenario]
name = "step"
plant = "plant.toml"
params = "params_defaults.parm"
duration = 60.0
initial = "no_load"
[[event]]
t = 10.0
action = "freq_setpoint"
value = 1.04
[[criterion]]
name = "settling_time"
metric = "settling_time"
from = 10.0
final = 1.04
band = 0.0015
max = LIMIT
source = "design value: a test of the exit status"
"""


def test_report_exit_codes_pass_fail(tmp_path):
    """0 pass, 1 fail on the same hand-made run directory, only the limit changed."""
    t = np.arange(0.0, 60.0 + T / 2, T)
    trace = tripped_trace(60.0, trip_at=61.0, rejection_at=61.0)
    trace["speed"] = 1.0 + 0.04 * np.clip((t - 10.0) / 2.0, 0.0, 1.0)   # 1.0 -> 1.04 in 2 s
    (tmp_path / "s.toml").write_text(STEP.replace("LIMIT", "25.0"), encoding="utf-8")
    out = write_run_dir(tmp_path / "run", tmp_path / "s.toml", trace)
    done = bench_cli("report", out)
    assert done.returncode == 0, done.stdout + done.stderr
    (out / "scenario.toml").write_text(STEP.replace("LIMIT", "0.5"), encoding="utf-8")
    done = bench_cli("report", out)
    assert done.returncode == 1 and "FAIL settling_time" in done.stdout


UNJUDGEABLE = f'''[scenario]
name = "unjudgeable"
plant = "{REPO / 'configs/plants/francis_medium_head.toml'}"
params = "{REPO / 'configs/params/default.parm'}"
duration = 3.0
initial = "no_load"

[[event]]
t = 0.0
action = "start"

[[criterion]]
name = "speed_held"
metric = "swing"
max = 0.01
source = "design value: a test of the exit status"

[[criterion]]
name = "power_rise"
metric = "max_deviation"
signal = "power"
reference = "initial"
relative = true
max = 0.1
source = "design value: relative to the power at no load, 0: cannot be computed"
'''


@pytest.mark.skipif(os.geteuid() != 0 or shutil.which("ip") is None,
                    reason="needs root and iproute2 for the private network namespace")
def test_run_and_suite_exit_2_when_a_criterion_cannot_be_computed(tmp_path):
    """The real path: `hil-bench run` and `hil-bench suite` on a run whose only other criterion
    passes: an error row makes the verdict error (exit 2), not fail (1)."""
    folder = tmp_path / "scen"
    folder.mkdir()
    (folder / "unjudgeable.toml").write_text(UNJUDGEABLE, encoding="utf-8")
    done = bench("run", folder / "unjudgeable.toml", "--out", tmp_path / "run")
    assert done.returncode == 2, done.stdout + done.stderr
    assert "ok   speed_held" in done.stdout and "ERR  power_rise" in done.stdout
    rows = {r["name"]: r for r in json.loads((tmp_path / "run" / "metrics.json").read_text())["criteria"]}
    assert rows["speed_held"]["passed"] and "relative to a reference of 0.0 power" in rows["power_rise"]["error"]
    done = subprocess.run([sys.executable, "-m", "hil.bench.cli", "suite", str(folder), "--out", str(tmp_path / "out"),
                           "--jobs", "1"], capture_output=True, text=True, cwd=REPO, timeout=240)
    assert done.returncode == 2, done.stdout + done.stderr
    assert "| unjudgeable | ERROR |" in done.stdout and "1 scenarios: 0 pass, 0 fail, 1 error" in done.stdout
