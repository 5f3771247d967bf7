"""`hil-bench identify --plant` end to end: the test through the firmware and the plant on the bench,
then the identification from its trace (the acceptance bounds of the identification issue on the
textbook unit with 0.001 pu of noise on every transducer, open and closed loop: within 5 % of the
truth and inside its own confidence interval; the nonlinear Francis unit at three operating points:
within 10 % of the plant's local linearization).  The Kaplan unit and the figures are in
benchmarks/bench_identify.py."""
from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import tomllib

import pytest

from hil.ident.unit_model import PHYSICAL
from hil.plant import load_plant
from tests.support import ident_data as D

# each a bench run of minutes of simulated time: make test-e2e (CI), not make test
pytestmark = [pytest.mark.e2e, pytest.mark.skipif(os.geteuid() != 0 or shutil.which("ip") is None,
                                reason="needs root and iproute2 for the private network namespace of the bench")]


def test_identify_plant_open_loop_meets_the_bounds_through_the_bench(tmp_path):
    plant = tmp_path / "textbook_noisy.toml"
    plant.write_text(D.plant_toml(D.noisy_doc(noise=0.001)), encoding="utf-8")
    out = tmp_path / "ident"
    done = subprocess.run([sys.executable, "-m", "hil.bench.cli", "identify", "--plant", str(plant), "--out",
                           str(out), "--loop", "open", "--seed", "3", "--validation-seed", "0"],
                          capture_output=True, text=True, cwd=D.REPO, timeout=1500)
    assert done.returncode == 0, done.stdout[-3000:] + done.stderr[-3000:]
    doc = json.loads((out / "identify.json").read_text())
    for name in PHYSICAL:                       # within 5 % of the truth and inside its own CI
        c = doc["comparison"][name]
        assert abs(c["rel_error"]) <= 0.05 and c["inside_ci"], (name, c)
    # the run went through the firmware's test mode: two tests, started and ended by the firmware
    assert [s.split(" (")[1].split(",")[0] for s in doc["segments"]] == ["grid", "isolated"]
    assert all("ABORTED" not in s for s in doc["segments"]), doc["segments"]
    assert (out / "run" / "trace.csv").is_file() and (out / "test_scenario.toml").is_file()
    # identified.toml: a plant file with the sections and keys of the textbook plant
    assert load_plant(out / "identified.toml").kind == "linear"
    ref = tomllib.loads(D.TEXTBOOK.read_text())
    got = tomllib.loads((out / "identified.toml").read_text())
    for section in ("linear", "penstock", "unit", "servo"):
        assert set(got[section]) == set(ref[section]), section
    assert doc["tuner"]["within_bound"], doc["tuner"]
    report = (out / "report.md").read_text()
    assert "## Physical parameters" in report and "![bode.png](bode.png)" in report
    assert done.stdout.strip().splitlines()[-1] == f"report: {out / 'report.md'}"


def _identify(tmp_path, plant, *args):
    out = tmp_path / "ident"
    done = subprocess.run([sys.executable, "-m", "hil.bench.cli", "identify", "--plant", str(plant), "--out",
                           str(out), *args], capture_output=True, text=True, cwd=D.REPO, timeout=1500)
    assert done.returncode == 0, done.stdout[-3000:] + done.stderr[-3000:]
    return json.loads((out / "identify.json").read_text())


def test_identify_plant_closed_loop_meets_the_bounds_through_the_bench(tmp_path):
    """Closed loop (the direct method: PRBS on the set point, the governor regulating): the same
    bounds as open loop."""
    plant = tmp_path / "textbook_noisy.toml"
    plant.write_text(D.plant_toml(D.noisy_doc(noise=0.001)), encoding="utf-8")
    doc = _identify(tmp_path, plant, "--loop", "closed", "--seed", "1")
    for name in PHYSICAL:
        c = doc["comparison"][name]
        assert abs(c["rel_error"]) <= 0.05 and c["inside_ci"], (name, c)


@pytest.mark.parametrize("power", [0.4, 0.6, 0.8])
def test_identify_the_francis_unit_near_its_local_linearization(tmp_path, power):
    """The nonlinear Francis unit (its own transducer noise): every physical parameter the
    identification bounds within 10 % of linearize() at the operating point of the test (a zero
    truth: within 0.1 pu)."""
    doc = _identify(tmp_path, D.REPO / "configs/plants/francis_medium_head.toml", "--power", str(power),
                    "--validation-seed", "0")
    bounded = {name: c for name, c in doc["comparison"].items() if c["bounded"]}
    assert set(PHYSICAL) <= set(bounded), sorted(bounded)
    for name, c in bounded.items():
        if c["rel_error"] is None:
            assert abs(c["abs_error"]) <= 0.1, (name, c)
        else:
            assert abs(c["rel_error"]) <= 0.10, (name, c)
