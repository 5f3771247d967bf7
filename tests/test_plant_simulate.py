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


def _held_bus_ode(rows, t_end, T):
    """Independent: seed equations in (y, h) with the speed held by the bus
    (textbook unit), integrated piecewise between the input rows' own times;
    returns the state at t = kT, k = 1 .. t_end / T."""
    Tw, Ty, eqy, eqh = 2.0, 0.1, 1.0, 0.5

    def f(t, s, ycmd):
        y, h = s
        dy = (ycmd - y) / Ty
        return [dy, (-h / Tw - eqy * dy) / eqh]

    grid = [T * k for k in range(1, int(round(t_end / T)) + 1)]
    cuts = sorted(set(grid) | {t for t, _ in rows if 0 < t < t_end})
    s, t, out = [0.0, 0.0], 0.0, {}
    for tc in cuts:
        g = [gc for tr, gc in rows if tr <= t + 1e-12][-1]
        s = solve_ivp(f, (t, tc), s, args=(g - 0.8,), method="DOP853", rtol=1e-12, atol=1e-14).y[:, -1]
        t = tc
        out[tc] = s
    return [out[tk] for tk in grid]


def test_textbook_zoh_inputs_against_seed_ode(tmp_path):
    """Each row is held from its own t to the next row's, also inside a period."""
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
    want = _held_bus_ode([(0.0, 0.8), (0.5, 0.85), (1.013, 0.83)], 3.0, 0.02)
    worst = 0.0
    for k, s in enumerate(want):
        row = rows[k + 1]
        assert float(row["t"]) == pytest.approx(0.02 * (k + 1), abs=1e-12)
        worst = max(worst, abs(float(row["gate"]) - 0.8 - s[0]), abs(float(row["head"]) - 1.0 - s[1]))
        # the speed is the grid frequency in force at the row's time
        assert float(row["speed"]) == (1.0 if 0.02 * (k + 1) < 1.013 else 1.001)
    assert worst < 1e-9, worst


def test_row_shorter_than_a_period_is_not_lost(tmp_path):
    """A 5 ms gate pulse inside one 20 ms period acts for 5 ms (not skipped, not
    stretched), and the result does not depend on --period."""
    inp = tmp_path / "in.csv"
    inp.write_text("t,gate_cmd,breaker\n0,0.8,1\n0.103,0.9,1\n0.108,0.8,1\n1,0.8,1\n")
    got = {}
    for T in (0.02, 0.05):
        out = tmp_path / f"out_{T}.csv"
        r = run("--plant", PLANTS / "textbook_linear.toml", "--input", inp, "--out", out, "--period", T)
        assert r.returncode == 0, r.stderr
        got[T] = read_out(out)
    want = _held_bus_ode([(0.0, 0.8), (0.103, 0.9), (0.108, 0.8)], 1.0, 0.02)
    rows = got[0.02]
    assert len(rows) == 51
    worst = max(max(abs(float(rows[k + 1]["gate"]) - 0.8 - s[0]), abs(float(rows[k + 1]["head"]) - 1.0 - s[1]))
                for k, s in enumerate(want))
    assert worst < 1e-9, worst
    assert float(rows[6]["gate"]) - 0.8 > 1e-3          # the pulse moved the gate at t = 0.12 s
    for j, row in enumerate(got[0.05]):                   # same instants, coarser sampling
        fine = rows[int(round(j * 0.05 / 0.02))] if (j * 5) % 2 == 0 else None
        if fine is not None:
            assert float(row["t"]) == pytest.approx(float(fine["t"]), abs=1e-12)
            assert float(row["gate"]) == pytest.approx(float(fine["gate"]), abs=1e-12)
            assert float(row["head"]) == pytest.approx(float(fine["head"]), abs=1e-12)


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


def test_spreadsheet_bom_and_crlf_accepted(tmp_path):
    inp = tmp_path / "in.csv"
    inp.write_bytes(b"\xef\xbb\xbft,gate_cmd\r\n0,0.6\r\n0.1,0.6\r\n")
    r = run("--plant", PLANTS / "francis_medium_head.toml", "--input", inp, "--out", tmp_path / "o.csv")
    assert r.returncode == 0, r.stderr
    assert len(read_out(tmp_path / "o.csv")) == 6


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


def test_an_unbounded_run_is_refused_before_anything_is_written(tmp_path):
    """An input CSV spanning 1e9 s (or a tiny --period) would write without bound (~250 MB in
    40 s, issue 17 point 8): refused at once, exit 2, no output file."""
    inp = tmp_path / "in.csv"
    inp.write_text("t,gate_cmd\n0,0.5\n1e9,0.5\n", encoding="utf-8")
    out = tmp_path / "out.csv"
    p = run("--plant", PLANTS / "francis_medium_head.toml", "--input", inp, "--out", out)
    assert p.returncode == 2 and "more than 1000000" in p.stderr and "larger --period" in p.stderr, p.stderr
    assert not out.exists()
    inp.write_text("t,gate_cmd\n0,0.5\n10,0.5\n", encoding="utf-8")
    p = run("--plant", PLANTS / "francis_medium_head.toml", "--input", inp, "--out", out, "--period", "1e-9")
    assert p.returncode == 2 and not out.exists(), p.stderr
