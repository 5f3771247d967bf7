"""`hil-bench report` on a hand-made run directory: the comparison scenario's multi-window criteria give the known
per-window figures (max, spread), and the report carries the time-series and the comparison plot; the time series
draws each criterion's window and limit on its signal and a mode / fault strip, without offset notation. No
process besides the report command is started."""
import json
import shutil
from pathlib import Path

import numpy as np
import pytest

from hil.bench.tracefile import write_csv
from tests.support.bench_cli import bench_cli

REPO = Path(__file__).resolve().parent.parent
SCEN = REPO / "configs" / "scenarios"
DIPS = (0.020, 0.021, 0.0205)      # pu: peak speed dip of the load step in each window (one per algorithm)


def _dip(t, t0, depth):
    """A load-step response x e^(1 - x), x = t - t0 in s: its deepest point is exactly `depth`, at t0 + 1 s."""
    x = np.clip(t - t0, 0.0, None)
    return np.where(t >= t0, depth * (x / 1.0) * np.exp(1.0 - x / 1.0), 0.0)


def _copy_scenario(dst: Path, stem: str = "algorithm_comparison") -> None:
    text = (SCEN / f"{stem}.toml").read_text(encoding="utf-8")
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
    done = bench_cli("report", run_dir)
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


def _sensor_fault_run(dst: Path) -> dict:
    """sensor_fault_freq.toml (unit-frequency signal off at 25 s, breaker open at 45 s) in ``dst`` with a
    hand-made trace: speed within 1e-4 of 1 pu (an axis in offset notation would write it as 0 + 1),
    the firmware's fault word set from 25 s, the law's speed-signal fault, a trip at 45 s."""
    _copy_scenario(dst, "sensor_fault_freq")
    t = np.round(np.arange(0, int(70.0 / 0.02) + 1) * 0.02, 10)
    n = t.size
    after = t >= 45.0
    trace = {"t": t, "k": np.arange(n), "speed": 1.0 + 1e-4 * np.sin(t), "gate": np.where(after, 0.0, 0.6),
             "gate_cmd": np.where(after, 0.0, 0.6), "power": np.where(after, 0.0, 0.5), "head": np.ones(n),
             "load": np.zeros(n), "mode": np.select([t < 1.0, after], [2, 8], 4),
             "faults": np.where(t >= 25.0, 1 << 14, 0), "law_faults": np.where(t >= 25.1, 1, 0),
             "do_emergency_shutdown": np.where(t >= 45.1, 1, 0)}
    write_csv(dst / "trace.csv", trace)
    return trace


def test_timeseries_draws_windows_limits_and_the_mode_and_fault_strip(tmp_path):
    from hil.bench import plots
    from hil.bench.report import load_checked
    from hil.bench.tracefile import read_csv
    d = tmp_path / "run"
    d.mkdir()
    _sensor_fault_run(d)
    scenario, crits = load_checked(d / "scenario.toml")
    fig = plots.timeseries_figure(read_csv(d / "trace.csv"), scenario, crits)
    try:
        fig.canvas.draw()
        gids = [a.get_gid() for ax in fig.axes for a in ax.get_children() if a.get_gid()]
        for c in crits:
            assert f"window:{c.name}" in gids, c.name
            assert f"limit:{c.name}" in gids, c.name
        # the signals without a panel of their own get one: the law's fault word, the ESD output
        labels = [ax.get_ylabel() for ax in fig.axes]
        assert "law_faults" in labels and "do_emergency_shutdown" in labels
        # limits where the signal is: power_held_on_grid at 0.5 +- 2 % (of 1 pu, not relative) on the power panel
        power_ax = fig.axes[[i for i, lab in enumerate(labels) if lab.startswith("active power")][0]]
        levels = sorted(float(np.ravel(seg)[1]) for a in power_ax.collections if a.get_gid() == "limit:power_held_on_grid"
                        for seg in a.get_segments())
        assert levels == pytest.approx([0.48, 0.52])
        strip = fig.axes[-1]
        kinds = {a.get_gid() for a in strip.collections}
        assert {"mode_strip", "fault_strip", "injected_fault"} <= kinds
        injected = [a for a in strip.collections if a.get_gid() == "injected_fault"]
        box = injected[0].get_paths()[0].get_extents()
        assert (box.x0, box.x1) == pytest.approx((25.0, 70.0))                 # unit_freq off from 25 s to the end
        assert any("injected: unit_freq off" in txt.get_text() for txt in strip.texts)
        modes = [a for a in strip.collections if a.get_gid() == "mode_strip"]
        assert len(modes) == 3                                                 # no load, grid power, e-stop
        for ax in fig.axes:                                                    # no offset notation anywhere
            assert ax.yaxis.get_offset_text().get_text() == "" and ax.xaxis.get_offset_text().get_text() == ""
            fmt = ax.yaxis.get_major_formatter()
            assert not getattr(fmt, "get_useOffset", lambda: False)()
    finally:
        import matplotlib.pyplot as plt
        plt.close(fig)
    # and through the command: the plot is written
    bench_cli("report", d)
    assert (d / "timeseries.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
