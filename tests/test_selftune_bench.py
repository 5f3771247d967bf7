"""The self-tuning governor through the bench, the way a user runs it: `hil-bench run
configs/scenarios/self_tuning.toml` (both processes on the bus, firmware-side events over
MAVLink) passes; the same file with STUNE_ENABLE = 0, the fixed table, overshoots at low head."""
import csv
import json
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent
SCENARIO = REPO / "configs/scenarios/self_tuning.toml"

pytestmark = pytest.mark.skipif(os.geteuid() != 0 or shutil.which("ip") is None,
                                reason="needs root and iproute2 for the private network namespace")


def _bench(scenario: Path, out: Path):
    done = subprocess.run([sys.executable, "-m", "hil.bench.cli", "run", str(scenario), "--out", str(out)],
                          capture_output=True, text=True, cwd=REPO, timeout=600)
    metrics = json.loads((out / "metrics.json").read_text())
    return done, {c["name"]: c for c in metrics["criteria"]}, metrics


def test_self_tuning_scenario_passes_and_retunes_from_a_confident_estimate(tmp_path):
    done, crit, metrics = _bench(SCENARIO, tmp_path / "run")
    assert done.returncode == 0, done.stdout + done.stderr
    assert metrics["verdict"] == "pass"
    assert crit["overshoot_low_head"]["value"] <= 10.0
    with open(tmp_path / "run" / "trace.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    # the estimator's state is in the trace; at 0.6 pu head it is confident and has retuned
    before = next(r for r in rows if float(r["t"]) >= 85.0)
    at_step = next(r for r in rows if float(r["t"]) >= 144.0)
    assert int(at_step["stune_retunes"]) > int(before["stune_retunes"])
    # the linearization of configs/plants/francis_medium_head.toml at 0.595 pu head, 0.3 pu power:
    # K = e_y = 0.565, tau = e_qh T_w = 0.514 s, T_z = 0.860 s (UNIT in tests/support/unit_models.py)
    assert float(at_step["stune_gain"]) == pytest.approx(0.565, rel=0.1)
    assert float(at_step["stune_tau"]) == pytest.approx(0.514, rel=0.2)
    assert float(at_step["stune_tz"]) == pytest.approx(0.860, rel=0.2)
    assert float(at_step["kp"]) < float(before["kp"])         # the clamped table's gain came down


def test_fixed_table_overshoots_at_low_head(tmp_path):
    text = SCENARIO.read_text()
    assert "\nSTUNE_ENABLE = 1 " in text
    off = tmp_path / "self_tuning_off.toml"
    # the PRBS parameter events act only while self-tuning runs: without them the run is the same
    # and has no firmware-side event whose MAVLink acknowledgement a loaded machine could delay
    text, n = re.subn(r'\[\[event\]\]\nt = [0-9.]+\naction = "param"\nname = "STUNE_PRBS_AMP"\nvalue = [0-9.]+\n',
                      "", text)
    assert n == 2
    off.write_text(text.replace("\nSTUNE_ENABLE = 1 ", "\nSTUNE_ENABLE = 0 ")
                   .replace('plant = "../plants/', f'plant = "{REPO}/configs/plants/')
                   .replace('params = "adaptive', f'params = "{REPO}/configs/scenarios/adaptive'))
    done, crit, metrics = _bench(off, tmp_path / "run")
    assert done.returncode == 1, done.stdout + done.stderr
    assert metrics["verdict"] == "fail"
    assert crit["overshoot_rated_head"]["passed"]               # the table is right where it was tuned
    assert not crit["overshoot_low_head"]["passed"]
    assert crit["overshoot_low_head"]["value"] > 12.0            # measured 15.9 %; self-tuned 6.6 %
    with open(tmp_path / "run" / "trace.csv", newline="") as f:
        assert "stune_state" not in next(csv.reader(f))         # feature off: the trace's own columns
