"""`hil-plant simulate` through the real command."""
from __future__ import annotations

import csv
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from scipy.integrate import solve_ivp

ROOT = Path(__file__).resolve().parents[1]
PLANTS = ROOT / "configs/plants"
EXE = Path(sys.executable).with_name("hil-plant")


def run(*args):
    return subprocess.run([str(EXE), "simulate", *map(str, args)], capture_output=True, text=True, timeout=120)


def read_out(path):
    with open(path, newline="") as fh:
        rows = list(csv.DictReader(fh))
    return rows


def test_textbook_zoh_inputs_against_seed_ode(tmp_path):
    """Rows between period boundaries are held from the first boundary at or after them."""
    inp = tmp_path / "in.csv"
    inp.write_text("t,gate_cmd,breaker,grid_freq\n"
                   "0,0.8,1,1.0\n"
                   "0.5,0.85,1,1.0\n"
                   "1.013,0.83,1,1.001\n"
                   "3,0.83,1,1.001\n")
    out = tmp_path / "out.csv"
    r = run("--plant", PLANTS / "textbook_linear.toml", "--input", inp, "--out", out, "--period", 0.02)
    assert r.returncode == 0, r.stderr
    rows = read_out(out)
    assert len(rows) == 151
    assert {"t", "speed", "gate", "power", "head", "flow", "meas_gate", "meas_unit_freq"} <= set(rows[0])
    # independent: seed equations in (y, h) with the speed held by the bus
    Tw, Ty, eqy, eqh = 2.0, 0.1, 1.0, 0.5

    def f(t, s, ycmd):
        y, h = s
        dy = (ycmd - y) / Ty
        return [dy, (-h / Tw - eqy * dy) / eqh]

    s = [0.0, 0.0]
    worst = 0.0
    for k in range(150):
        tk = 0.02 * k
        g = 0.8 if tk < 0.5 - 1e-12 else (0.85 if tk < 1.013 else 0.83)
        s = solve_ivp(f, (0, 0.02), s, args=(g - 0.8,), method="DOP853", rtol=1e-12, atol=1e-14).y[:, -1]
        row = rows[k + 1]
        worst = max(worst, abs(float(row["gate"]) - 0.8 - s[0]), abs(float(row["head"]) - 1.0 - s[1]))
        gf = 1.0 if tk < 1.013 else 1.001
        assert float(row["speed"]) == gf
    assert worst < 1e-9, worst


def test_francis_isolated_load_step(tmp_path):
    inp = tmp_path / "in.csv"
    inp.write_text("# load step on an isolated Francis unit\nt,gate_cmd,load\n0,0.6,0.633232899187596\n1,0.6,0.68\n\n10,0.6,0.68\n")
    out = tmp_path / "out.csv"
    r = run("--plant", PLANTS / "francis_medium_head.toml", "--input", inp, "--out", out)
    assert r.returncode == 0, r.stderr
    rows = read_out(out)
    assert len(rows) == 501 and float(rows[-1]["t"]) == pytest.approx(10.0)
    sp = np.array([float(x["speed"]) for x in rows])
    assert sp[:50] == pytest.approx(1.0, abs=1e-9)  # steady before the step
    assert sp[-1] < 0.99  # load > turbine power, gate held: the unit slows down


@pytest.mark.parametrize("text,line,word", [
    ("t,load\n0,0.5\n", 1, "gate_cmd"),
    ("t,gate_cmd\n0,0.5\n1,0.6\n1,0.7\n", 4, "not increasing"),
    ("t,gate_cmd\n0,0.5\n1,abc\n", 3, "not a number"),
    ("t,gate_cmd\n0,0.5\n1,nan\n", 3, "not finite"),
    ("t,gate_cmd,breaker\n0,0.5,2\n", 2, "breaker"),
    ("t,gate_cmd,speed\n0,0.5,1\n", 1, "unknown column"),
    ("t,gate_cmd\n0,0.5\n1\n", 3, "cells"),
])
def test_bad_input_csv(tmp_path, text, line, word):
    inp = tmp_path / "in.csv"
    inp.write_text(text)
    r = run("--plant", PLANTS / "francis_medium_head.toml", "--input", inp, "--out", tmp_path / "o.csv")
    assert r.returncode == 2
    assert f"in.csv:{line}" in r.stderr and word in r.stderr, r.stderr


def test_bad_plant_file_exits_2_naming_key(tmp_path):
    text = (PLANTS / "francis_medium_head.toml").read_text()
    bad = tmp_path / "bad.toml"
    bad.write_text(re.sub(r"(?m)^T_w = 1.25", "T_w = -1.25", text))
    inp = tmp_path / "in.csv"
    inp.write_text("t,gate_cmd\n0,0.5\n1,0.5\n")
    r = run("--plant", bad, "--input", inp, "--out", tmp_path / "o.csv")
    assert r.returncode == 2
    assert "bad.toml" in r.stderr and "penstock.T_w" in r.stderr
    assert not (tmp_path / "o.csv").exists()  # refused before anything ran
    r = run("--plant", PLANTS / "francis_medium_head.toml", "--input", inp, "--out", tmp_path / "o.csv", "--period", "0")
    assert r.returncode == 2 and "--period" in r.stderr


def test_domain_error_exits_3_and_keeps_rows(tmp_path):
    text = (PLANTS / "high_head_elastic.toml").read_text()
    text = re.sub(r"(?m)^closing_time = 10.0", "closing_time = 0.0", text)
    text = re.sub(r"(?m)^T_y = 0.3 ", "T_y = 0.01 ", text)
    pf = tmp_path / "fast_closing.toml"
    pf.write_text(text)
    inp = tmp_path / "in.csv"
    inp.write_text("t,gate_cmd,breaker\n0,0.95,1\n0.1,0.0,1\n5,0.0,1\n")
    out = tmp_path / "o.csv"
    r = run("--plant", pf, "--input", inp, "--out", out)
    assert r.returncode == 3, r.stderr
    assert "head" in r.stderr and "t = " in r.stderr
    rows = read_out(out)
    assert 60 < len(rows) < 250  # the rows up to the error (2 T_e = 1.6 s after the closure)
