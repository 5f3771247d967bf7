"""The unit's stage-by-stage identification (hil/ident/unit_model.py) on synthetic test data from
the plant model and its plant file, and `hil-bench identify --run` on bad recorded run directories
(too short, PRBS period longer than the record, not persistently exciting, non-physical, no test
at all) and bad arguments: each a clear message, exit 2 and no identified.toml.  The whole command
on a good record runs in tests/test_ident_cli.py (through the bench)."""
from __future__ import annotations

import json
import subprocess
import sys
import tomllib

import pytest

from hil.ident.report import write_plant_file
from hil.ident.unit_model import PHYSICAL, identify_unit
from hil.plant import load_plant
from tests.support import ident_data as D

TRUTH = {"T_y": 0.1, "T_w": 2.0, "e_qh": 0.5, "e_y": 1.0, "e_h": 1.5, "T_a": 8.0, "e_n": 1.0, "e_x": -1.0}


def test_stages_recover_the_textbook_unit_with_low_noise_and_write_a_plant_file(tmp_path):
    r = identify_unit(D.segments(D.noisy_doc(noise=0.0002)))
    for name in PHYSICAL:
        e = r.physical[name]
        assert e.value == pytest.approx(TRUTH[name], rel=0.02), name
        # one synthetic draw: the 99 % CI misses the truth in 1 % of draws; at 1.5 x its half-width a
        # miss is a 1e-4 event, so this checks the calibration without depending on the draw
        assert abs(e.value - TRUTH[name]) < 1.5 * e.half_width, (name, e.value, e.ci)
        assert e.half_width < 0.05 * abs(TRUTH[name]), name
    assert abs(r.physical["e_g"].value) < 0.01
    names = [s.name for s in r.stages]
    assert names == ["servo", "water column", "turbine", "servo", "water column", "rotor", "load"]
    assert r.assumptions["e_qy"] == pytest.approx(1.0, abs=1e-3)
    # identified.toml: a valid plant file with the textbook plant's sections and keys
    path = tmp_path / "identified.toml"
    write_plant_file(path, r, None, "synthetic")
    plant = load_plant(path)
    assert plant.kind == "linear" and plant.T_w == pytest.approx(2.0, rel=0.02)
    ref = tomllib.loads(D.TEXTBOOK.read_text())
    got = tomllib.loads(path.read_text())
    for section in ("linear", "penstock", "unit", "servo"):
        assert set(got[section]) == set(ref[section]), section


def _identify(*args, timeout=240):
    return subprocess.run([sys.executable, "-m", "hil.bench.cli", "identify", *map(str, args)],
                          capture_output=True, text=True, timeout=timeout, cwd=D.REPO)


@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    """One synthetic run directory (the plant model driven by the test signal), shared."""
    return D.write_run_dir(tmp_path_factory.mktemp("ident") / "run", D.noisy_doc(noise=0.0005))


@pytest.mark.parametrize("case, words", [
    ({"truncate_isolated": 31 * 50 + 400}, "too short a record"),
    ({"truncate_isolated": 700}, "longer than the record"),
    ({"flat_isolated": True}, "not persistently exciting"),
    ({"head_sign": -1.0}, "non-physical"),
    ({"no_events": True}, "no identification test"),
])
def test_bad_records_get_a_clear_message_exit_2_and_no_plant_file(recorded, tmp_path, case, words, capsys):
    from hil.bench.cli import main        # the hil-bench dispatcher, in this process
    run = D.alter(recorded, tmp_path / "run", **case)
    out = tmp_path / "id"
    assert main(["identify", "--run", str(run), "--out", str(out)]) == 2
    line = capsys.readouterr().err.strip().splitlines()[-1]
    assert line.startswith("hil-bench identify: ") and words in line, line
    assert not (out / "identified.toml").exists()
    assert words in json.loads((out / "identify.json").read_text())["error"]


def test_the_command_exits_2_on_a_bad_record(recorded, tmp_path):
    run = D.alter(recorded, tmp_path / "run", truncate_isolated=700)
    done = _identify("--run", run, "--out", tmp_path / "id")
    assert done.returncode == 2 and "longer than the record" in done.stderr.strip().splitlines()[-1]
    assert not (tmp_path / "id" / "identified.toml").exists()


def test_bad_arguments(recorded, tmp_path, capsys):
    from hil.bench.cli import main        # the hil-bench dispatcher, in this process (no bench run starts)

    def fails(*args):
        assert main(["identify", *map(str, args)]) == 2
        return capsys.readouterr().err

    assert "no such run directory" in fails("--run", tmp_path / "nowhere", "--out", tmp_path / "id2")
    assert "belong to --plant" in fails("--run", recorded, "--out", tmp_path / "id3", "--seed", "4")
    assert "--seed 99" in fails("--plant", D.TEXTBOOK, "--out", tmp_path / "id4", "--seed", "99")
    bad = tmp_path / "bad.toml"
    bad.write_text("[plant]\nname = 'x'\n")
    assert "--plant" in fails("--plant", bad, "--out", tmp_path / "id5")
    assert "own operating point" in fails("--plant", D.TEXTBOOK, "--out", tmp_path / "id6", "--power", "0.5")
    assert "--wall-timeout" in fails("--plant", D.TEXTBOOK, "--out", tmp_path / "id7", "--wall-timeout", "0")
    for out in ("id4", "id5", "id6", "id7"):
        assert not (tmp_path / out).exists()      # refused before anything was written
