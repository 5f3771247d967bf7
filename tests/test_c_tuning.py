"""gfw_tuning.c (governor_fw/c) against the tuning rule of governor_fw/control/tuning.py: the loop
gain, the PI gains and the model of a linearization, bit for bit on random and edge inputs (NaN,
+-inf, 1e308, subnormals); a refused power_pi_gains names the same argument as the Python
ValueError and writes no gain."""
from __future__ import annotations

import ctypes as C
import math
import struct

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from governor_fw.control import tuning as T
from tests.support.c_tune_records import build_tune, same


@pytest.fixture(scope="module")
def lib(tmp_path_factory):
    return build_tune(tmp_path_factory.mktemp("gfw_tuning"), rooms=("tuning",))


_pos = st.one_of(st.floats(min_value=5e-324, max_value=1e308),
                 st.sampled_from((5e-324, 1e-200, 1e-9, 1.0000000000000002e-9, 0.55, 1.0, 20.0)))
_zeta = st.one_of(st.floats(min_value=5e-324, max_value=1.0), st.sampled_from((5e-324, 1e-170, 0.8, 1.0)))
_tz = st.one_of(st.just(0.0), st.floats(min_value=0.0, max_value=1e308), st.sampled_from((1e-9, 1.1e-9, 2.0)))
_any = st.one_of(st.floats(allow_nan=True, allow_infinity=True),
                 st.sampled_from((0.0, -0.0, 5e-324, 1e308, -1.0, 0.04, 0.8, 1.0, 1.0000000000000002, math.nan)))


@settings(max_examples=300, deadline=None)
@given(tz=_tz, ty=_pos, zeta=_zeta)
def test_loop_gain_bit_identical(lib, tz, ty, zeta):
    k = T.power_loop_gain(tz, ty, zeta)
    assert same(k, lib.gfw_tuning_power_loop_gain(tz, ty, zeta)), (tz, ty, zeta, k)


def test_loop_gain_subnormal_denominator_is_inf_not_an_exception(lib):
    assert T.power_loop_gain(0.0, 5e-324, 0.5) == math.inf
    assert lib.gfw_tuning_power_loop_gain(0.0, 5e-324, 0.5) == math.inf


@settings(max_examples=600, deadline=None)
@given(args=st.lists(_any, min_size=6, max_size=6))
def test_pi_gains_refuse_like_python(lib, args):
    try:
        want = T.power_pi_gains(*args)
        err = None
    except ValueError as exc:
        want, err = None, str(exc)
    kp, ki, bad = C.c_double(-7.0), C.c_double(-7.0), C.c_int(-1)
    rc = lib.gfw_tuning_power_pi_gains(*args, C.byref(kp), C.byref(ki), C.byref(bad))
    name = lib.gfw_tuning_field_name(bad.value).decode()
    if err is None:
        assert rc == 0 and name == ""
        assert same(want[0], kp.value) and same(want[1], ki.value), (args, want, kp.value, ki.value)
    else:
        assert rc == -2 and err.startswith(f"power_pi_gains {name}:"), (err, name)
        assert kp.value == ki.value == -7.0


@settings(max_examples=300, deadline=None)
@given(gain=_pos, tau=_pos, tz=_tz, ty=_pos, ep=_pos, zeta=_zeta)
def test_pi_gains_bit_identical_on_valid_inputs(lib, gain, tau, tz, ty, ep, zeta):
    try:
        want = T.power_pi_gains(gain, tau, tz, ty, ep, zeta)
    except ValueError:
        want = None
    kp, ki, bad = C.c_double(), C.c_double(), C.c_int(-1)
    rc = lib.gfw_tuning_power_pi_gains(gain, tau, tz, ty, ep, zeta, C.byref(kp), C.byref(ki), C.byref(bad))
    assert (rc == 0) == (want is not None)
    if want is not None:
        assert struct.pack("<dd", *want) == struct.pack("<dd", kp.value, ki.value)


@settings(max_examples=200, deadline=None)
@given(e=st.lists(_any, min_size=5, max_size=5))
def test_model_of_linearization_bit_identical(lib, e):
    if e[0] == 0.0:
        e[0] = 1.0      # e_y = 0 is the caller's to refuse (the Python divides by it)
    want = T.power_model_of_linearization(*e)
    out = [C.c_double() for _ in range(3)]
    lib.gfw_tuning_power_model_of_linearization(*e, *(C.byref(o) for o in out))
    assert all(same(w, o.value) for w, o in zip(want, out)), (e, want, [o.value for o in out])


def test_null_outputs(lib):
    k = C.c_double(3.0)
    assert lib.gfw_tuning_power_pi_gains(1.0, 1.0, 0.0, 0.5, 0.04, 0.8, None, C.byref(k), None) == -1
    lib.gfw_tuning_power_model_of_linearization(1.0, 1.5, 0.5, 0.5, 1.0, C.byref(k), None, None)
    assert k.value == 3.0
    assert lib.gfw_tuning_field_name(42) == b""
