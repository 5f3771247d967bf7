"""gfw_rls.c (governor_fw/c) against the RLS estimator of governor_fw/control/rls.py.

Built as a port would be built for the check (tests/support/c_build.py, strict warnings) and
driven through ctypes beside the Python with the same regressors and measurements: random linear
regressions of 1..4 parameters with noise, steady spells without excitation (the covariance
bound acts), jumps of the true parameters, and NaN, +-inf, 1e308 in the regressor or the
measurement. After every step the return value and every field of the record (theta, P, phi,
pphi, sigma2, eps, updates) are equal, doubles bit for bit. A refused init names the same
argument as the Python ValueError and writes nothing."""
from __future__ import annotations

import ctypes as C
import math
import random

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from governor_fw.control import rls as R
from tests.support.c_init import python_error
from tests.support.c_tune_records import Rls, assert_rls, build_tune, same

_SPECIALS = (math.nan, math.inf, -math.inf, 1e308, -1e308, 5e-324)


@pytest.fixture(scope="module")
def lib(tmp_path_factory):
    return build_tune(tmp_path_factory.mktemp("gfw_rls"), rooms=("rls",))


def _theta_arg(theta0):
    return None if theta0 is None else (C.c_double * len(theta0))(*theta0)


def _c_init(lib, rec, n, lam, p0, tmax, theta0=None):
    bad = C.c_int(-1)
    rc = lib.gfw_rls_init(C.byref(rec), n, lam, p0, tmax, _theta_arg(theta0), C.byref(bad))
    return rc, lib.gfw_rls_field_name(bad.value).decode()


def test_construct_is_a_fresh_python_record(lib):
    c = Rls()
    C.memset(C.byref(c), 0xA5, C.sizeof(c))
    lib.gfw_rls_construct(C.byref(c))
    assert_rls(R.RlsState(), c, "construct")


def _sequence(rng: random.Random, n: int, steps: int):
    """(phi, y) of a regression whose true parameters jump now and then; spells of a constant
    regressor (no information: the bound on trace(P) acts); a few special values."""
    true = [rng.uniform(-2.0, 2.0) for _ in range(n)]
    phi = [0.0] * n
    calm = 0
    for _ in range(steps):
        if rng.random() < 0.01:
            true = [rng.uniform(-2.0, 2.0) for _ in range(n)]
        if calm > 0:
            calm -= 1
        else:
            phi = [rng.gauss(0.0, rng.choice((1.0, 0.01, 100.0))) for _ in range(n)]
            if n > 1 and rng.random() < 0.5:
                phi[-1] = 1.0                   # an offset regressor, as the self-tuner's
            if rng.random() < 0.02:
                calm = rng.randint(20, 200)
        y = sum(p * t for p, t in zip(phi, true)) + rng.gauss(0.0, rng.choice((1e-3, 0.1)))
        phi_k = list(phi)
        if rng.random() < 0.02:
            phi_k[rng.randrange(n)] = rng.choice(_SPECIALS)
        if rng.random() < 0.02:
            y = rng.choice(_SPECIALS)
        yield phi_k, y


@pytest.mark.parametrize("seed", range(16))
def test_random_regressions_bit_identical(lib, seed):
    rng = random.Random(seed)
    n = 1 + seed % 4
    lam = rng.choice((1.0, 0.98, 0.9, 0.5, 0.999))
    p0 = rng.choice((1.0, 1e3, 1e4, 0.01))
    tmax = n * p0 * rng.choice((1.0, 1.0, 4.0, 1e6))
    theta0 = [rng.uniform(-1.0, 1.0) for _ in range(n)] if seed % 3 else None
    py, c = R.RlsState(), Rls()
    R.rls_init(py, n, lam, p0, tmax, theta0)
    assert _c_init(lib, c, n, lam, p0, tmax, theta0) == (0, "")
    assert_rls(py, c, "init")
    refused = 0
    for k, (phi, y) in enumerate(_sequence(rng, n, 1500)):
        for i, v in enumerate(phi):
            py.phi[i] = v
            c.phi[i] = v
        r = R.rls_step(py, y)
        rc = lib.gfw_rls_step(C.byref(c), y)
        assert r == rc, f"step {k}: returns {r} != C {rc} (phi {phi}, y {y})"
        assert_rls(py, c, f"step {k} phi {phi} y {y}")
        assert same(R.rls_trace(py), lib.gfw_rls_trace(C.byref(c)))
        refused += r == 0
        if k == 700:
            R.rls_reset(py, theta0)
            lib.gfw_rls_reset(C.byref(c), _theta_arg(theta0))
            assert_rls(py, c, "reset")
    assert refused > 0, "no step was refused: the special values did not reach the estimator"


