"""The C A/D, D/A and frequency-capture drivers (governor_fw/c/gfw_hal_analog.c, gfw_hal_freq.c)
against the Python ones (governor_fw/hal/analog.py, freq.py): counts -> pu with the NAMUR NE 43
bands over the whole count range, pu -> D/A counts, capture counts -> pu, bit for bit and state
for state; the spans and capture parameters the Python refuses are refused by C init, naming the
same field, with the record untouched."""
from __future__ import annotations

import ctypes
import math
import random
import struct
from ctypes import POINTER, c_char_p, c_double, c_int, c_int32, c_uint32

import pytest
from hypothesis import assume, given, settings, strategies as st

from governor_fw.hal import analog as A
from governor_fw.hal import freq as FQ
from tests.support.c_build import STRICT_WARNINGS, build_shared
from tests.support.c_init import check_init_like_python, python_error
from tests.support.c_io_records import Ai, AiCfg, Ao, AoCfg, Fc, FcCfg

SOURCES = ["gfw_hal_analog.c", "gfw_hal_freq.c"]


@pytest.fixture(scope="module")
def lib(tmp_path_factory):
    so = build_shared(tmp_path_factory.mktemp("c_analog"), SOURCES, "gfw_analog_in")
    so.gfw_hal_analog_field_name.argtypes = [c_int]
    so.gfw_hal_analog_field_name.restype = c_char_p
    so.gfw_fc_field_name.argtypes = [c_int]
    so.gfw_fc_field_name.restype = c_char_p
    so.gfw_ma_to_count.argtypes = [c_double]
    so.gfw_ma_to_count.restype = c_int32
    so.gfw_count_to_ma.argtypes = [c_int32]
    so.gfw_count_to_ma.restype = c_double
    so.gfw_ai_init.argtypes = [POINTER(Ai), POINTER(AiCfg), POINTER(c_int)]
    so.gfw_ai_init.restype = c_int32
    so.gfw_ai_update.argtypes = [POINTER(Ai), c_int32]
    so.gfw_ai_update.restype = c_int
    so.gfw_ao_init.argtypes = [POINTER(Ao), POINTER(AoCfg), POINTER(c_int)]
    so.gfw_ao_init.restype = c_int32
    so.gfw_ao_write.argtypes = [POINTER(Ao), c_double]
    so.gfw_ao_write.restype = c_int32
    so.gfw_ao_to_pu.argtypes = [POINTER(Ao), c_int32]
    so.gfw_ao_to_pu.restype = c_double
    so.gfw_fc_init.argtypes = [POINTER(Fc), POINTER(FcCfg), POINTER(c_int)]
    so.gfw_fc_init.restype = c_int32
    so.gfw_fc_update.argtypes = [POINTER(Fc), c_uint32]
    so.gfw_fc_update.restype = c_int
    return so


def bits(x: float) -> bytes:
    """The double's bytes: 0.0 and -0.0 differ, NaN equals NaN."""
    return struct.pack("<d", x)


def test_builds_clean_under_the_strict_warnings(tmp_path):
    build_shared(tmp_path, SOURCES, "gfw_analog_in_strict", extra=STRICT_WARNINGS)


# -- spans and parameters -------------------------------------------------------------------------
SPANS = [(0.0, 1.0), (0.0, 1.25), (0.0, 1.5), (1.0, 0.0), (-0.3, 0.7), (-2.0, 2.0), (1e-3, 2e-3),
         (-1e300, 1e300), (5e-304, 1e-303), (7.0, -1e-9)]
finite = st.floats(allow_nan=False, allow_infinity=False)
wild = st.one_of(finite, st.sampled_from([math.nan, math.inf, -math.inf, 1e308, -1e308, 0.0, -0.0,
                                          1e-320, 5e-324, 2.4e-304, 1.0]))


def c_ai(lib, lo, hi, initial):
    ai, field = Ai(), c_int(-1)
    rc = lib.gfw_ai_init(ctypes.byref(ai), ctypes.byref(AiCfg(lo, hi, initial)), ctypes.byref(field))
    return rc, field.value, ai


def c_ao(lib, lo, hi):
    ao, field = Ao(), c_int(-1)
    rc = lib.gfw_ao_init(ctypes.byref(ao), ctypes.byref(AoCfg(lo, hi)), ctypes.byref(field))
    return rc, field.value, ao


def assert_ai_same(py: A.AnalogInput, c: Ai) -> None:
    assert (bits(c.value), c.valid, c.status, c.count) == (bits(py.value), py.valid, py.status, py.count)


@settings(max_examples=400, deadline=None)
@given(lo=wild, hi=wild)
def test_spans_the_python_refuses_c_init_refuses_naming_the_span(lib, lo, hi):
    """The same rule (analog.py _check_span) for A/D and D/A: refused spans give an error status,
    the field 'span' (the Python message: '<channel>: span ...') and a record left as it was."""
    py_error = python_error(A.AnalogInput, "gate", lo, hi)
    assert python_error(A.AnalogOutput, "gate", lo, hi) == py_error
    for init, kind, cfg in ((lib.gfw_ai_init, Ai, AiCfg(lo, hi, 0.5)), (lib.gfw_ao_init, Ao, AoCfg(lo, hi))):
        check_init_like_python(init, lib.gfw_hal_analog_field_name, kind, cfg, py_error,
                               lambda name: f"gate: {name}" if name == "span" else "(no such field)")


