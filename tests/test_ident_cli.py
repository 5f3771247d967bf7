"""`hil-bench identify --plant` end to end: the test through the firmware and the plant on the bench,
then the identification from its trace (the acceptance bounds of the identification issue on the
textbook unit with 0.001 pu of noise on every transducer, open loop).  The closed loop, the Francis
unit at three operating points, the Kaplan unit and the cross-validation run are in
benchmarks/bench_identify.py (minutes of bench time)."""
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
from tests import ident_data as D

# the end-to-end identification runs are not yet proven on this machine (the identification
# issue is open): `make test` deselects them until it lands; run them with `-m ident_e2e`
pytestmark_e2e = pytest.mark.ident_e2e
pytestmark = [pytestmark_e2e, pytest.mark.skipif(os.geteuid() != 0 or shutil.which("ip") is None,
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
