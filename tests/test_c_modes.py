"""gfw_modes.c (governor_fw/c) against the mode machine of governor_fw/control/modes.py.

The C is built as a port would be built for the check (tests/support/c_build.py) and driven
through ctypes with the same inputs as the Python ModeMachine: seeded random sequences of
requests, speeds, powers and breaker states (NaN, +-inf and 1e308 included). Mode, grid control
mode, event word and every state field must be equal after every step; a refused init names the
same setting and writes nothing. gfw_codes.h is checked constant by constant against codes.py.
"""

from __future__ import annotations

import ctypes as C
import math
import random
import re

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from governor_fw.control import codes
from governor_fw.control import modes as M
from tests.support.c_build import C_DIR, build_shared

_D = C.c_double
_B = C.c_bool
_I32 = C.c_int32
_U32 = C.c_uint32


class Params(C.Structure):
    _fields_ = [(n, _D) for n in ("period", "start_release_speed", "start_timeout", "stopped_speed",
                                  "load_rejection_power", "load_rejection_gate",
                                  "load_rejection_band", "load_rejection_settle_time")] + \
               [("control_mode", _I32)]


class Cfg(C.Structure):
    _fields_ = [(n, _D) for n in ("start_release_speed", "stopped_speed", "load_rejection_power",
                                  "load_rejection_gate", "load_rejection_band")] + \
               [("start_ticks", _U32), ("settle_ticks", _U32)]


class State(C.Structure):
    _fields_ = [("mode", _I32), ("control_mode", _I32), ("events", _U32)] + \
               [(n, _B) for n in ("changed", "start_prev", "stop_prev", "reset_prev",
                                  "breaker_prev", "loaded")] + \
               [("ticks_in_mode", _U32), ("settle", _U32)]


class In(C.Structure):
    _fields_ = [("breaker_closed", _B), ("start", _B), ("stop", _B), ("estop", _B),
                ("estop_reset", _B), ("control_mode_request", _I32), ("speed", _D),
                ("speed_known", _B), ("power", _D), ("power_known", _B), ("gate_cmd", _D),
                ("freq_setpoint", _D), ("trip", _B), ("start_allowed", _B)]


# Python record field -> C state field (the same state, field for field)
_STATE_MAP = (("mode", "mode"), ("control_mode", "control_mode"), ("events", "events"),
              ("changed", "changed"), ("_start_prev", "start_prev"), ("_stop_prev", "stop_prev"),
              ("_reset_prev", "reset_prev"), ("_breaker_prev", "breaker_prev"),
              ("_loaded", "loaded"), ("_ticks_in_mode", "ticks_in_mode"), ("_settle", "settle"))
_PARAM_NAMES = ("start_release_speed", "start_timeout", "stopped_speed", "load_rejection_power",
                "load_rejection_gate", "load_rejection_band", "load_rejection_settle_time")


@pytest.fixture(scope="module")
def lib(tmp_path_factory):
    so = build_shared(tmp_path_factory.mktemp("gfw_modes"), ["gfw_modes.c"], "gfw_modes",
                      extra=("-Wextra", "-Wconversion", "-Wshadow", "-Wdouble-promotion",
                             "-pedantic"))
    so.gfw_modes_init.argtypes = [C.POINTER(Cfg), C.POINTER(State), C.POINTER(Params),
                                  C.POINTER(C.c_int)]
    so.gfw_modes_init.restype = C.c_int32
    so.gfw_modes_step.argtypes = [C.POINTER(Cfg), C.POINTER(State), C.POINTER(In)]
    so.gfw_modes_step.restype = _I32
    so.gfw_modes_reset.argtypes = [C.POINTER(State)]
    so.gfw_modes_field_name.argtypes = [C.c_int]
    so.gfw_modes_field_name.restype = C.c_char_p
    so.gfw_modes_is_grid.argtypes = [_I32]
    so.gfw_modes_is_grid.restype = _B
    return so


