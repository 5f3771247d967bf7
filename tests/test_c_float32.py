"""The float32 build of the C firmware (GFW_FLOAT32, gfw_platform.h's gfw_real_t = float): it builds
with no double operation, its platform self-test and record layouts hold, its parameter defaults are
the table's float32 values bit for bit, its binary64 -> binary32 conversion (integer operations only)
rounds as numpy (IEEE) does over many patterns, and its PID integrator does not lose the small
increments a naive float integrator loses (PORTING.md, "The float32 build").
The closed loop of the float build: tests/test_core_c_float32.py."""
from __future__ import annotations

import ctypes as C
import shutil
import struct
import subprocess

import numpy as np
import pytest

from governor_fw.core_c import library
from governor_fw.core_c import records as R
from governor_fw.params import table as T

FLOAT_WARNINGS = ("-Wall", "-Wextra", "-Wconversion", "-Wshadow", "-Wdouble-promotion", "-Wfloat-conversion",
                  "-pedantic", "-Werror")


@pytest.fixture(scope="module")
def f32():
    lib, _size = library.load(c_build="float32")     # also the platform self-test and the layout check
    return lib


@pytest.fixture(scope="module")
def f64():
    return library.load()[0]


def test_every_source_builds_as_float32_without_a_double_operation():
    cc = shutil.which("cc")
    assert cc, "no C compiler"
    for src in library.sources():
        res = subprocess.run([cc, "-std=c99", "-O2", "-ffp-contract=off", "-DGFW_FLOAT32", *FLOAT_WARNINGS,
                              f"-I{library.C_DIR}", "-fsyntax-only", str(src)], capture_output=True, text=True)
        assert res.returncode == 0, f"{src.name}:\n{res.stderr}"


def test_the_float_build_is_its_own_cached_library_with_float_records(f32, f64):
    assert "libgfw-float32-" in f32._name and "libgfw-double-" in f64._name
    assert R.for_build("float32").REAL is C.c_float and R.for_build("double").REAL is C.c_double
    assert f32.gfw_platform_check() == 0
    with pytest.raises(ValueError, match="unknown C build"):
        library.build(c_build="float64")


def test_the_float_build_defaults_are_the_tables_float32_values(f32):
    params = R.for_build("float32").Params()
    assert f32.gfw_params_defaults(C.byref(params)) == 0
    for i, d in enumerate(T.PARAMS):
        want = np.float32(d.default)
        assert struct.pack("<f", params.value[i]) == struct.pack("<f", want), d.name


def _patterns(n: int = 60000) -> np.ndarray:
    rng = np.random.default_rng(12)
    rand = rng.integers(0, 2 ** 64, size=n, dtype=np.uint64)
    # the binary32 range and its edges: exponents 860..1160 with random, half-way and near-half fractions
    ex = rng.integers(860, 1160, size=n, dtype=np.uint64)
    frac = rng.integers(0, 2 ** 52, size=n, dtype=np.uint64)
    tie = (frac & ~np.uint64((1 << 29) - 1)) | np.uint64(1 << 28)        # exactly half a float ulp
    near = tie + rng.integers(-2, 3, size=n).astype(np.int64).astype(np.uint64)
    sign = rng.integers(0, 2, size=n, dtype=np.uint64) << np.uint64(63)
    edges = [0, 1 << 63, 0x7FF0000000000000, 0xFFF0000000000000, 0x7FF8000000000000, 0x7FF0000000000001,
             0xFFF8000000000123, 1, 0x000FFFFFFFFFFFFF, 0x47EFFFFFE0000000, 0x47EFFFFFDFFFFFFF,
             0x47EFFFFFF0000000, 0x3810000000000000, 0x380FFFFFF0000000, 0x36A0000000000000,
             0x3690000000000000, 0x3690000000000001, 0x369FFFFFFFFFFFFF, 0x3FE0000000000000]
    parts = [rand, sign | (ex << np.uint64(52)) | frac, sign | (ex << np.uint64(52)) | tie,
             sign | (ex << np.uint64(52)) | (near & np.uint64((1 << 52) - 1)), np.array(edges, dtype=np.uint64)]
    return np.concatenate(parts)


def test_binary64_to_float32_rounds_as_ieee_bit_for_bit(f32):
    bits = _patterns()
    with np.errstate(over="ignore", invalid="ignore"):
        want = bits.view(np.float64).astype(np.float32)
    conv = f32.gfw_real_from_binary64
    for b, w in zip(bits.tolist(), want):
        got = np.float32(conv(b))
        if np.isnan(w):
            assert np.isnan(got) and np.signbit(got) == np.signbit(w), hex(b)
        else:
            assert got.view(np.uint32) == w.view(np.uint32), (hex(b), got, w)


