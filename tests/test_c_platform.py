"""The build rules bit-exactness needs (governor_fw/c/gfw_platform.{h,c}, PORTING.md "Build rules"):
the self-test gfw_platform_check() passes in the check's build (tests/support/c_build.py flags),
names the contraction when the library is built with -ffp-contract=fast and FMA instructions,
names the NaN checks and the flushed subnormals of a -ffast-math build the guards cannot see, and
the #error guards of gfw_platform.h stop the builds the compiler can tell are wrong."""
from __future__ import annotations

import ctypes as C
import platform
import subprocess
import sys
from pathlib import Path

import pytest

from governor_fw.core_c import library
from tests.support.c_build import C_DIR, CFLAGS, STRICT_WARNINGS, build_shared, compile_shared

OK, BINARY64, EVAL_METHOD, CONTRACTION, NAN, SUBNORMAL, ROUNDING = 0, 1, 2, 4, 8, 16, 32
NAMES = {BINARY64: "binary64", EVAL_METHOD: "eval_method", CONTRACTION: "contraction", NAN: "nan",
         SUBNORMAL: "subnormal", ROUNDING: "rounding"}


def _bind(lib: C.CDLL) -> C.CDLL:
    lib.gfw_platform_check.restype = C.c_uint32
    lib.gfw_platform_check.argtypes = []
    lib.gfw_platform_rule_name.restype = C.c_char_p
    lib.gfw_platform_rule_name.argtypes = [C.c_uint32]
    return lib


def _check_in_own_process(lib: Path) -> int:
    """gfw_platform_check() of the library ``lib`` loaded by a fresh interpreter, never by this
    one: a library linked with -ffast-math brings gcc's crtfastmath.o, which sets flush-to-zero for
    the whole process that loads it (every later test of this worker would see it)."""
    code = ("import ctypes, sys; lib = ctypes.CDLL(sys.argv[1]); "
            "lib.gfw_platform_check.restype = ctypes.c_uint32; print(lib.gfw_platform_check())")
    res = subprocess.run([sys.executable, "-c", code, str(lib)], capture_output=True, text=True, check=True)
    return int(res.stdout)


def _subnormals_survive() -> bool:
    tiny = 2.2250738585072014e-308        # the smallest normal double; / 4 is subnormal
    return tiny / 4.0 > 0.0


def _fma_flags() -> tuple[str, ...]:
    """The flags that make the compiler fuse a * b + c on this host's CPU, or skip."""
    machine = platform.machine()
    if machine in ("aarch64", "arm64"):
        return ("-ffp-contract=fast",)            # every AArch64 core has fused multiply-add
    if machine in ("x86_64", "AMD64"):
        flags = Path("/proc/cpuinfo").read_text().split() if Path("/proc/cpuinfo").exists() else []
        if "fma" not in flags:
            pytest.skip("this x86-64 CPU has no FMA instructions (no 'fma' in /proc/cpuinfo): "
                        "a contracted build cannot run here")
        return ("-ffp-contract=fast", "-mfma")
    pytest.skip(f"no known FMA flags for {machine}")


def test_the_check_passes_in_the_check_build(tmp_path):
    lib = _bind(build_shared(tmp_path, ["gfw_platform.c"], "gfw_platform", extra=STRICT_WARNINGS))
    assert lib.gfw_platform_check() == OK
    for bit, name in NAMES.items():
        assert lib.gfw_platform_rule_name(bit).decode() == name
    assert lib.gfw_platform_rule_name(0) == b"" and lib.gfw_platform_rule_name(CONTRACTION | NAN) == b""


def test_a_contracting_build_fails_the_check(tmp_path):
    """-ffp-contract=fast with FMA instructions: no macro tells (gcc defines __FP_FAST_FMA with
    -mfma whether contraction is on or off), so only the self-test sees it."""
    flags = _fma_flags()
    lib = _bind(build_shared(tmp_path, ["gfw_platform.c"], "gfw_platform_fma", extra=flags))
    assert lib.gfw_platform_check() == CONTRACTION
    # the ctypes core's load (governor-fw run --core c) refuses such a library, naming the rule
    with pytest.raises(library.CoreBuildError, match=r"gfw_platform_check: contraction;"):
        library.load(Path(lib._name))
    # the same FMA instructions without contraction are fine: -mfma alone is no build error
    off = _bind(build_shared(tmp_path, ["gfw_platform.c"], "gfw_platform_fma_off",
                             extra=(*flags[1:], "-ffp-contract=off")))
    assert off.gfw_platform_check() == OK


def test_a_fast_math_build_the_guards_cannot_see_fails_the_check(tmp_path):
    """-ffast-math with its announcing macros removed (a compiler that does not say so): the NaN
    checks are folded away and the subnormals flush (crtfastmath.o sets FTZ/DAZ at load)."""
    lib = compile_shared(tmp_path, ["gfw_platform.c"], "gfw_platform_fast",
                         extra=("-ffast-math", "-U__FAST_MATH__", "-U__FINITE_MATH_ONLY__"))
    bits = _check_in_own_process(lib)
    assert bits & NAN, bits
    assert _subnormals_survive(), "the fast-math library leaked flush-to-zero into this process"
    if platform.machine() in ("x86_64", "AMD64"):
        assert bits & SUBNORMAL, bits          # gcc links crtfastmath.o into x86 -ffast-math builds


@pytest.mark.parametrize("flags, guard", [
    (("-ffast-math",), "-ffast-math breaks bit-exactness"),
    (("-ffinite-math-only",), "-ffinite-math-only removes the NaN"),
    (("-Ofast",), "-ffast-math breaks bit-exactness"),
])
def test_the_guards_refuse_what_the_compiler_announces(tmp_path, flags, guard):
    """Every gfw_* file includes gfw_platform.h through gfw_types.h: a room built with fast math
    does not compile, naming the rule."""
    res = subprocess.run(["cc", *CFLAGS, *flags, f"-I{C_DIR}", str(C_DIR / "gfw_watchdog.c"),
                          "-o", str(tmp_path / "libw.so")], capture_output=True, text=True)
    assert res.returncode != 0 and guard in res.stderr, res.stderr


def test_the_guard_refuses_excess_precision(tmp_path):
    if platform.machine() not in ("x86_64", "AMD64"):
        pytest.skip("-mfpmath=387 is an x86 option")
    res = subprocess.run(["cc", *CFLAGS, "-mfpmath=387", f"-I{C_DIR}", str(C_DIR / "gfw_watchdog.c"),
                          "-o", str(tmp_path / "libw.so")], capture_output=True, text=True)
    assert res.returncode != 0 and "FLT_EVAL_METHOD == 0" in res.stderr, res.stderr
