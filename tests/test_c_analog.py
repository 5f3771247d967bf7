"""gfw_analog.c (governor_fw/c) against governor_fw/control/analog.py: analog_to_pid,
pid_to_analog and the analog-equivalent structure AnalogPID.

Built as a port would be built for the check (tests/support/c_build.py), driven through ctypes
with the same inputs as the Python (hypothesis: parameters, gains, and sequences of steps, take-
overs, parameter and gain changes with NaN, +-inf and 1e308 among the errors): the same
refusals name the same parameter, and results and every state field are bit-identical after
every operation. Neither side ever hands out a NaN or inf stroke, or one past the end stops,
with the fault flag clear.
"""

from __future__ import annotations

import ctypes as C
import math
import random
import re
import struct

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from governor_fw.control.analog import AnalogPID, analog_to_pid, pid_to_analog
from tests.support.c_build import build_shared

_D = C.c_double
_P = C.POINTER
_PARAMS = ("permanent_droop", "temporary_droop", "dashpot_time", "derivative_time",
           "servo_time", "period", "out_min", "out_max", "rate_max")


class Params(C.Structure):
    _fields_ = [(n, _D) for n in _PARAMS]


class Cfg(C.Structure):
    _fields_ = [(n, _D) for n in ("period", "out_min", "out_max", "rate_max", "dy_max")]


_STATE = (("permanent_droop", "permanent_droop"), ("temporary_droop", "temporary_droop"),
          ("dashpot_time", "dashpot_time"), ("derivative_time", "derivative_time"),
          ("servo_time", "servo_time"), ("stroke_setpoint", "stroke_setpoint"),
          ("_h", "h"), ("_g", "g"), ("_c", "c"), ("_a11", "a11"), ("_a12", "a12"),
          ("_a21", "a21"), ("_a22", "a22"), ("_det", "det"),
          ("_w", "w"), ("_q", "q"), ("_y", "y"), ("_e", "e"), ("_f", "f"))


class State(C.Structure):
    _fields_ = [(c, _D) for _, c in _STATE] + [("fault", C.c_bool), ("fresh", C.c_bool)]


@pytest.fixture(scope="module")
def lib(tmp_path_factory):
    so = build_shared(tmp_path_factory.mktemp("gfw_analog"), ["gfw_analog.c"], "gfw_analog",
                      extra=("-Wextra", "-Wconversion", "-Wshadow", "-Wdouble-promotion",
                             "-pedantic"))
    so.gfw_analog_to_pid.argtypes = [_D, _D, _D, _P(_D), _P(_D), _P(_D), _P(C.c_int)]
    so.gfw_analog_to_pid.restype = C.c_int32
    so.gfw_pid_to_analog.argtypes = [_D, _D, _D, _P(_D), _P(_D), _P(_D), _P(C.c_int)]
    so.gfw_pid_to_analog.restype = C.c_int32
    so.gfw_analog_init.argtypes = [_P(Cfg), _P(State), _P(Params), _P(C.c_int)]
    so.gfw_analog_init.restype = C.c_int32
    so.gfw_analog_reset.argtypes = [_P(Cfg), _P(State)]
    so.gfw_analog_set_analog.argtypes = [_P(Cfg), _P(State), _D, _D, _D, _D, _D, _P(C.c_int)]
    so.gfw_analog_set_analog.restype = C.c_int32
    so.gfw_analog_set_gains.argtypes = [_P(Cfg), _P(State), _D, _D, _D]
    so.gfw_analog_set_gains.restype = C.c_bool
    so.gfw_analog_track.argtypes = [_P(Cfg), _P(State), _D]
    so.gfw_analog_step.argtypes = [_P(Cfg), _P(State), _D]
    so.gfw_analog_step.restype = _D
    so.gfw_analog_field_name.argtypes = [C.c_int]
    so.gfw_analog_field_name.restype = C.c_char_p
    return so


def _bits(x: float) -> bytes:
    return struct.pack("<d", x)


def _field(exc: ValueError) -> str:
    return re.match(r"[a-z_/]+", str(exc)).group(0)


def _name(lib, bad: C.c_int) -> str:
    return lib.gfw_analog_field_name(bad.value).decode()


def _assert_same(py: AnalogPID, s: State, where: str) -> None:
    for pn, cn in _STATE:
        assert _bits(getattr(py, pn)) == _bits(getattr(s, cn)), \
            f"{where}: {pn} {getattr(py, pn)!r} != C {getattr(s, cn)!r}"
    assert (py.fault, py._fresh) == (s.fault, s.fresh), where


_any = st.one_of(st.floats(), st.sampled_from((0.0, -0.0, 5e-324, 1e-300, 1e300, 1e308, -1e308)))
_pos = st.one_of(st.floats(1e-3, 100.0), _any)


