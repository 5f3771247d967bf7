"""The C signal blocks (governor_fw/c/gfw_signal.{h,c}) against governor_fw/control/signal.py,
driven with the same random inputs (NaN, +-inf, 1e308 included): the same outputs and the same
state after every step, bit for bit, the same configurations refused; and no block lets a NaN or
an infinity out past its limits with its fault flag clear (Python and C)."""
from __future__ import annotations

import ctypes as C
import math
import struct

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from governor_fw.control.signal import (ArtificialDeadBand, FrequencyDeadBand, Limiter,
                                        OpeningLimit, RateLimiter, SignalHold)
from tests.support.c_build import build_shared

D, U32, B = C.c_double, C.c_uint32, C.c_bool


class HoldConfig(C.Structure):
    _fields_ = [("initial", D), ("hold_ticks", U32)]


class Hold(C.Structure):
    _fields_ = [("value", D), ("miss", U32), ("ok", B), ("lost", B), ("nan", B)]


class DeadBandConfig(C.Structure):
    _fields_ = [("width", D)]


class LimiterConfig(C.Structure):
    _fields_ = [("lo", D), ("hi", D)]


class LimiterState(C.Structure):
    _fields_ = [("last", D), ("active", B), ("fault", B)]


class RampConfig(C.Structure):
    _fields_ = [("rate_up", D), ("rate_down", D), ("period", D), ("initial", D)]


class Ramp(C.Structure):
    _fields_ = [("up", D), ("down", D), ("value", D)]


class OpeningLimitConfig(C.Structure):
    _fields_ = [("limit", D), ("rate", D), ("period", D)]


class OpeningLimitState(C.Structure):
    _fields_ = [("ramp", Ramp), ("active", B), ("fault", B)]


FIELD = {0: None, 1: "width", 2: "bounds", 3: "period", 4: "rate_up", 5: "rate_down",
         6: "initial", 7: "opening_limit"}


@pytest.fixture(scope="module")
def lib(tmp_path_factory):
    so = build_shared(tmp_path_factory.mktemp("c_signal"), ["gfw_signal.c"], "gfw_signal")
    P = C.POINTER
    sig = {
        "gfw_hold_init": (C.c_int32, [P(Hold), P(HoldConfig)]),
        "gfw_hold_update": (D, [P(Hold), P(HoldConfig), D, B]),
        "gfw_dead_band_check": (C.c_int32, [P(DeadBandConfig), P(C.c_int)]),
        "gfw_frequency_dead_band": (D, [P(DeadBandConfig), D, D]),
        "gfw_artificial_dead_band": (D, [P(DeadBandConfig), D]),
        "gfw_limiter_init": (C.c_int32, [P(LimiterState), P(LimiterConfig), P(C.c_int)]),
        "gfw_limiter_apply": (D, [P(LimiterState), P(LimiterConfig), D]),
        "gfw_ramp_init": (C.c_int32, [P(Ramp), P(RampConfig), P(C.c_int)]),
        "gfw_ramp_reset": (None, [P(Ramp), D]),
        "gfw_ramp_step": (D, [P(Ramp), D]),
        "gfw_opening_limit_init": (C.c_int32, [P(OpeningLimitState), P(OpeningLimitConfig), P(C.c_int)]),
        "gfw_opening_limit_reset": (None, [P(OpeningLimitState), D]),
        "gfw_opening_limit_step": (D, [P(OpeningLimitState), D]),
        "gfw_opening_limit_apply": (D, [P(OpeningLimitState), D]),
    }
    for name, (res, args) in sig.items():
        fn = getattr(so, name)
        fn.restype = res
        fn.argtypes = args
    return so


def bits(x: float) -> bytes:
    return struct.pack("<d", x)


EDGE = st.sampled_from([0.0, -0.0, 5e-324, 1e-300, 0.001, 0.05, 0.5, 1.0, -1.0, 1.5, 1e308,
                        -1e308, math.inf, -math.inf, math.nan])
VALUE = st.one_of(EDGE, st.floats(-2.0, 2.0), st.floats())


def refused(make) -> str | None:
    """The first word of the ValueError message of the Python constructor, or None."""
    try:
        make()
    except ValueError as e:
        word = str(e).split(" ", 1)[0]
        return {"limiter": "bounds", "frequency_dead_band": "width",
                "artificial_dead_band": "width"}.get(word, word)
    return None


@settings(max_examples=300, deadline=None)
@given(VALUE, st.integers(0, 4), st.lists(st.tuples(VALUE, st.booleans(), st.integers(-1, 4)), max_size=30))
def test_signal_hold(lib, initial, hold_ticks, ops):
    py = SignalHold(initial, hold_ticks)
    cfg = HoldConfig(initial, hold_ticks)
    c = Hold()
    assert lib.gfw_hold_init(C.byref(c), C.byref(cfg)) == 0
    for x, valid, new_ticks in ops:
        if new_ticks >= 0:                         # the law's reconfigure
            py.hold_ticks = new_ticks
            cfg.hold_ticks = new_ticks
        assert bits(lib.gfw_hold_update(C.byref(c), C.byref(cfg), x, valid)) == bits(py.update(x, valid))
        assert (bits(c.value), c.miss, c.ok, c.lost, c.nan) == \
            (bits(py.value), py._miss, py.ok, py.lost, py.nan)