def test_updates_wrap_and_the_mean_weight(lib):
    """updates wraps at 32 bits; after the wrap (updates 0) the EW weight 1 - lambda applies."""
    py, c = R.RlsState(), Rls()
    R.rls_init(py, 2, 0.9, 10.0, 20.0)
    _c_init(lib, c, 2, 0.9, 10.0, 20.0)
    py.updates = c.updates = 0xFFFFFFFE
    rng = random.Random(5)
    for k in range(5):
        for i in range(2):
            py.phi[i] = c.phi[i] = rng.gauss(0.0, 1.0)
        y = rng.gauss(0.0, 1.0)
        assert R.rls_step(py, y) == lib.gfw_rls_step(C.byref(c), y) == 1
        assert_rls(py, c, f"wrap {k}")
    assert py.updates == 3


def test_tiny_and_huge_denominators(lib):
    """lambda + phi^T P phi at the edges of the double range: an infinite denominator is
    refused, a huge finite one accepted, both as in the Python."""
    for phi, y in (([1e154, 1e154], 1.0), ([1e160, 0.0], 0.0), ([1e-170, 1e-170], 1e-300),
                   ([3e153, -3e153], 1e308), ([0.0, 0.0], 1e308)):
        py, c = R.RlsState(), Rls()
        R.rls_init(py, 2, 0.5, 1.0, 2.0, [1.0, -1.0])
        _c_init(lib, c, 2, 0.5, 1.0, 2.0, [1.0, -1.0])
        py.phi[:2] = phi
        c.phi[0], c.phi[1] = phi
        assert R.rls_step(py, y) == lib.gfw_rls_step(C.byref(c), y)
        assert_rls(py, c, f"phi {phi} y {y}")


_any = st.one_of(st.floats(allow_nan=True, allow_infinity=True), st.floats(-10.0, 10.0),
                 st.sampled_from((0.0, -0.0, 1.0, 1e154, 1e-160, 5e-324, 1e308)))


@settings(max_examples=150, deadline=None)
@given(n=st.integers(1, 4), lam=st.sampled_from((0.5, 0.9, 1.0)), p0=st.sampled_from((1.0, 1e4, 1e300)),
       steps=st.lists(st.tuples(st.lists(_any, min_size=4, max_size=4), _any), min_size=1, max_size=12))
def test_any_doubles_bit_identical(lib, n, lam, p0, steps):
    """Arbitrary regressors and measurements (overflow to inf in theta or P included): the same
    steps taken or refused, the same record after each."""
    py, c = R.RlsState(), Rls()
    R.rls_init(py, n, lam, p0, n * p0)
    _c_init(lib, c, n, lam, p0, n * p0)
    for k, (phi, y) in enumerate(steps):
        for i in range(n):
            py.phi[i] = c.phi[i] = phi[i]
        assert R.rls_step(py, y) == lib.gfw_rls_step(C.byref(c), y)
        assert_rls(py, c, f"step {k}")


_ns = st.one_of(st.integers(-2, 6), st.sampled_from((2 ** 31 - 1, -2 ** 31)))
_num = st.one_of(st.floats(allow_nan=True, allow_infinity=True),
                 st.sampled_from((0.5, 1.0, 0.4999999999999999, 1.0000000000000002, 0.0, -0.0, 1e308,
                                  4e3, 1e3, 3e4, 1e4, 5e-324, math.nan, math.inf)))


@settings(max_examples=600, deadline=None)
@given(n=_ns, lam=_num, p0=_num, tmax=_num)
def test_init_refuses_like_python_and_writes_nothing(lib, n, lam, p0, tmax):
    err = python_error(R.rls_init, R.RlsState(), n, lam, p0, tmax)
    c = Rls()
    C.memset(C.byref(c), 0x5A, C.sizeof(c))
    before = bytes(c)
    rc, name = _c_init(lib, c, n, lam, p0, tmax)
    bad = C.c_int(-1)
    assert lib.gfw_rls_check(n, lam, p0, tmax, C.byref(bad)) == rc
    assert lib.gfw_rls_field_name(bad.value).decode() == name
    if err is None:
        assert rc == 0 and name == ""
        py = R.RlsState()
        R.rls_init(py, n, lam, p0, tmax)
        assert_rls(py, c, "init")
    else:
        assert rc in (-2, -3), err
        assert err.startswith(f"rls {name}:"), f"C names {name!r}, the Python says {err!r}"
        assert bytes(c) == before, "a refused init wrote the record"


def test_null_records(lib):
    bad = C.c_int(-1)
    assert lib.gfw_rls_init(None, 3, 0.98, 1.0, 3.0, None, C.byref(bad)) == -1 and bad.value == 0
    assert lib.gfw_rls_step(None, 1.0) == 0
    assert lib.gfw_rls_trace(None) == 0.0
    lib.gfw_rls_reset(None, None)
    lib.gfw_rls_construct(None)
    assert lib.gfw_rls_field_name(99) == b""
