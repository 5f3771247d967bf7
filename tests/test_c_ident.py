"""gfw_ident.c (governor_fw/c) against the identification test mode of governor_fw/control/ident_test.py.

Built as a port would be built for the check (tests/support/c_build.py, strict warnings, with
gfw_prbs) and driven through ctypes beside the Python IdentTest the way the law drives it
(governor.py): start / stop commands in random modes, a tick whenever it is busy, the open-loop
gate command, faults inside and outside the abort mask, speed excursions, live reconfigurations,
and NaN, +-inf, 1e308 in the speed, X0 and the gate. After every call the return values and every
field of the record (both PRBS records included) are equal, doubles bit for bit; every event is
reached. A refused configure names the same setting as the Python ValueError and writes nothing."""
from __future__ import annotations

import ctypes as C
import math
import random

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from governor_fw.control import codes
from governor_fw.control import ident_test as I
from tests.support.c_init import python_error
from tests.support.c_tune_records import Ident, IdentParams, assert_ident, build_tune, same

_SPECIALS = (math.nan, math.inf, -math.inf, 1e308, -1e308)
_EVENTS = codes.EV_IDENT_STARTED | codes.EV_IDENT_DONE | codes.EV_IDENT_ABORTED


@pytest.fixture(scope="module")
def lib(tmp_path_factory):
    return build_tune(tmp_path_factory.mktemp("gfw_ident"), rooms=("prbs", "ident"))


def _configure(lib, py, c, **kw):
    """Both records configured alike (the Python outcome: None or its ValueError text) and the
    C status and field name."""
    err = python_error(py.configure, *kw.values())
    bad = C.c_int(-1)
    rc = lib.gfw_ident_configure(C.byref(c), C.byref(IdentParams(**kw)), C.byref(bad))
    return err, rc, lib.gfw_ident_field_name(bad.value).decode()


def _settings(rng: random.Random) -> dict:
    n = rng.choice((3, 3, 4, 7))
    return dict(register_length=n, clock_ticks=rng.choice((1, 2, 3)), amplitude=rng.choice((0.02, 0.0, 0.2)),
                seed=rng.randint(1, (1 << n) - 1), loop=rng.choice((I.LOOP_GATE, I.LOOP_SETPOINT)),
                periods=rng.choice((1, 2, 3, 0, -1)), speed_band=rng.choice((0.05, 2.0 ** -4, 2.0 ** -7, math.nan)),
                fault_mask=codes.GOVERNOR_FAULT_MASK, fault_hold=rng.choice((0, 3, 25, -1)))


def test_construct_is_a_fresh_python_record(lib):
    c = Ident()
    C.memset(C.byref(c), 0xA5, C.sizeof(c))
    lib.gfw_ident_construct(C.byref(c))
    assert_ident(I.IdentTest(), c, "construct")


def _run(lib, seed: int) -> int:
    """One law-like sequence, Python and C compared after every call; the events it raised."""
    rng = random.Random(seed)
    py, c = I.IdentTest(), Ident()
    lib.gfw_ident_construct(C.byref(c))
    assert _configure(lib, py, c, **_settings(rng)) == (None, 0, "")
    assert_ident(py, c, "configure")
    mode = codes.MODE_GRID_POWER
    faults, speed, y_prev, events = 0, 1.0, 0.5, 0
    for k in range(3000):
        if rng.random() < 0.01:
            mode = rng.choice((codes.MODE_NO_LOAD, codes.MODE_GRID_OPENING, codes.MODE_GRID_POWER,
                               codes.MODE_GRID_FREQUENCY, codes.MODE_STOPPED, codes.MODE_LOAD_REJECTION))
        if rng.random() < 0.02:
            faults = rng.choice((0, 0, codes.FAULT_SETPOINT, codes.FAULT_POWER_SIGNAL, codes.FAULT_KERNEL,
                                 codes.FAULT_GATE_FEEDBACK))
        speed = min(max(speed + rng.gauss(0.0, 0.002), 0.9), 1.1) if rng.random() < 0.99 else 1.0
        x0 = 1.0
        if rng.random() < 0.02:     # exactly on an edge of the speed band (binary fractions)
            speed = x0 + rng.choice((1.0, -1.0)) * rng.choice((2.0 ** -4, 2.0 ** -7))
        vals = [speed, x0, y_prev]
        if rng.random() < 0.01:
            vals[rng.randrange(3)] = rng.choice(_SPECIALS)
        if rng.random() < 0.05:
            start = rng.random() < 0.7
            assert py.command(start, mode) == lib.gfw_ident_command(C.byref(c), start, mode)
        if rng.random() < 0.003:
            assert _configure(lib, py, c, **_settings(rng))[1] == 0
        if rng.random() < 0.002:
            py.reset()
            lib.gfw_ident_reset(C.byref(c))
        busy = py.busy
        assert busy == lib.gfw_ident_busy(C.byref(c))
        if busy:
            ev = py.tick(mode, faults, *vals)
            ev_c = lib.gfw_ident_tick(C.byref(c), mode, faults, *vals)
            assert ev == ev_c, f"tick {k}: events {ev:#x} != C {ev_c:#x}"
            events |= ev
        if py.state == I.IDENT_OPEN_LOOP:
            step_max = rng.choice((0.004, 0.0, 1.0, math.nan))
            g = py.gate(vals[2], step_max)
            assert same(g, lib.gfw_ident_gate(C.byref(c), vals[2], step_max)), f"tick {k}: gate"
            y_prev = g if g == g and abs(g) < 2.0 else 0.5
        assert_ident(py, c, f"seed {seed} tick {k}")
    return events


