"""`hil-bench report` on a hand-made run directory: the comparison scenario's multi-window criteria give the known
per-window figures (max, spread), and the report carries the time-series and the comparison plot. No process
besides the report command is started."""
import json
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from hil.bench.tracefile import write_csv

REPO = Path(__file__).resolve().parent.parent
SCEN = REPO / "configs" / "scenarios"
DIPS = (0.020, 0.021, 0.0205)      # pu: peak speed dip of the load step in each window (one per algorithm)


def _dip(t, t0, depth):
    """A load-step response x e^(1 - x), x = t - t0 in s: its deepest point is exactly `depth`, at t0 + 1 s."""
    x = np.clip(t - t0, 0.0, None)
    return np.where(t >= t0, depth * (x / 1.0) * np.exp(1.0 - x / 1.0), 0.0)


def _copy_scenario(dst: Path) -> None:
    text = (SCEN / "algorithm_comparison.toml").read_text(encoding="utf-8")
    shutil.copyfile(REPO / "configs/plants/francis_medium_head.toml", dst / "plant.toml")
    shutil.copyfile(REPO / "configs/params/default.parm", dst / "params_defaults.parm")
    text = text.replace('"../plants/francis_medium_head.toml"', '"plant.toml"')
    text = text.replace('"../params/default.parm"', '"params_defaults.parm"')
    (dst / "scenario.toml").write_text(text, encoding="utf-8")


@pytest.fixture
def run_dir(tmp_path):
    d = tmp_path / "run"
    d.mkdir()
    _copy_scenario(d)
    t = np.round(np.arange(0, int(190.0 / 0.02) + 1) * 0.02, 10)
    speed = np.ones_like(t)
    for (a, _b), depth in zip(((35.0, 60.0), (90.0, 115.0), (145.0, 170.0)), DIPS):
        speed = speed - _dip(t, a + 1.0, depth)
    n = t.size
    write_csv(d / "trace.csv", {"t": t, "k": np.arange(n), "speed": speed, "gate": 0.5 + (1.0 - speed),
                                "gate_cmd": 0.5 + (1.0 - speed), "power": np.full(n, 0.5), "head": np.ones(n),
                                "load": np.full(n, 0.5), "mode": np.full(n, 2)})
    return d


def test_report_on_a_hand_made_comparison_run(run_dir):
    done = subprocess.run([sys.executable, "-m", "hil.bench.cli", "report", str(run_dir)], capture_output=True,
                          text=True, cwd=REPO, timeout=60)
    metrics = json.loads((run_dir / "metrics.json").read_text())
    crit = {c["name"]: c for c in metrics["criteria"]}
    each = crit["max_deviation_each"]
    assert each["values"] == pytest.approx([d * 100 for d in DIPS], abs=1e-3)      # %: one per window
    assert each["value"] == pytest.approx(2.1, abs=1e-3) and each["passed"]
    spread = crit["max_deviation_spread"]
    assert spread["value"] == pytest.approx((0.021 - 0.020) / 0.021 * 100, abs=1e-2) and spread["passed"]
    assert done.returncode == (0 if metrics["verdict"] == "pass" else 1), done.stdout + done.stderr
    report = (run_dir / "report.md").read_text()
    for png in ("timeseries.png", "compare_max_deviation_each.png", "compare_max_deviation_spread.png"):
        assert (run_dir / png).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n", png
        assert f"]({png})" in report
    assert "| max_deviation_each |" in report and "| max_deviation_spread |" in report