@settings(max_examples=500, deadline=None)
@given(a=_pos, b=_pos, c=st.one_of(st.floats(0.0, 100.0), _any))
def test_conversions_bit_identical(lib, a, b, c):
    for py_fn, c_fn in ((analog_to_pid, lib.gfw_analog_to_pid), (pid_to_analog, lib.gfw_pid_to_analog)):
        try:
            want, field = py_fn(a, b, c), ""
        except ValueError as exc:
            want, field = None, _field(exc)
        out = [_D(7.0), _D(7.0), _D(7.0)]
        bad = C.c_int(-1)
        rc = c_fn(a, b, c, *(C.byref(o) for o in out), C.byref(bad))
        assert _name(lib, bad) == field, (py_fn.__name__, a, b, c)
        if want is None:
            assert rc < 0 and [o.value for o in out] == [7.0] * 3, "a refusal wrote its outputs"
        else:
            assert rc == 0 and [_bits(o.value) for o in out] == [_bits(v) for v in want]
            assert all(math.isfinite(v) for v in want), (py_fn.__name__, a, b, c, want)


def test_extreme_parameters_refused_not_raised_or_infinite():
    """Finite, in-range values whose gains overflow were ZeroDivisionError or inf/NaN gains."""
    for args, field in (((1e-300, 1e-300, 0.0), "temporary_droop"),
                        ((5e-324, 1.0, 0.0), "temporary_droop"),
                        ((0.4, 1e308, 1e308), "temporary_droop"),
                        ((0.4, 1e200, 1e200), "derivative_time")):
        with pytest.raises(ValueError) as exc:
            analog_to_pid(*args)
        assert _field(exc.value) == field
    for args, field in (((5e-324, 0.1, 0.0), "kp"), ((1.0, 1e308, 1e300), "ti")):
        with pytest.raises(ValueError) as exc:
            pid_to_analog(*args)
        assert _field(exc.value) == field
    for kw, field in ((dict(servo_time=5e-324), "servo_time"), (dict(dashpot_time=5e-324), "dashpot_time"),
                      (dict(temporary_droop=1e308, servo_time=1e-10), "temporary_droop")):
        with pytest.raises(ValueError) as exc:
            AnalogPID(**kw)
        assert _field(exc.value) == field
    an = AnalogPID(0.04, 0.4, 5.0, 1.0, 0.1, 0.02, out_min=0.0, out_max=1.0)
    assert an.set_gains(1e-320, 5.0, 0.5) is False   # was ZeroDivisionError (Kp T_d underflows)
    assert an.set_gains(1.0, 1e308, 1e300) is False  # T_I^2 overflows: was NaN b_t -> ValueError


def _init_both(lib, kw):
    try:
        py, field = AnalogPID(kw["permanent_droop"], kw["temporary_droop"], kw["dashpot_time"],
                              kw["derivative_time"], kw["servo_time"], kw["period"],
                              out_min=kw["out_min"], out_max=kw["out_max"],
                              rate_max=kw["rate_max"]), ""
    except ValueError as exc:
        py, field = None, _field(exc)
    cfg, s, bad = Cfg(), State(), C.c_int(-1)
    C.memset(C.byref(cfg), 0x5A, C.sizeof(cfg))
    C.memset(C.byref(s), 0x5A, C.sizeof(s))
    before = bytes(cfg) + bytes(s)
    rc = lib.gfw_analog_init(cfg, s, Params(**kw), C.byref(bad))
    assert _name(lib, bad) == field, kw
    if py is None:
        assert rc < 0 and bytes(cfg) + bytes(s) == before, "a refused init wrote the record"
    else:
        assert rc == 0
        _assert_same(py, s, "init")
    return py, cfg, s


@settings(max_examples=400, deadline=None)
@given(vals=st.lists(_any, min_size=9, max_size=9))
def test_init_refusals_name_the_same_parameter(lib, vals):
    _init_both(lib, dict(zip(_PARAMS, vals)))


_err = st.one_of(st.floats(-0.2, 0.2), st.floats(-2.0, 2.0),
                 st.sampled_from((math.nan, math.inf, -math.inf, 1e308, -1e308, 1e300, 0.0)))
_op = st.one_of(
    st.tuples(st.just("step"), _err),
    st.tuples(st.just("step"), _err),
    st.tuples(st.just("step"), _err),
    st.tuples(st.just("track"), st.one_of(st.floats(-0.5, 1.5), st.sampled_from((math.nan, 1e308)))),
    st.tuples(st.just("setpoint"), st.one_of(st.floats(0.0, 1.0), st.sampled_from((math.nan, 1e308)))),
    st.tuples(st.just("analog"), st.tuples(_pos, _pos, st.floats(0.0, 5.0))),
    st.tuples(st.just("gains"), st.tuples(_pos, _pos, st.one_of(st.floats(0.0, 2.0), _any))),
    st.tuples(st.just("reset"), st.none()))