_SEEDS = range(10)


@pytest.fixture(scope="module")
def runs(lib):
    """The events of each seed's sequence (each compared bit for bit while it runs)."""
    out = {}
    for seed in _SEEDS:
        try:
            out[seed] = _run(lib, seed)
        except AssertionError as exc:
            out[seed] = exc
    return out


@pytest.mark.parametrize("seed", _SEEDS)
def test_law_like_sequences_bit_identical(runs, seed):
    if isinstance(runs[seed], AssertionError):
        raise runs[seed]
    assert runs[seed] & codes.EV_IDENT_STARTED, "no test started"


def test_every_event_is_reached(runs):
    events = 0
    for ev in runs.values():
        events |= ev if isinstance(ev, int) else 0
    assert events == _EVENTS


def test_done_after_whole_periods_at_the_bit_count(lib):
    """periods x N bits: the test ends at the tick after the last bit's last tick; the product
    is formed without 32-bit overflow (periods 2^31 - 1 of a 16-bit register)."""
    for periods, n, clock in ((2, 3, 3), (1, 4, 1), (2 ** 31 - 1, 16, 1)):
        py, c = I.IdentTest(), Ident()
        lib.gfw_ident_construct(C.byref(c))
        kw = dict(register_length=n, clock_ticks=clock, amplitude=0.02, seed=1, loop=I.LOOP_SETPOINT,
                  periods=periods, speed_band=0.05, fault_mask=0, fault_hold=0)
        _configure(lib, py, c, **kw)
        assert py.command(True, codes.MODE_NO_LOAD) and lib.gfw_ident_command(C.byref(c), True, codes.MODE_NO_LOAD)
        ticks = min(periods * ((1 << n) - 1) * clock + 2, 500)
        if periods > 10:            # near where a 32-bit product periods N would have wrapped
            assert py.tick(codes.MODE_NO_LOAD, 0, 1.0, 1.0, 0.5) == \
                lib.gfw_ident_tick(C.byref(c), codes.MODE_NO_LOAD, 0, 1.0, 1.0, 0.5)
            py.prbs.bits = c.prbs.bits = (periods * ((1 << n) - 1)) % (1 << 32) - 10
        for k in range(ticks):
            assert py.tick(codes.MODE_NO_LOAD, 0, 1.0, 1.0, 0.5) == \
                lib.gfw_ident_tick(C.byref(c), codes.MODE_NO_LOAD, 0, 1.0, 1.0, 0.5)
            assert_ident(py, c, f"periods {periods} tick {k}")
        assert (py.state == I.IDENT_OFF) == (periods * ((1 << n) - 1) * clock + 1 <= ticks)