@settings(max_examples=300, deadline=None)
@given(VALUE, st.lists(st.tuples(VALUE, VALUE), max_size=20))
def test_dead_bands(lib, width, points):
    cfg = DeadBandConfig(width)
    field = C.c_int(-1)
    status = lib.gfw_dead_band_check(C.byref(cfg), C.byref(field))
    assert FIELD[field.value] == refused(lambda: FrequencyDeadBand(width)) \
        == refused(lambda: ArtificialDeadBand(width))
    assert (status == 0) == (field.value == 0)
    if status != 0:
        return
    fdb = FrequencyDeadBand(width)
    adb = ArtificialDeadBand(width)
    for x0, x in points:
        assert bits(lib.gfw_frequency_dead_band(C.byref(cfg), x0, x)) == bits(fdb.apply(x0, x))
        assert bits(lib.gfw_artificial_dead_band(C.byref(cfg), x)) == bits(adb.apply(x))


@settings(max_examples=300, deadline=None)
@given(VALUE, VALUE, st.lists(VALUE, max_size=30))
def test_limiter(lib, lo, hi, xs):
    cfg = LimiterConfig(lo, hi)
    c = LimiterState(-7.0, True, True)
    field = C.c_int(-1)
    status = lib.gfw_limiter_init(C.byref(c), C.byref(cfg), C.byref(field))
    assert FIELD[field.value] == refused(lambda: Limiter(lo, hi))
    if status != 0:
        assert (c.last, c.active, c.fault) == (-7.0, True, True)       # nothing written
        return
    py = Limiter(lo, hi)
    for x in xs:
        y = lib.gfw_limiter_apply(C.byref(c), C.byref(cfg), x)
        assert bits(y) == bits(py.apply(x))
        assert (bits(c.last), c.active, c.fault) == (bits(py.last), py.active, py.fault)
        assert lo <= y <= hi                                            # never NaN or inf


RATE = st.one_of(st.sampled_from([math.inf, math.nan, 0.0, -1.0, 0.05, 1e308]), st.floats(0.0, 2.0))
PERIOD = st.one_of(st.sampled_from([0.02, 0.0, -0.02, math.inf, math.nan, 5e-324, 1e308]),
                   st.floats(0.0, 1.0))
RAMP_OPS = st.lists(st.tuples(st.sampled_from(["step", "step", "reset"]), VALUE), max_size=30)


@settings(max_examples=400, deadline=None)
@given(RATE, RATE, PERIOD, VALUE, RAMP_OPS)
def test_rate_limiter(lib, up, down, period, initial, ops):
    cfg = RampConfig(up, down, period, initial)
    c = Ramp(-7.0, -7.0, -7.0)
    field = C.c_int(-1)
    status = lib.gfw_ramp_init(C.byref(c), C.byref(cfg), C.byref(field))
    assert FIELD[field.value] == refused(lambda: RateLimiter(up, down, period, initial))
    if status != 0:
        assert (c.up, c.down, c.value) == (-7.0, -7.0, -7.0)
        return
    py = RateLimiter(up, down, period, initial)
    assert (bits(c.up), bits(c.down), bits(c.value)) == (bits(py._up), bits(py._down), bits(py.value))
    for op, x in ops:
        if op == "reset":
            lib.gfw_ramp_reset(C.byref(c), x)
            py.reset(x)
        else:
            assert bits(lib.gfw_ramp_step(C.byref(c), x)) == bits(py.step(x))
        assert bits(c.value) == bits(py.value)
        assert math.isfinite(c.value)                                    # the ramp stays finite


@settings(max_examples=400, deadline=None)
@given(VALUE, RATE, PERIOD,
       st.lists(st.tuples(st.sampled_from(["step", "step", "apply", "apply", "reset"]), VALUE), max_size=30))
def test_opening_limit(lib, limit, rate, period, ops):
    cfg = OpeningLimitConfig(limit, rate, period)
    c = OpeningLimitState()
    field = C.c_int(-1)
    status = lib.gfw_opening_limit_init(C.byref(c), C.byref(cfg), C.byref(field))
    assert FIELD[field.value] == refused(lambda: OpeningLimit(limit, rate, period))
    if status != 0:
        return
    py = OpeningLimit(limit, rate, period)
    for op, x in ops:
        if op == "reset":
            lib.gfw_opening_limit_reset(C.byref(c), x)
            py.reset(x)
        elif op == "step":
            assert bits(lib.gfw_opening_limit_step(C.byref(c), x)) == bits(py.step(x))
        else:
            y = lib.gfw_opening_limit_apply(C.byref(c), x)
            assert bits(y) == bits(py.apply(x))
            assert y <= c.ramp.value or c.fault                           # NaN only with fault set
        assert (bits(c.ramp.value), c.active, c.fault) == (bits(py.value), py.active, py.fault)


def test_an_infinite_target_does_not_become_the_value_of_a_ramp_without_limit():
    # the start ramp has no limit down, the stop ramp none up: an infinite target used to become
    # the value (and stay: inf - rate = inf), past every limit after it with no fault anywhere
    start = RateLimiter(0.05, math.inf, 0.02, 0.3)
    assert start.step(-math.inf) == 0.3 and start.step(math.nan) == 0.3
    assert start.step(0.0) == 0.0
    stop = RateLimiter(math.inf, 0.05, 0.02, 0.3)
    assert stop.step(math.inf) == 0.3
    stop.reset(math.inf)
    assert stop.value == 0.3
    with pytest.raises(ValueError, match="initial"):
        RateLimiter(1.0, 1.0, 0.02, math.nan)


def test_the_opening_limit_flags_a_nan_it_cannot_clip():
    ol = OpeningLimit(0.5, 0.1, 0.02)
    assert math.isnan(ol.apply(math.nan)) and ol.fault and not ol.active
    assert ol.apply(0.7) == 0.5 and ol.active and not ol.fault