def _run(lib, py: AnalogPID, cfg: Cfg, s: State, ops) -> None:
    for k, (op, arg) in enumerate(ops):
        where = f"op {k} {op}({arg!r})"
        if op == "step":
            held = py.output
            y = py.step(arg)
            yc = lib.gfw_analog_step(cfg, s, arg)
            assert _bits(y) == _bits(yc), where
            if py.fault:  # held: the last stroke
                assert _bits(y) == _bits(held), where
            else:         # never NaN / inf / past the end stops with the fault flag clear
                assert math.isfinite(y) and py.out_min <= y <= py.out_max, where
        elif op == "track":
            py.track(arg)
            lib.gfw_analog_track(cfg, s, arg)
        elif op == "setpoint":
            py.stroke_setpoint = arg
            s.stroke_setpoint = arg
        elif op == "analog":
            bt, tdash, tn = arg
            try:
                py.set_analog(bt, tdash, tn)
                field = ""
            except ValueError as exc:
                field = _field(exc)
            bad = C.c_int(-1)
            rc = lib.gfw_analog_set_analog(cfg, s, bt, tdash, tn, s.permanent_droop,
                                           s.servo_time, C.byref(bad))
            assert _name(lib, bad) == field and (rc == 0) == (field == ""), where
        elif op == "gains":
            assert py.set_gains(*arg) == lib.gfw_analog_set_gains(cfg, s, *arg), where
        else:
            py.reset()
            lib.gfw_analog_reset(cfg, s)
        _assert_same(py, s, where)


_setup = st.fixed_dictionaries(dict(
    permanent_droop=st.sampled_from((0.0, 0.04, 0.5)), temporary_droop=st.floats(0.05, 1.0),
    dashpot_time=st.floats(0.5, 20.0), derivative_time=st.sampled_from((0.0, 0.5, 2.0, 50.0)),
    servo_time=st.sampled_from((0.02, 0.1, 1.0)), period=st.sampled_from((0.01, 0.02)),
    out_min=st.sampled_from((0.0, -math.inf)), out_max=st.sampled_from((1.0, math.inf)),
    rate_max=st.sampled_from((0.1, 1.0, math.inf))))


@settings(max_examples=300, deadline=None)
@given(kw=_setup, ops=st.lists(_op, min_size=1, max_size=60))
def test_sequences_bit_identical(lib, kw, ops):
    py, cfg, s = _init_both(lib, kw)
    _run(lib, py, cfg, s, ops)


@pytest.mark.parametrize("seed", range(4))
def test_long_closed_loop_runs_bit_identical(lib, seed):
    """A seeded error signal through 5000 steps, with gain changes and take-overs on the way:
    the state equal after every step (the limits hit, the resume path taken)."""
    rng = random.Random(seed)
    kw = dict(permanent_droop=0.04, temporary_droop=0.4, dashpot_time=5.0,
              derivative_time=rng.choice((0.0, 1.0)), servo_time=0.1, period=0.02,
              out_min=0.0, out_max=1.0, rate_max=rng.choice((0.2, 1.0)))
    py, cfg, s = _init_both(lib, kw)
    ops, e = [], 0.0
    for _ in range(5000):
        e = 0.95 * e + rng.gauss(0.0, 0.02)
        r = rng.random()
        if r < 0.002:
            ops.append(("gains", (rng.uniform(0.5, 4.0), rng.uniform(1.0, 10.0), rng.uniform(0.0, 0.5))))
        elif r < 0.004:
            ops.append(("track", rng.uniform(0.0, 1.0)))
        elif r < 0.006:
            ops.append(("setpoint", rng.uniform(0.0, 1.0)))
        elif r < 0.008:
            ops.append(("step", rng.choice((math.nan, 1e308, -1e308))))
        ops.append(("step", e))
    _run(lib, py, cfg, s, ops)


def test_huge_error_holds_the_stroke_with_the_fault_flag(lib):
    """e = 1e308 overflowed the difference equation to NaN (past the end stops, fault clear);
    now both hold the stroke with the fault flag set and resume on the next normal error."""
    kw = dict(permanent_droop=0.04, temporary_droop=0.4, dashpot_time=5.0, derivative_time=10.0,
              servo_time=0.01, period=0.02, out_min=0.0, out_max=1.0, rate_max=math.inf)
    py, cfg, s = _init_both(lib, kw)
    _run(lib, py, cfg, s, [("step", 0.01)] * 5 + [("step", 1e308)])
    assert py.fault and math.isfinite(py.output)
    _run(lib, py, cfg, s, [("step", 0.01)])
    assert not py.fault and 0.0 <= py.output <= 1.0