def _c_init(lib, period, control_mode=M.CONTROL_OPENING, **kw):
    p = Params(period=period, control_mode=control_mode,
               **{n: kw.get(n, d) for n, d in zip(_PARAM_NAMES, (0.9, 120.0, 0.05, 0.05, 0.2, 0.01, 2.0))})
    cfg, s, bad = Cfg(), State(), C.c_int(0)
    rc = lib.gfw_modes_init(cfg, s, p, C.byref(bad))
    return rc, lib.gfw_modes_field_name(bad.value).decode(), cfg, s


def _assert_same(py: M.ModeMachine, s: State, cfg: Cfg, where: str) -> None:
    for pn, cn in _STATE_MAP:
        assert getattr(py, pn) == getattr(s, cn), f"{where}: {pn} {getattr(py, pn)!r} != C {cn} {getattr(s, cn)!r}"
    assert (py._start_ticks, py._settle_ticks) == (cfg.start_ticks, cfg.settle_ticks), where


def test_codes_header_matches_codes_py():
    text = (C_DIR / "gfw_codes.h").read_text()
    defs = re.findall(r"^#define\s+GFW_(\w+)\s+(.+?)\s*(?:/\*.*)?$", text, re.M)
    defs = [(n, v) for n, v in defs if n != "CODES_H" and not n.endswith("_NAMES_INIT")]
    assert len(defs) >= 24
    for name, expr in defs:
        value = eval(re.sub(r"(\d+)U\b", r"\1", expr), {})  # noqa: S307 -- our own header
        if name.endswith("_NAMES_COUNT"):      # the generated header sizes each name table
            assert value == len(getattr(codes, name[:-len("_COUNT")])), f"GFW_{name}"
            continue
        assert name in codes.__all__, f"GFW_{name} is not a constant of codes.py"
        assert value == getattr(codes, name), f"GFW_{name} = {value} but codes.{name} = {getattr(codes, name)}"


def test_is_grid_mode(lib):
    for m in range(-2, 12):
        assert lib.gfw_modes_is_grid(m) == M.is_grid_mode(m)


def _random_inputs(rng: random.Random, n: int, kw: dict):
    """A plausible unit: requests pulsed, the breaker toggled now and then, the speed a random
    walk with jumps (onto the thresholds of ``kw`` exactly, too); now and then a NaN, an
    infinity or 1e308 in a measurement."""
    band = kw["load_rejection_band"]
    speed_marks = (0.0, kw["stopped_speed"], kw["start_release_speed"], 1.0, 1.0 + band,
                   1.0 - band, 1.0 + band / 2)
    power_marks = (0.0, kw["load_rejection_power"], 0.5)
    gate_marks = (0.0, kw["load_rejection_gate"], 0.5)
    speed, power, gate = 0.0, 0.0, 0.0
    breaker = estop = False
    start = stop = reset = False
    specials = (math.nan, math.inf, -math.inf, 1e308, -1e308, 0.0, -0.0)
    sigma = 0.05
    for _ in range(n):
        if rng.random() < 0.02:
            sigma = 0.05 if sigma < 0.05 else 0.002  # calm spells: the speed settles in a band
        start = rng.random() < 0.05 if not start else rng.random() < 0.6
        stop = rng.random() < 0.02 if not stop else rng.random() < 0.6
        reset = rng.random() < 0.04 if not reset else rng.random() < 0.5
        if rng.random() < 0.03:
            breaker = not breaker
        if rng.random() < 0.01:
            estop = not estop
        speed = min(max(speed + rng.gauss(0.0, sigma), -0.1), 1.6)
        if rng.random() < 0.5:
            speed = round(speed * 256.0) / 256.0  # on the binary grid of the thresholds
        if rng.random() < 0.03:
            speed = rng.choice(speed_marks)
        power = min(max(power + rng.gauss(0.0, 0.05), -0.2), 1.2)
        if rng.random() < 0.05:
            power = rng.choice(power_marks)
        gate = min(max(gate + rng.gauss(0.0, 0.05), 0.0), 1.0)
        if rng.random() < 0.05:
            gate = rng.choice(gate_marks)
        x0 = 1.0 if rng.random() < 0.8 else 1.0 + rng.choice((0.002, -0.004))
        vals = [speed, power, gate, x0]
        if rng.random() < 0.03:
            vals[rng.randrange(4)] = rng.choice(specials)
        yield dict(breaker_closed=breaker, start=start, stop=stop, estop=estop,
                   estop_reset=reset,
                   control_mode_request=rng.choice((0, 0, 0, 0, 1, 2, 3, -1, 4)),
                   speed=vals[0], speed_known=rng.random() > 0.05, power=vals[1],
                   power_known=rng.random() > 0.1, gate_cmd=vals[2], freq_setpoint=vals[3],
                   trip=rng.random() < 0.005, start_allowed=rng.random() > 0.05)


