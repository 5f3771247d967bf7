"""The unit's stage-by-stage identification (hil/ident/unit_model.py) on synthetic test data from
the plant model, and `hil-bench identify --run` on recorded run directories: a good one (every
output, a valid plant file) and bad ones (too short, PRBS period longer than the record, not
persistently exciting, non-physical, no test at all), each a clear message, exit 2 and no
identified.toml."""
from __future__ import annotations

import json
import subprocess
import sys
import tomllib

import pytest

from hil.ident.unit_model import PHYSICAL, identify_unit
from hil.plant import load_plant
from tests import ident_data as D

TRUTH = {"T_y": 0.1, "T_w": 2.0, "e_qh": 0.5, "e_y": 1.0, "e_h": 1.5, "T_a": 8.0, "e_n": 1.0, "e_x": -1.0}


def test_stages_recover_the_textbook_unit_with_low_noise():
    r = identify_unit(D.segments(D.noisy_doc(noise=0.0002)))
    for name in PHYSICAL:
        e = r.physical[name]
        assert e.value == pytest.approx(TRUTH[name], rel=0.02), name
        assert abs(e.value - TRUTH[name]) < 1.5 * e.half_width, (name, e.value, e.ci)   # see below
        assert e.half_width < 0.05 * abs(TRUTH[name]), name
    assert abs(r.physical["e_g"].value) < 0.01
    names = [s.name for s in r.stages]
    assert names == ["servo", "water column", "turbine", "servo", "water column", "rotor", "load"]
    assert r.assumptions["e_qy"] == pytest.approx(1.0, abs=1e-3)


def _identify(*args, timeout=240):
    return subprocess.run([sys.executable, "-m", "hil.bench.cli", "identify", *map(str, args)],
                          capture_output=True, text=True, timeout=timeout, cwd=D.REPO)


@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    """One synthetic run directory (the plant model driven by the test signal), shared."""
    return D.write_run_dir(tmp_path_factory.mktemp("ident") / "run", D.noisy_doc(noise=0.0005))


def test_identify_run_writes_a_valid_plant_file_json_plots_and_report(recorded, tmp_path):
    out = tmp_path / "id"
    done = _identify("--run", recorded, "--out", out)
    assert done.returncode == 0, done.stderr
    plant = load_plant(out / "identified.toml")
    assert plant.kind == "linear"
    ref = tomllib.loads(D.TEXTBOOK.read_text())
    got = tomllib.loads((out / "identified.toml").read_text())
    for section in ("linear", "penstock", "unit", "servo"):
        assert set(got[section]) == set(ref[section]), section
    assert got["penstock"]["T_w"] == pytest.approx(2.0, rel=0.05)
    doc = json.loads((out / "identify.json").read_text())
    for name in PHYSICAL:
        # one synthetic draw: the 99 % CI misses the truth in 1 % of draws; at 1.5 x its half-width a miss
        # is a 1e-4 event, so this checks the calibration without depending on the draw
        c = doc["comparison"][name]
        half = (c["ci"][1] - c["ci"][0]) / 2
        assert abs(c["rel_error"]) < 0.05 and abs(c["abs_error"]) < 1.5 * half, (name, c)
    assert abs(doc["tuner"]["kp_distance"]) < 0.1 and doc["methods"]
    report = (out / "report.md").read_text()
    for png in ("bode.png", "step.png", "residuals.png", "impulse_test1.png"):
        assert (out / png).is_file() and f"]({png})" in report
    assert "identified plant:" in done.stdout
    again = _identify("--run", recorded, "--out", out)
    assert again.returncode == 2 and "--force" in again.stderr


@pytest.mark.parametrize("case, words", [
    ({"truncate_isolated": 31 * 50 + 400}, "too short a record"),
    ({"truncate_isolated": 700}, "longer than the record"),
    ({"flat_isolated": True}, "not persistently exciting"),
    ({"head_sign": -1.0}, "non-physical"),
    ({"no_events": True}, "no identification test"),
])
def test_bad_records_get_a_clear_message_exit_2_and_no_plant_file(recorded, tmp_path, case, words):
    run = D.alter(recorded, tmp_path / "run", **case)
    out = tmp_path / "id"
    done = _identify("--run", run, "--out", out)
    assert done.returncode == 2, done.stdout + done.stderr
    line = done.stderr.strip().splitlines()[-1]
    assert line.startswith("hil-bench identify: ") and words in line, line
    assert not (out / "identified.toml").exists()
    assert words in json.loads((out / "identify.json").read_text())["error"]


def test_bad_arguments(recorded, tmp_path):
    done = _identify("--run", tmp_path / "nowhere", "--out", tmp_path / "id2")
    assert done.returncode == 2 and "no such run directory" in done.stderr
    done = _identify("--run", recorded, "--out", tmp_path / "id3", "--seed", "4")
    assert done.returncode == 2 and "belong to --plant" in done.stderr
    done = _identify("--plant", D.TEXTBOOK, "--out", tmp_path / "id4", "--seed", "99")
    assert done.returncode == 2 and "--seed 99" in done.stderr
    bad = tmp_path / "bad.toml"
    bad.write_text("[plant]\nname = 'x'\n")
    done = _identify("--plant", bad, "--out", tmp_path / "id5")
    assert done.returncode == 2 and "--plant" in done.stderr
    done = _identify("--plant", D.TEXTBOOK, "--out", tmp_path / "id6", "--power", "0.5")
    assert done.returncode == 2 and "own operating point" in done.stderr