def test_fault_counter_bound(lib):
    """A non-mask fault held longer than fault_hold aborts: the count is compared as a signed
    64-bit value (fault_hold may be negative), up to the largest hold."""
    for hold, ticks0 in ((5, 0), (-1, 0), (2 ** 31 - 1, 2 ** 31 - 2)):
        py, c = I.IdentTest(), Ident()
        lib.gfw_ident_construct(C.byref(c))
        kw = dict(register_length=5, clock_ticks=1, amplitude=0.02, seed=3, loop=I.LOOP_SETPOINT, periods=0,
                  speed_band=0.05, fault_mask=codes.GOVERNOR_FAULT_MASK, fault_hold=hold)
        _configure(lib, py, c, **kw)
        py.command(True, codes.MODE_GRID_POWER)
        lib.gfw_ident_command(C.byref(c), True, codes.MODE_GRID_POWER)
        for k in range(10):
            if k == 1:
                py._fault_ticks = c.fault_ticks = ticks0
            f = codes.FAULT_SETPOINT if k > 0 else 0
            assert py.tick(codes.MODE_GRID_POWER, f, 1.0, 1.0, 0.5) == \
                lib.gfw_ident_tick(C.byref(c), codes.MODE_GRID_POWER, f, 1.0, 1.0, 0.5)
            assert_ident(py, c, f"hold {hold} tick {k}")


def test_short_faults_do_not_add_up(lib):
    """Faults of 2 ticks with a good tick between never abort a test with fault_hold 3: the
    count restarts at every good tick."""
    py, c = I.IdentTest(), Ident()
    lib.gfw_ident_construct(C.byref(c))
    kw = dict(register_length=5, clock_ticks=1, amplitude=0.02, seed=3, loop=I.LOOP_SETPOINT, periods=0,
              speed_band=0.05, fault_mask=codes.GOVERNOR_FAULT_MASK, fault_hold=3)
    _configure(lib, py, c, **kw)
    py.command(True, codes.MODE_GRID_POWER)
    lib.gfw_ident_command(C.byref(c), True, codes.MODE_GRID_POWER)
    for k in range(60):
        f = codes.FAULT_POWER_SIGNAL if k % 3 else 0
        assert py.tick(codes.MODE_GRID_POWER, f, 1.0, 1.0, 0.5) == \
            lib.gfw_ident_tick(C.byref(c), codes.MODE_GRID_POWER, f, 1.0, 1.0, 0.5)
        assert_ident(py, c, f"tick {k}")
    assert c.state == I.IDENT_CLOSED_LOOP


_ints = st.one_of(st.integers(-2, 18), st.sampled_from((2 ** 31 - 1, -2 ** 31, 65535, 65536)))
_amps = st.one_of(st.floats(allow_nan=True, allow_infinity=True), st.sampled_from((0.0, -0.0, 1e308, math.inf)))


@settings(max_examples=400, deadline=None)
@given(n=_ints, clock=_ints, amp=_amps, seed=_ints, loop=st.integers(-1, 3))
def test_configure_refuses_like_python_and_writes_nothing(lib, n, clock, amp, seed, loop):
    py, c = I.IdentTest(), Ident()
    C.memset(C.byref(c), 0x5A, C.sizeof(c))
    before = bytes(c)
    err, rc, name = _configure(lib, py, c, register_length=n, clock_ticks=clock, amplitude=amp, seed=seed,
                               loop=loop, periods=3, speed_band=0.05, fault_mask=0, fault_hold=0)
    if err is None:
        assert rc == 0 and name == ""
    else:
        prefix = "ident" if name == "loop" else "prbs"
        assert rc == -2 and err.startswith(f"{prefix} {name}:"), f"C names {name!r}, the Python says {err!r}"
        assert bytes(c) == before, "a refused configure wrote the record"


def test_null_records(lib):
    bad = C.c_int(-1)
    p = IdentParams(register_length=7, clock_ticks=5, amplitude=0.02, seed=1)
    assert lib.gfw_ident_configure(None, C.byref(p), C.byref(bad)) == -1 and bad.value == 0
    c = Ident()
    assert lib.gfw_ident_configure(C.byref(c), None, None) == -1
    assert not lib.gfw_ident_command(None, True, codes.MODE_NO_LOAD)
    assert not lib.gfw_ident_busy(None)
    assert lib.gfw_ident_tick(None, codes.MODE_NO_LOAD, 0, 1.0, 1.0, 0.5) == 0
    assert lib.gfw_ident_gate(None, 0.25, 0.01) == 0.25
    lib.gfw_ident_reset(None)
    lib.gfw_ident_construct(None)
    assert lib.gfw_ident_field_name(77) == b""