def test_spans_refused_by_the_hole_they_would_open(lib):
    """Spans whose scale would be inf or 0 (hi - lo beyond the double range, or so narrow the counts
    per pu overflow) are refused in both: before, the Python drivers gave NaN values flagged valid."""
    for lo, hi in ((-1e308, 1e308), (0.0, 1e-305), (1.0, 1.0 + 2 ** -52 * 1e-300)):
        with pytest.raises(ValueError, match=r"^ch: span"):
            A.AnalogInput("ch", lo, hi)
        with pytest.raises(ValueError, match=r"^ch: span"):
            A.AnalogOutput("ch", lo, hi)
        assert c_ai(lib, lo, hi, 0.0)[0] < 0 and c_ao(lib, lo, hi)[0] < 0


def test_null_records_are_refused(lib):
    assert lib.gfw_ai_init(None, ctypes.byref(AiCfg(0.0, 1.0, 0.0)), None) < 0
    assert lib.gfw_ai_init(ctypes.byref(Ai()), None, None) < 0
    assert lib.gfw_ao_init(None, ctypes.byref(AoCfg(0.0, 1.0)), None) < 0
    assert lib.gfw_fc_init(None, ctypes.byref(FcCfg(10e6, 50.0, 2.0, 0.0)), None) < 0


# -- A/D -----------------------------------------------------------------------------------------
def test_converter_helpers(lib):
    for count in range(A.ADC_FULL_SCALE + 1):
        assert bits(lib.gfw_count_to_ma(count)) == bits(A.count_to_ma(count))
    rng = random.Random(43)
    for ma in [3.6, 3.8, 4.0, 20.0, 20.5, 21.0, 0.0, -0.0, 24.0, 25.0, -1.0, 1e6, -1e6] + \
            [rng.uniform(-2.0, 26.0) for _ in range(20000)]:
        assert lib.gfw_ma_to_count(ma) == A.ma_to_count(ma), ma


@pytest.mark.parametrize("lo,hi", SPANS)
def test_every_count_of_the_converter_on_the_shipped_and_odd_spans(lib, lo, hi):
    """All 65536 counts, one after the other (so the held value after an invalid count is checked
    too), then 8192 of them in a shuffled order; NAMUR thresholds and scale as the Python computes them."""
    py = A.AnalogInput("ch", lo, hi, initial=0.25)
    rc, _, c = c_ai(lib, lo, hi, 0.25)
    assert rc == 0
    assert (c.open_max, c.warn_lo, c.warn_hi, c.short_min) == (py._open_max, py._warn_lo, py._warn_hi, py._short_min)
    assert (bits(c.c4), bits(c.c20), bits(c.pu_per_count)) == (bits(py._c4), bits(py._c20), bits(py._pu_per_count))
    assert_ai_same(py, c)
    order = list(range(A.ADC_FULL_SCALE + 1))
    random.Random(hash((lo, hi)) & 0xFFFF).shuffle(order)
    for count in list(range(A.ADC_FULL_SCALE + 1)) + order[:8192]:
        assert lib.gfw_ai_update(ctypes.byref(c), count) == py.update(count)
        assert_ai_same(py, c)


def test_namur_bands_at_their_edges(lib):
    """The band edges in counts, classified the same way by both (NE 43 table in analog.py)."""
    rc, _, c = c_ai(lib, 0.0, 1.0, 0.0)
    edges = {A.ma_to_count(3.6): A.AI_OPEN, A.ma_to_count(3.6) + 1: A.AI_WARNING,
             A.ma_to_count(3.8): A.AI_OK, A.ma_to_count(20.5): A.AI_OK,
             A.ma_to_count(20.5) + 1: A.AI_WARNING, A.ma_to_count(21.0) - 1: A.AI_WARNING,
             A.ma_to_count(21.0): A.AI_OVERRANGE, 0: A.AI_OPEN, A.ADC_FULL_SCALE: A.AI_OVERRANGE}
    for count, status in edges.items():
        assert lib.gfw_ai_update(ctypes.byref(c), count) == status, count


@settings(max_examples=200, deadline=None)
@given(lo=finite, hi=finite, initial=wild, counts=st.lists(st.integers(0, A.ADC_FULL_SCALE), min_size=1, max_size=40))
def test_random_spans_and_counts(lib, lo, hi, initial, counts):
    try:
        py = A.AnalogInput("ch", lo, hi, initial=initial)
    except ValueError:
        assume(False)
    rc, _, c = c_ai(lib, lo, hi, initial)
    assert rc == 0
    assert_ai_same(py, c)
    for count in counts:
        assert lib.gfw_ai_update(ctypes.byref(c), count) == py.update(count)
        assert_ai_same(py, c)


