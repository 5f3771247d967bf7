"""The checks of ``make test-mcu`` (scripts/mcu.py) catch what they are for.

Each check is fed a build that breaks its rule: a fixed-point M0 kernel with
the 64x64 multiply helper, a "fixed-point" kernel that does one double
operation, a float32 M4F kernel with a double constant, a kernel file with
a new MISRA Required finding.  Needs the Arm cross compiler (and cppcheck
for the MISRA test): skipped with the reason when they are absent (``make
mcu-sysdeps`` installs them; ``make test-mcu`` always runs the real checks).
"""

from __future__ import annotations

import importlib.util
import shutil
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def _load_mcu():
    spec = importlib.util.spec_from_file_location("mcu_driver", ROOT / "scripts" / "mcu.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


mcu = _load_mcu()
needs_cross = pytest.mark.skipif(bool(mcu.missing_tools(("arm-none-eabi-gcc", "arm-none-eabi-nm"))),
                                 reason="no arm-none-eabi toolchain (make mcu-sysdeps)")
needs_cppcheck = pytest.mark.skipif(shutil.which("cppcheck") is None,
                                    reason="no cppcheck (make mcu-sysdeps)")


def _object(tmp: Path, core: str, name: str, source: str, defs=()) -> Path:
    src = tmp / f"{name}.c"
    src.write_text(source)
    out = tmp / f"{name}.o"
    mcu._checked(["arm-none-eabi-gcc", *mcu.CORES[core]["cflags"], *mcu.CFLAGS, *defs,
                  f"-I{mcu.CDIR}", "-c", src, "-o", out])
    return out


def _image(core: str, arith: str, kernel: Path):
    return mcu.runner_image(core, arith, "positional", kernel=kernel)


@needs_cross
def test_the_shipped_builds_link_clean():
    for core, arith in (("m0", "fixed"), ("m4f", "fixed"), ("m4f", "float32")):
        elf, objs = mcu.runner_image(core, arith, "positional")
        assert mcu.link_violations(core, arith, elf, objs) == [], (core, arith)


@needs_cross
def test_lmul_in_the_m0_fixed_build_is_caught():
    elf, objs = mcu.runner_image("m0", "fixed", "positional", kernel_defs=["-DGPID_MUL32_HALVES=0"])
    bad = mcu.link_violations("m0", "fixed", elf, objs)
    assert any("__aeabi_lmul" in b for b in bad), bad


@needs_cross
def test_a_double_in_the_fixed_build_is_caught(tmp_path):
    src = (mcu.CDIR / "governor_pid_q.c").read_text()
    src = src.replace("int32_t gpid_sat32(int64_t x)\n{",
                      "int32_t gpid_sat32(int64_t x)\n{\n    volatile double f = (double)x * 0.5;\n"
                      "    x = (int64_t)(f + f);", 1)
    assert "volatile double" in src
    src = src.replace('#include "governor_pid.h"', f'#include "{mcu.CDIR / "governor_pid.h"}"')
    kernel = _object(tmp_path, "m0", "governor_pid_q", src)
    elf, objs = _image("m0", "fixed", kernel)
    bad = mcu.link_violations("m0", "fixed", elf, objs)
    assert any("__aeabi_d" in b for b in bad), bad


@needs_cross
def test_a_double_in_the_float32_m4f_build_is_caught(tmp_path):
    src = (mcu.CDIR / "governor_pid_f32.c").read_text()
    src = src.replace("*kd = (kp * td) / period;", "*kd = (float)(((double)kp * (double)td) / (double)period);", 1)
    assert "(double)kp" in src
    kernel = _object(tmp_path, "m4f", "governor_pid_f32", src)
    elf, objs = _image("m4f", "float32", kernel)
    bad = mcu.link_violations("m4f", "float32", elf, objs)
    assert any("double helper __aeabi_d" in b for b in bad), bad


@needs_cppcheck
def test_a_new_required_misra_finding_is_caught(tmp_path):
    src = (mcu.CDIR / "governor_pid_q.c").read_text()
    src = src.replace("    if (v > hi) {\n        v = hi;\n    }", "    if (v > hi) v = hi;", 1)   # 15.6
    assert "if (v > hi) v = hi;" in src
    bad = tmp_path / "governor_pid_q.c"
    bad.write_text(src)
    (tmp_path / "governor_pid.h").write_text((mcu.CDIR / "governor_pid.h").read_text())
    rules = {rule for _f, _line, rule in mcu.misra_required(mcu.misra_findings([bad]))}
    assert "15.6" in rules
