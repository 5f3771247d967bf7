"""The C firmware (governor_fw/c/) as a shared library for the ctypes core: built from the sources
with the system C compiler and the flags bit-exactness with the Python reference needs, cached by
the hash of the sources, flags and compiler, and loaded with every function's signature declared.

The flags are the port's build rules (PORTING.md): no FMA contraction, no fast-math, warnings as
errors. tests/support/c_build.py takes them from here, so the tests and the user path build alike.
"""
from __future__ import annotations

import ctypes as C
import functools
import hashlib
import os
import shutil
import subprocess
import tempfile
from ctypes import POINTER, c_bool, c_char_p, c_int32, c_int64, c_uint8, c_uint32, c_uint64, c_void_p
from pathlib import Path
from typing import Callable

from governor_fw.core_c import records as R

C_DIR = Path(__file__).resolve().parents[1] / "c"
CFLAGS = ("-std=c99", "-O2", "-ffp-contract=off", "-Wall", "-Werror", "-shared", "-fPIC")
CACHE_ENV = "GOVERNOR_FW_C_CACHE"   # where built libraries are kept (default ~/.cache/governor-fw)
# a coverage run (scripts/c_coverage.py, make coverage-c): every build gets --coverage and goes to
# $GFW_C_COVERAGE/core, where gcov's notes stay beside the counts each process writes at its exit
COVERAGE_ENV = "GFW_C_COVERAGE"
# the arithmetic builds of the firmware (gfw_platform.h's gfw_real_t) and their compiler flags:
# double, bit-identical with the Python reference (the default), and float32 (IEEE binary32, for
# single-precision FPUs: PORTING.md, "The float32 build"); records.BUILDS has the same names
BUILDS = {"double": (), "float32": ("-DGFW_FLOAT32",)}
DEFAULT_BUILD = "double"


class CoreBuildError(RuntimeError):
    """The C sources do not build (the compiler's message), or no compiler."""


def sources() -> list[Path]:
    """Every C file of the firmware: the rooms, the kernels, the generated codec."""
    return sorted(C_DIR.glob("*.c")) + sorted((C_DIR / "gen").glob("*.c"))


def _cache_dir() -> Path:
    d = os.environ.get(CACHE_ENV)
    return Path(d) if d else Path.home() / ".cache" / "governor-fw"


@functools.cache
def compiler_version(cc: str) -> bytes:
    """What ``cc --version`` prints: part of every build's cache key (this one's, the tests')."""
    return subprocess.run([cc, "--version"], capture_output=True).stdout


def keep_built(out: Path, make: Callable[[Path], None]) -> Path:
    """``out`` as it is, or when it is not there yet made by ``make(tmp)`` into a temporary file
    beside it and renamed into place: atomic, so two processes building at once both get a whole
    file. What ``make`` raises propagates, and leaves nothing behind."""
    if out.is_file():
        return out
    out.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{out.stem}-", suffix=out.suffix, dir=out.parent)
    os.close(fd)
    try:
        make(Path(tmp))
        os.replace(tmp, out)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)
    return out


def _digest(cc: str, flags: tuple[str, ...]) -> str:
    h = hashlib.sha256()
    h.update(compiler_version(cc))
    h.update(" ".join(flags).encode())
    for p in sources() + sorted(C_DIR.glob("*.h")) + sorted((C_DIR / "gen").glob("*.h")):
        h.update(p.name.encode())
        h.update(p.read_bytes())
    return h.hexdigest()[:16]


def build_flags(c_build: str = DEFAULT_BUILD) -> tuple[str, ...]:
    """The compiler flags of build ``c_build`` (a name of BUILDS); ValueError for another name."""
    if c_build not in BUILDS:
        raise ValueError(f"unknown C build {c_build!r} (known: {', '.join(BUILDS)})")
    return BUILDS[c_build]


def build(flags: tuple[str, ...] = (), out_dir: Path | None = None, c_build: str = DEFAULT_BUILD) -> Path:
    """The shared library of the whole firmware in build ``c_build`` (built when the cache has none for
    these sources, build and flags: the cache key and the file name hold both); ``flags`` are added to
    CFLAGS. In a coverage run ($GFW_C_COVERAGE set) --coverage too, and the library goes under that
    directory. CoreBuildError with the compiler's output."""
    cc = shutil.which("cc")
    if cc is None:
        raise CoreBuildError("--core c: no C compiler 'cc' on PATH (install gcc: make sysdeps)")
    allflags = CFLAGS + build_flags(c_build) + tuple(flags)
    out_dir = Path(out_dir) if out_dir is not None else _cache_dir()
    if os.environ.get(COVERAGE_ENV):
        allflags += ("--coverage",)
        out_dir = Path(os.environ[COVERAGE_ENV]) / "core"
    def compile_into(tmp: Path) -> None:
        res = subprocess.run([cc, *allflags, f"-I{C_DIR}", *map(str, sources()), "-o", str(tmp), "-lm"],
                             capture_output=True, text=True)
        if res.returncode != 0:
            raise CoreBuildError(f"--core c: the C firmware does not build:\n{res.stderr}")

    # atomic: two runs building at once both load a whole library
    return keep_built(out_dir / f"libgfw-{c_build}-{_digest(cc, allflags)}.so", compile_into)


