"""The golden vectors as C arrays and the bare-metal runner, checked on the host.

The C headers (tests/golden/c/) must be exactly what ``make golden`` makes of
the checked-in JSON; the runner that ``make test-mcu`` cross-compiles for the
Cortex-M cores (governor_fw/c/mcu/golden_runner.c) is built here with the
host compiler on every (build, form) and must pass, and must fail on a
single flipped bit.  The offline fixed-point configuration tool prints a
const that a port compiles and initialises a kernel with.
"""

from __future__ import annotations

import shutil
import subprocess
from pathlib import Path

import pytest

from tests.golden import c_vectors
from tests.golden import generate as g
from tests.golden import qconfig
from tests.support.c_build import coverage_flags, output_dir

ROOT = Path(__file__).resolve().parents[1]
CDIR = ROOT / "governor_fw" / "c"
MCU = CDIR / "mcu"
KERNEL = {"double": "governor_pid.c", "float32": "governor_pid_f32.c", "fixed": "governor_pid_q.c"}
CFLAGS = ["-std=c99", "-O2", "-ffp-contract=off", "-Wall", "-Wextra", "-Werror"]


def _cc() -> str:
    cc = shutil.which("cc")
    assert cc, "no C compiler 'cc' on PATH (make sysdeps installs gcc)"
    return cc


def _build_runner(tmp: Path, form: str, arith: str, vectors_dir: Path) -> Path:
    exe = output_dir(tmp, f"runner_{form}_{arith}") / f"runner_{form}_{arith}"
    res = subprocess.run([_cc(), *CFLAGS, *coverage_flags(), f"-I{CDIR}", f"-I{MCU}", f"-I{vectors_dir}",
                          f'-DGV_HEADER="pid_{form}_{arith}.h"', str(MCU / "golden_runner.c"),
                          str(MCU / "host_platform.c"), str(CDIR / KERNEL[arith]), "-o", str(exe)],
                         capture_output=True, text=True)
    assert res.returncode == 0, res.stderr
    return exe


@pytest.mark.parametrize("arith", g.ARITHS)
@pytest.mark.parametrize("form", g.FORMS)
def test_checked_in_c_arrays_match_the_json(form, arith):
    doc = g.load(form, arith)
    path = g.HERE / c_vectors.header_name(form, arith)
    assert path.read_text() == c_vectors.header_text(doc), \
        f"{path} is out of date with {g.file_name(form, arith)}: run `make golden`"


@pytest.mark.parametrize("arith", g.ARITHS)
@pytest.mark.parametrize("form", g.FORMS)
def test_runner_passes_on_the_host(tmp_path, form, arith):
    exe = _build_runner(tmp_path, form, arith, g.HERE / "c")
    res = subprocess.run([str(exe)], capture_output=True, text=True)
    n_ops = sum(len(c["ops"]) for c in g.load(form, arith)["cases"])
    assert res.returncode == 0, res.stdout
    assert res.stdout.strip().endswith(f"PASS {form}/{arith} {n_ops} ops, 0 mismatches")


@pytest.mark.parametrize("arith", g.ARITHS)
def test_runner_fails_on_one_flipped_bit(tmp_path, arith):
    """The runner really compares: one expected state word one LSB off is a mismatch."""
    form = "positional"
    text = (g.HERE / c_vectors.header_name(form, arith)).read_text()
    lines = text.splitlines()
    i = next(i for i, ln in enumerate(lines) if ln.startswith("    {GV_STEP") and "u, {0x" in ln
             and i > len(lines) // 2)
    head, _, last = lines[i].rpartition(", ")           # ... {state0, state1}},
    word = last.rstrip("},")
    digits = word[2:].rstrip("ul")
    flipped = "0x%0*x" % (len(digits), int(digits, 16) ^ 1) + word[2 + len(digits):]
    lines[i] = f"{head}, {flipped}}}}},"
    (tmp_path / f"pid_{form}_{arith}.h").write_text("\n".join(lines) + "\n")
    exe = _build_runner(tmp_path, form, arith, tmp_path)
    res = subprocess.run([str(exe)], capture_output=True, text=True)
    assert res.returncode == 1
    assert "MISMATCH" in res.stdout and "integral" in res.stdout
    assert res.stdout.strip().splitlines()[-1].startswith(f"FAIL {form}/{arith}")


def test_qconfig_prints_a_const_a_port_compiles(tmp_path, capsys):
    assert qconfig.main(["--form", "pseudo", "--kp", "2", "--ti", "5", "--td", "0.5",
                         "--period", "0.02", "--out-min", "0", "--out-max", "1",
                         "--rate-max", "0.1", "--follow-band", "0.05", "--name", "gov_pid"]) == 0
    const = capsys.readouterr().out
    src = tmp_path / "port.c"
    src.write_text('#include <stdio.h>\n#include "governor_pid.h"\n' + const + """
int main(void)
{
    gpid_pse_q_t k;
    int32_t rc = gpid_pse_q_init(&k, &gov_pid);
    int32_t u = gpid_pse_q_step(&k, 1 << 24, 1 << 28);
    printf("%d %d %d %d\\n", (int)rc, (int)k.y0.core.dmax, (int)k.follow_band, (int)u);
    return rc;
}
""")
    exe = output_dir(tmp_path, "port") / "port"
    res = subprocess.run([_cc(), *CFLAGS, *coverage_flags(), f"-I{CDIR}", str(src), str(CDIR / "governor_pid_q.c"),
                          "-o", str(exe)], capture_output=True, text=True)
    assert res.returncode == 0, res.stderr
    out = subprocess.run([str(exe)], capture_output=True, text=True).stdout.split()
    k = g.make_kernel("pseudo", "fixed", dict(kp=2.0, ti=5.0, td=0.5, period=0.02, out_min=0.0,
                                              out_max=1.0, rate_max=0.1, follow_band=0.05))
    want = k.step(1 << 24, 1 << 28)
    assert out == ["0", str(k.dmax), str(k.follow_band), str(want)]


def test_qconfig_names_the_bad_parameter(capsys):
    with pytest.raises(SystemExit):
        qconfig.main(["--form", "positional", "--kp", "2", "--ti", "0", "--td", "0.5",
                      "--period", "0.02"])
    assert "ti must be > 0" in capsys.readouterr().err