@pytest.mark.parametrize("seed", range(12))
def test_random_sequences_bit_identical(lib, seed):
    rng = random.Random(seed)
    period = rng.choice((0.01, 0.02, 0.05))
    kw = dict(start_release_speed=rng.choice((0.5, 0.875, 0.9)),
              start_timeout=rng.choice((0.5, 2.0, 120.0)),
              stopped_speed=rng.choice((0.0625, 0.05)), load_rejection_power=0.05,
              load_rejection_gate=0.2,
              load_rejection_band=rng.choice((2.0 ** -7, 2.0 ** -8, 0.01)),
              load_rejection_settle_time=rng.choice((0.0, 0.1, 2.0)))
    cm = rng.choice((1, 2, 3))
    py = M.ModeMachine(period, control_mode=cm, **kw)
    rc, _, cfg, s = _c_init(lib, period, cm, **kw)
    assert rc == 0
    _assert_same(py, s, cfg, "init")
    seen = set()
    for k, inp in enumerate(_random_inputs(rng, 4000, kw)):
        m = py.step(**inp)
        mc = lib.gfw_modes_step(cfg, s, In(**inp))
        assert m == mc, f"step {k}: mode {m} != C {mc} ({inp})"
        _assert_same(py, s, cfg, f"step {k} {inp}")
        seen.add(m)
        if k % 997 == 996:
            py.reset()
            lib.gfw_modes_reset(s)
            _assert_same(py, s, cfg, f"reset at {k}")
    assert len(seen) >= 6, f"the sequence visited only modes {sorted(seen)}"


def test_every_mode_and_event_visited(lib):
    """The random sequences above are not idle: together they reach every mode and every event."""
    modes, events = set(), 0
    for seed in range(12):
        rng = random.Random(seed)
        rng.choice((0.01, 0.02, 0.05))
        kw = dict(start_release_speed=0.9, start_timeout=0.5, stopped_speed=0.05,
                  load_rejection_power=0.05, load_rejection_gate=0.2,
                  load_rejection_band=2.0 ** -7, load_rejection_settle_time=0.1)
        py = M.ModeMachine(0.02, **kw)
        for inp in _random_inputs(rng, 4000, kw):
            modes.add(py.step(**inp))
            events |= py.events
    assert modes == set(range(9))
    assert events == (1 << 11) - 1


def test_load_rejection_band_edges(lib):
    """A load rejection, then the speed exactly on both edges of the end band (outside: the
    settle count restarts), then inside it until NO_LOAD."""
    band = 2.0 ** -7
    kw = dict(load_rejection_band=band, load_rejection_settle_time=0.06)
    py = M.ModeMachine(0.02, **kw)
    rc, _, cfg, s = _c_init(lib, 0.02, **kw)
    base = dict(breaker_closed=False, start=False, stop=False, estop=False, estop_reset=False,
                control_mode_request=0, speed=1.0, speed_known=True, power=0.0, power_known=True,
                gate_cmd=0.5, freq_setpoint=1.0, trip=False, start_allowed=True)
    script = [dict(start=True), {}, dict(breaker_closed=True, power=0.5),
              dict(breaker_closed=True, power=0.5), dict(speed=1.2)]
    script += [dict(speed=v) for v in (1.0, 1.0, 1.0 - band, 1.0, 1.0, 1.0 + band, 1.0, 1.0, 1.0)]
    modes = []
    for k, change in enumerate(script):
        inp = {**base, **change}
        modes.append(py.step(**inp))
        assert lib.gfw_modes_step(cfg, s, In(**inp)) == modes[-1]
        _assert_same(py, s, cfg, f"step {k} {change}")
    assert modes[4:] == [M.MODE_LOAD_REJECTION] * 9 + [M.MODE_NO_LOAD]