# -- D/A ---------------------------------------------------------------------------------------------
@settings(max_examples=200, deadline=None)
@given(lo=finite, hi=finite, commands=st.lists(wild, min_size=1, max_size=40))
def test_random_spans_and_commands(lib, lo, hi, commands):
    try:
        py = A.AnalogOutput("ch", lo, hi)
    except ValueError:
        assume(False)
    rc, _, c = c_ao(lib, lo, hi)
    assert rc == 0 and c.count == py.count
    for v in commands:
        assert lib.gfw_ao_write(ctypes.byref(c), v) == py.write(v)
        assert c.count == py.count
        assert bits(lib.gfw_ao_to_pu(ctypes.byref(c), c.count)) == bits(py.to_pu(py.count))


@pytest.mark.parametrize("lo,hi", SPANS)
def test_commands_across_the_span(lib, lo, hi):
    py = A.AnalogOutput("ch", lo, hi)
    rc, _, c = c_ao(lib, lo, hi)
    assert rc == 0
    rng = random.Random(7)
    span = hi - lo
    commands = [lo + span * i / 4096.0 for i in range(-64, 4096 + 64)] + \
        [lo + span * rng.uniform(-0.1, 1.1) for _ in range(4000)] + [math.nan, math.inf, -math.inf, 1e308, -1e308]
    for v in commands:
        assert lib.gfw_ao_write(ctypes.byref(c), v) == py.write(v), v
    for count in range(0, A.ADC_FULL_SCALE + 1, 7):
        assert bits(lib.gfw_ao_to_pu(ctypes.byref(c), count)) == bits(py.to_pu(count))


# -- frequency capture ---------------------------------------------------------------------------------
def c_fc(lib, clock, rated, max_pu, initial):
    fc, field = Fc(), c_int(-1)
    rc = lib.gfw_fc_init(ctypes.byref(fc), ctypes.byref(FcCfg(clock, rated, max_pu, initial)), ctypes.byref(field))
    return rc, field.value, fc


def assert_fc_same(py: FQ.FrequencyCapture, c: Fc) -> None:
    assert (bits(c.value), c.valid, c.status, c.count) == (bits(py.value), py.valid, py.status, py.count)


positive = st.one_of(st.floats(min_value=1e-6, max_value=1e9), wild)


@settings(max_examples=400, deadline=None)
@given(clock=positive, rated=positive, max_pu=positive)
def test_capture_parameters_refused_as_the_python_naming_the_same_field(lib, clock, rated, max_pu):
    check_init_like_python(lib.gfw_fc_init, lib.gfw_fc_field_name, Fc, FcCfg(clock, rated, max_pu, 0.0),
                           python_error(FQ.FrequencyCapture, "unit_freq", clock, rated, max_pu),
                           lambda name: f"unit_freq.{name}:")


def test_capture_ratio_beyond_the_double_range_is_refused():
    """clock_hz / rated_hz / max_pu = inf: the Python raised OverflowError from math.ceil before."""
    with pytest.raises(ValueError, match=r"^unit_freq\.clock_hz:"):
        FQ.FrequencyCapture("unit_freq", 1e308, 1e-10, 2.0)


@settings(max_examples=200, deadline=None)
@given(clock=st.floats(min_value=1e3, max_value=1e9), rated=st.floats(min_value=1.0, max_value=500.0),
       max_pu=st.floats(min_value=0.01, max_value=100.0), initial=wild,
       counts=st.lists(st.one_of(st.integers(0, 0xFFFFFFFF), st.integers(0, 400000), st.just(0)),
                       min_size=1, max_size=40))
def test_random_capture_counts(lib, clock, rated, max_pu, initial, counts):
    py = FQ.FrequencyCapture("grid_freq", clock, rated, max_pu, initial=initial)
    rc, _, c = c_fc(lib, clock, rated, max_pu, initial)
    assert rc == 0 and bits(c.num) == bits(py._num) and c.min_count == py._min_count
    assert_fc_same(py, c)
    for count in counts + [py._min_count - 1, py._min_count, py._min_count + 1]:
        count = min(max(count, 0), 0xFFFFFFFF)
        assert lib.gfw_fc_update(ctypes.byref(c), count) == py.update(count)
        assert_fc_same(py, c)


def test_shipped_capture_every_count_near_rated(lib):
    """The shipped board (10 MHz, 50 Hz, 2 pu): the counts from 2 pu down to 0.1 pu, and the edges."""
    py = FQ.FrequencyCapture("unit_freq", 10e6, 50.0)
    rc, _, c = c_fc(lib, 10e6, 50.0, 2.0, 0.0)
    assert rc == 0
    for count in [0, 1, 99999, 100000, 100001, 0xFFFFFFFF] + list(range(99990, 2000001, 41)):
        assert lib.gfw_fc_update(ctypes.byref(c), count) == py.update(count)
        assert_fc_same(py, c)
