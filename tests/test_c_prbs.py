"""gfw_prbs.c (governor_fw/c) against the M-sequence generator of governor_fw/control/prbs.py.

The C is built as a port would be built for the check (tests/support/c_build.py, strict warnings)
and driven through ctypes beside the Python: every register length, random clocks, amplitudes
and seeds, step by step, every field of the record equal (doubles bit for bit); resets, copies
and the wrap of the bit counter; a refused init names the same argument as the Python
ValueError and writes nothing."""
from __future__ import annotations

import ctypes as C
import math
import random

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from governor_fw.control import prbs as PR
from tests.support.c_init import python_error
from tests.support.c_tune_records import Prbs, assert_prbs, same


@pytest.fixture(scope="module")
def lib(tmp_path_factory):
    from tests.support.c_tune_records import build_tune
    return build_tune(tmp_path_factory.mktemp("gfw_prbs"), rooms=("prbs",))


def _c_init(lib, rec, n, clock, amp, seed):
    bad = C.c_int(-1)
    rc = lib.gfw_prbs_init(C.byref(rec), n, clock, amp, seed, C.byref(bad))
    return rc, lib.gfw_prbs_field_name(bad.value).decode()


def test_construct_is_a_fresh_python_record(lib):
    c = Prbs()
    C.memset(C.byref(c), 0xA5, C.sizeof(c))
    lib.gfw_prbs_construct(C.byref(c))
    assert_prbs(PR.PrbsState(), c, "construct")


def test_period_bits(lib):
    for n in range(0, 32):
        assert lib.gfw_prbs_period_bits(n) == PR.prbs_period_bits(n)


@pytest.mark.parametrize("n", range(PR.REGISTER_MIN, PR.REGISTER_MAX + 1))
def test_every_register_length_bit_identical(lib, n):
    """Tap mask and sequence of each length: random clock, amplitude and seed, then a reset and
    a copy in mid-sequence; small registers run through two whole periods."""
    rng = random.Random(n)
    clock = rng.choice((1, 1, 2, 3, 7))
    amp = rng.choice((0.02, 0.0, 1e308, 0.1 * rng.random()))
    seed = rng.randint(1, (1 << n) - 1)
    py, c = PR.PrbsState(), Prbs()
    PR.prbs_init(py, n, clock, amp, seed)
    assert _c_init(lib, c, n, clock, amp, seed) == (0, "")
    assert_prbs(py, c, "init")
    steps = min(2 * clock * PR.prbs_period_bits(n), 6000)
    ones = 0
    for k in range(steps):
        v = PR.prbs_step(py)
        vc = lib.gfw_prbs_step(C.byref(c))
        assert same(v, vc), f"step {k}: {v!r} != C {vc!r}"
        assert_prbs(py, c, f"n={n} step {k}")
        ones += v > 0
        if k == steps // 3:
            PR.prbs_reset(py)
            lib.gfw_prbs_reset(C.byref(c))
            assert_prbs(py, c, "reset")
    if amp > 0.0:
        assert 0 < ones < steps
    dst_py, dst_c = PR.PrbsState(), Prbs()
    lib.gfw_prbs_construct(C.byref(dst_c))
    PR.prbs_copy(dst_py, py)
    lib.gfw_prbs_copy(C.byref(dst_c), C.byref(c))
    assert_prbs(dst_py, dst_c, "copy")
    for k in range(50):
        assert same(PR.prbs_step(dst_py), lib.gfw_prbs_step(C.byref(dst_c)))
        assert_prbs(dst_py, dst_c, f"after copy {k}")


def test_whole_period_statistics(lib):
    """One period of the 7-bit sequence from the C: 2^(n-1) ones, 2^(n-1) - 1 zeros."""
    c = Prbs()
    assert _c_init(lib, c, 7, 1, 1.0, 1) == (0, "")
    out = [lib.gfw_prbs_step(C.byref(c)) for _ in range(127)]
    assert out.count(1.0) == 64 and out.count(-1.0) == 63
    assert c.reg == 1 and c.bits == 127


def test_bit_counter_wraps_at_32_bits(lib):
    py, c = PR.PrbsState(), Prbs()
    PR.prbs_init(py, 5, 2, 0.5, 3)
    _c_init(lib, c, 5, 2, 0.5, 3)
    py.bits = c.bits = 0xFFFFFFFE
    for k in range(6):
        PR.prbs_step(py)
        lib.gfw_prbs_step(C.byref(c))
        assert_prbs(py, c, f"wrap {k}")
    assert py.bits == 1


_ints = st.one_of(st.integers(-3, 20), st.sampled_from((0, 1, 2, 65535, 65536, 2 ** 31 - 1, -2 ** 31)))
_amps = st.one_of(st.floats(allow_nan=True, allow_infinity=True),
                  st.sampled_from((0.0, -0.0, 5e-324, 1e308, -1e-300, math.inf, math.nan)))


@settings(max_examples=500, deadline=None)
@given(n=_ints, clock=_ints, amp=_amps, seed=st.one_of(_ints, st.integers(-5, 70000)))
def test_init_refuses_like_python_and_writes_nothing(lib, n, clock, amp, seed):
    err = python_error(PR.prbs_init, PR.PrbsState(), n, clock, amp, seed)
    c = Prbs()
    C.memset(C.byref(c), 0x5A, C.sizeof(c))
    before = bytes(c)
    rc, name = _c_init(lib, c, n, clock, amp, seed)
    bad = C.c_int(-1)
    rc_check = lib.gfw_prbs_check(n, clock, amp, seed, C.byref(bad))
    assert rc_check == rc and lib.gfw_prbs_field_name(bad.value).decode() == name
    if err is None:
        assert rc == 0 and name == ""
        py = PR.PrbsState()
        PR.prbs_init(py, n, clock, amp, seed)
        assert_prbs(py, c, "init")
    else:
        assert rc == -2, err
        assert err.startswith(f"prbs {name}:"), f"C names {name!r}, the Python says {err!r}"
        assert bytes(c) == before, "a refused init wrote the record"


def test_null_records(lib):
    bad = C.c_int(-1)
    assert lib.gfw_prbs_init(None, 7, 1, 0.1, 1, C.byref(bad)) == -1 and bad.value == 0
    assert lib.gfw_prbs_step(None) == 0.0
    lib.gfw_prbs_reset(None)
    lib.gfw_prbs_construct(None)
    c = Prbs()
    lib.gfw_prbs_copy(None, C.byref(c))
    lib.gfw_prbs_copy(C.byref(c), None)
    assert lib.gfw_prbs_field_name(99) == b"" and lib.gfw_prbs_field_name(0) == b""