def test_binary64_in_the_double_build_is_that_double(f64):
    bits = _patterns(5000)
    for b, w in zip(bits.tolist(), bits.view(np.float64)):
        got = f64.gfw_real_from_binary64(b)
        assert (np.isnan(got) and np.isnan(w)) or struct.pack("<d", got) == struct.pack("<d", w), hex(b)


def _pos_kernel(lib, real, suffix=""):
    """A positional kernel of ``lib`` (init, track, step) with arguments of type ``real``."""
    init, track, step = (getattr(lib, f"gpid_pos{suffix}_{n}") for n in ("init", "track", "step"))
    init.restype, init.argtypes = C.c_int32, [C.c_void_p] + [real] * 7
    track.restype, track.argtypes = None, [C.c_void_p, real]
    step.restype, step.argtypes = real, [C.c_void_p, real]
    s = (C.c_uint64 * 64)()
    # Kp = 1, T_I = 10 s, no D, T = 20 ms, output 0..1, no slew limit: KI = Kp T / (2 T_I) = 1e-3
    assert init(s, 1.0, 10.0, 0.0, 0.02, 0.0, 1.0, float("inf")) == 0
    track(s, 0.5)
    return lambda e: step(s, e)


# (error, whether the naive float integrator is off by more than 10 % there: the cases)
@pytest.mark.parametrize("error, naive_wrong", [(3e-6, True), (1e-5, True), (-2e-6, True), (4e-4, False)])
def test_the_float_integrator_near_half_integrates_small_errors_like_the_double(f32, f64, error, naive_wrong):
    steps = 5000
    rises = {}
    for name, lib, real, suffix in (("double", f64, C.c_double, ""), ("float32", f32, C.c_float, ""),
                                    ("naive", f32, C.c_float, "_f")):
        step = _pos_kernel(lib, real, suffix)
        first = step(error)
        last = first
        for _ in range(steps):
            last = step(error)
        rises[name] = last - first
    want = rises["double"]                       # 2 KI e per step: 5000 x 2e-3 x error
    assert want == pytest.approx(2e-3 * error * steps, rel=1e-9)
    # float32 with the compensated sum: within a few float ulps at 0.5 (6e-8 pu) of the double
    assert abs(rises["float32"] - want) <= 2 * 2.0 ** -24, rises
    # the naive copy (governor_pid_f32.c, pid_float32.py) drops or rounds the same increments
    assert (abs(rises["naive"] - want) > 0.1 * abs(want)) == naive_wrong, rises


def _ramp(lib, real, rate, initial):
    """gfw_ramp_init / gfw_ramp_step of ``lib`` (gfw_signal.h), T = 20 ms, the same rate up and down."""
    cfg = (real * 4)(rate, rate, 0.02, initial)             # gfw_ramp_config_t: rate_up, rate_down, period, initial
    s = (C.c_uint64 * 8)()
    lib.gfw_ramp_init.restype, lib.gfw_ramp_init.argtypes = C.c_int32, [C.c_void_p, C.c_void_p, C.c_void_p]
    lib.gfw_ramp_step.restype, lib.gfw_ramp_step.argtypes = real, [C.c_void_p, real]
    assert lib.gfw_ramp_init(s, cfg, None) == 0
    return lambda target: lib.gfw_ramp_step(s, target)


@pytest.mark.parametrize("rate", [1e-5, -3e-5, 1e-3])
def test_a_slow_float_ramp_keeps_its_rate(f32, f64, rate):
    # 2e-7 pu per 20 ms step at 0.5 pu is 3.4 float ulps: a plain float sum rounds it to 3 (0.89 x the rate)
    steps = 10000
    target = 0.5 + (1.0 if rate > 0 else -1.0) * 0.4
    rises = {}
    for name, lib, real in (("double", f64, C.c_double), ("float32", f32, C.c_float)):
        step = _ramp(lib, real, abs(rate), 0.5)
        last = 0.5
        for _ in range(steps):
            last = step(target)
        rises[name] = last - 0.5
    assert rises["double"] == pytest.approx(rate * 0.02 * steps, rel=1e-9)
    assert abs(rises["float32"] - rises["double"]) <= 2 * 2.0 ** -24, rises