_APP = c_void_p


def signatures(rec=R) -> dict:
    """Every function's (result, arguments) with the records ``rec`` of one build (records.for_build)."""
    real = rec.REAL
    return {
        "gfw_app_layout": (c_uint32, [POINTER(c_uint32), c_uint32]),
        "gfw_app_load_params": (c_int32, [POINTER(rec.Params), POINTER(rec.Hal), POINTER(c_uint8), c_uint32]),
        "gfw_app_init": (c_int32, [_APP, POINTER(rec.AppCfg), POINTER(rec.Hal), POINTER(rec.Params), POINTER(rec.AppError)]),
        "gfw_app_error_text": (None, [POINTER(rec.AppError), c_char_p, c_uint32]),
        "gfw_app_boot": (None, [_APP]),
        "gfw_app_shutdown": (None, [_APP]),
        "gfw_app_stop": (None, [_APP]),
        "gfw_app_cycle": (None, [_APP, c_int64, c_int64]),
        "gfw_app_rx": (c_uint32, [_APP, c_uint32, POINTER(c_uint8), c_uint8]),
        "gfw_app_own_rx": (None, [_APP, c_uint32, POINTER(c_uint8), c_uint8]),
        "gfw_app_watchdog_timer": (None, [_APP]),
        "gfw_app_post": (c_bool, [_APP, c_int32, real]),
        "gfw_app_set_params": (c_int32, [_APP, POINTER(real), POINTER(c_int32)]),
        "gfw_app_set_store_faults": (None, [_APP, c_uint32]),
        "gfw_app_take_store_reset": (c_bool, [_APP]),
        "gfw_app_status": (None, [_APP, POINTER(rec.AppStatus)]),
        "gfw_app_snapshot": (POINTER(rec.AppSnapshot), [_APP]),
        "gfw_app_law_inputs": (POINTER(rec.LawInputs), [_APP]),
        "gfw_app_law_outputs": (POINTER(rec.LawOutputs), [_APP]),
        "gfw_app_selftune": (POINTER(rec.Selftune), [_APP]),
        "gfw_params_defaults": (c_int32, [POINTER(rec.Params)]),
        "gfw_real_from_binary64": (real, [c_uint64]),
        "gfw_config_field_name": (c_char_p, [c_int32]),
        "gfw_platform_check": (c_uint32, []),
        "gfw_platform_rule_name": (c_char_p, [c_uint32]),
    }


_SIGNATURES = signatures()


def declare(lib: C.CDLL, names=_SIGNATURES, rec=R) -> C.CDLL:
    """The signatures of ``names`` (default: every function) on ``lib`` with the records ``rec`` of its
    build (default: double): the ctypes core's and the tests' one list."""
    sigs = _SIGNATURES if rec is R else signatures(rec)
    for name in names:
        res, args = sigs[name]
        fn = getattr(lib, name)
        fn.restype = res
        fn.argtypes = args
    return lib


def check_platform(lib: C.CDLL) -> None:
    """The build rules' self-test of the loaded library (gfw_platform_check, PORTING.md "Build
    rules"): CoreBuildError naming each rule the build or this CPU breaks (a contracted
    multiply-add, flushed subnormals...), which would make the C application's bits differ."""
    bad = declare(lib, ("gfw_platform_check", "gfw_platform_rule_name")).gfw_platform_check()
    if bad:
        rules = [lib.gfw_platform_rule_name(1 << i).decode() for i in range(32) if bad & (1 << i)]
        raise CoreBuildError(f"--core c: the C firmware's build breaks the build rules bit-exactness needs "
                             f"(gfw_platform_check: {', '.join(rules)}; PORTING.md, \"Build rules\")")


def load(path: Path | None = None, c_build: str = DEFAULT_BUILD) -> tuple[C.CDLL, int]:
    """(the library of build ``c_build`` with its signatures declared, sizeof(gfw_app_t)); builds it
    when ``path`` is None. CoreBuildError when its self-test fails (check_platform); ValueError when a
    record's ctypes mirror does not match the library (records.check_layout)."""
    rec = R.for_build(c_build)
    lib = C.CDLL(str(path if path is not None else build(c_build=c_build)))
    check_platform(lib)      # first: a library of the platform check alone is refused by its rule
    return declare(lib, rec=rec), R.check_layout(lib, rec)