def test_tick_counter_saturates_at_32_bits(lib):
    py = M.ModeMachine(0.02, start_timeout=1e6)
    rc, _, cfg, s = _c_init(lib, 0.02, start_timeout=1e6)
    inp = dict(breaker_closed=False, start=False, stop=False, estop=False, estop_reset=False,
               control_mode_request=0, speed=0.0, speed_known=True, power=0.0, power_known=True,
               gate_cmd=0.0, freq_setpoint=1.0, trip=False, start_allowed=True)
    py._ticks_in_mode = 0xFFFFFFFE
    s.ticks_in_mode = 0xFFFFFFFE
    for _ in range(3):
        py.step(**inp)
        lib.gfw_modes_step(cfg, s, In(**inp))
        _assert_same(py, s, cfg, "saturation")
    assert py._ticks_in_mode == 0xFFFFFFFF


_num = st.one_of(st.floats(allow_nan=True, allow_infinity=True),
                 st.sampled_from((0.0, -0.0, 1e-300, 1e308, 5e-324, 0.02, 1.0, 1e9, 1e12)))


@settings(max_examples=400, deadline=None)
@given(period=_num, vals=st.lists(_num, min_size=7, max_size=7),
       cm=st.sampled_from((0, 1, 2, 3, 4, -1)))
def test_validation_names_the_same_setting(lib, period, vals, cm):
    kw = dict(zip(_PARAM_NAMES, vals))
    try:
        py = M.ModeMachine(period, control_mode=cm, **kw)
        py_field = ""
    except ValueError as exc:
        py_field = str(exc).split(" ", 1)[0]
    p = Params(period=period, control_mode=cm, **kw)
    cfg, s, bad = Cfg(), State(), C.c_int(0)
    C.memset(C.byref(cfg), 0x5A, C.sizeof(cfg))
    C.memset(C.byref(s), 0x5A, C.sizeof(s))
    before = bytes(cfg) + bytes(s)
    rc = lib.gfw_modes_init(cfg, s, p, C.byref(bad))
    c_field = lib.gfw_modes_field_name(bad.value).decode()
    assert c_field == py_field
    if py_field:
        assert rc == -2 and bytes(cfg) + bytes(s) == before, "a refused init wrote the record"
    else:
        assert rc == 0
        _assert_same(py, s, cfg, "init")


def test_timeout_beyond_the_32_bit_counter_is_refused():
    """start_timeout / T overflowing the counter (or to inf) is a ValueError naming the setting,
    not an OverflowError in int(ceil(inf))."""
    with pytest.raises(ValueError, match="^start_timeout"):
        M.ModeMachine(0.02, start_timeout=1e308)
    with pytest.raises(ValueError, match="^load_rejection_settle_time"):
        M.ModeMachine(1e-6, start_timeout=1.0, load_rejection_settle_time=1e4)
    M.ModeMachine(1.0, start_timeout=float(M.TICKS_MAX))


def test_null_pointers(lib):
    rc, _, cfg, s = _c_init(lib, 0.02)
    assert lib.gfw_modes_init(None, s, Params(), None) == -1
    assert lib.gfw_modes_step(cfg, None, In()) == M.MODE_EMERGENCY_STOP
    lib.gfw_modes_reset(None)
