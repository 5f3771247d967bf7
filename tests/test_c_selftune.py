"""gfw_selftune.c (governor_fw/c) against the self-tuning governor of governor_fw/control/selftune.py.

Built as a port would be built for the check (tests/support/c_build.py, strict warnings, with
gfw_rls, gfw_prbs and gfw_tuning) and driven through ctypes beside the Python SelfTuner with the
same samples: a linear unit (tests/support/unit_models.LinearUnit) excited by a telegraph
command, with idle ticks, resets, PRBS reconfigurations, odd power droops and NaN, +-inf, 1e308
in the measurements. After every tick the return value and every field of the record (both
estimators, the PRBS, the block, the filters, the model and the targets) are equal, doubles bit
for bit, and the runs reach confident retunes. A refused configure names the same setting as the
Python ValueError and writes nothing, in C and (since the fix) in Python."""
from __future__ import annotations

import copy
import ctypes as C
import functools
import math
import random

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from governor_fw.control import selftune as S
from tests.support.c_tune_records import SELFTUNE_SETTINGS, Selftune, SelftuneParams, assert_selftune, build_tune
from tests.support.unit_models import LinearUnit

_DEFAULTS = dict(enabled=True, period=0.02, forgetting=0.98, decimation=5, excitation_min=1e-6,
                 covariance_max=0.01, min_updates=20, zeta=0.8, servo_time=0.55, kp_min=0.2, kp_max=20.0,
                 ki_min=0.2, ki_max=40.0, step_max=0.05, prbs_amplitude=0.0, prbs_clock=25)
_SPECIALS = (math.nan, math.inf, -math.inf, 1e308, -1e308)


@pytest.fixture(scope="module")
def lib(tmp_path_factory):
    return build_tune(tmp_path_factory.mktemp("gfw_selftune"), rooms=("prbs", "rls", "tuning", "selftune"))


def _pair(lib, **kw):
    args = _DEFAULTS | kw
    py = S.SelfTuner()
    py.configure(**args)
    c = Selftune()
    lib.gfw_selftune_construct(C.byref(c))
    bad = C.c_int(-1)
    assert lib.gfw_selftune_configure(C.byref(c), C.byref(SelftuneParams(**args)), C.byref(bad)) == 0
    assert bad.value == 0
    return py, c


def test_construct_is_a_fresh_python_record(lib):
    c = Selftune()
    C.memset(C.byref(c), 0xA5, C.sizeof(c))
    lib.gfw_selftune_construct(C.byref(c))
    assert_selftune(S.SelfTuner(), c, "construct")


@pytest.mark.parametrize("seed", range(6))
def test_closed_runs_bit_identical(lib, seed):
    rng = random.Random(seed)
    kw = dict(forgetting=rng.choice((0.98, 0.95, 1.0)), decimation=rng.choice((5, 1, 3, 8)),
              min_updates=rng.choice((20, 5, 60)), covariance_max=rng.choice((0.01, 1.0, 1e-9)),
              kp_max=rng.choice((20.0, 3.0)), ki_min=rng.choice((0.2, 18.0)),
              zeta=rng.choice((0.8, 1.0, 0.3)), prbs_amplitude=rng.choice((0.0, 0.02, 0.1)),
              prbs_clock=rng.choice((25, 1, 7)))
    if seed == 0:
        kw = dict(forgetting=0.98)           # the defaults: confident retunes
    py, c = _pair(lib, **kw)
    assert_selftune(py, c, "configure")
    unit = LinearUnit(seed=seed + 1)
    level, droop, retunes = 0.0, 0.04, 0
    odd = seed > 0                           # seed 0: a clean run of the defaults
    for k in range(2500):
        if k % 25 == 0:
            level = 0.02 * (1.0 if rng.random() < 0.5 else -1.0)
        y, h, p = unit.step(unit.y0 + level)
        if odd and rng.random() < 0.004:
            y, h, p = [rng.choice(_SPECIALS) if rng.random() < 0.5 else v for v in (y, h, p)]
        if odd and rng.random() < 0.01:
            droop = rng.choice((0.04, 0.04, 0.0, -0.04, math.nan, 5e-324, 0.5))
        r = rng.random() if odd else 1.0
        if r < 0.003:
            py.idle()
            lib.gfw_selftune_idle(C.byref(c))
        elif r < 0.004:
            py.reset()
            lib.gfw_selftune_reset(C.byref(c))
        elif r < 0.005:
            amp, clock = rng.choice((0.0, 0.01, 0.1)), rng.choice((1, 25))
            py.configure_prbs(amp, clock)
            assert lib.gfw_selftune_configure_prbs(C.byref(c), amp, clock, None) == 0
        else:
            want = py.tick(y, h, p, droop)
            got = lib.gfw_selftune_tick(C.byref(c), y, h, p, droop)
            assert want == got, f"tick {k}: {want} != C {got}"
            retunes += want
        assert_selftune(py, c, f"seed {seed} tick {k}")
    if seed == 0:
        assert retunes > 10 and py.turbine.updates > 100, "the defaults never reached a confident model"


def test_subnormal_power_droop_gives_no_rule_in_both(lib):
    """e_p K underflowing to 0 (e_p subnormal, K < 0.5) skips the rule: the Python raised
    ZeroDivisionError there before. With K > 0.5 the same e_p gives an infinite Ki, clamped."""
    for e_y, droop, confident_after in ((0.3, 5e-324, False), (0.565, 5e-324, True), (0.3, 1e-320, True)):
        py, c = _pair(lib)
        unit = LinearUnit(e_y=e_y)
        confident = 0
        for k in range(3000):
            y, h, p = unit.step(unit.y0 + (0.02 if (k // 25) % 2 else -0.02))
            ep = droop if k > 1500 else 0.04
            want = py.tick(y, h, p, ep)
            assert want == lib.gfw_selftune_tick(C.byref(c), y, h, p, ep)
            confident += want and k > 1500
        assert_selftune(py, c, f"e_y {e_y} e_p {droop}")
        assert (confident > 0) == confident_after and py.turbine.updates > 200
        if confident_after:
            assert (py.kp_target, py.ki_target) == (py.kp_max, py.ki_max)


def test_retune_counter_wraps(lib):
    py, c = _pair(lib)
    py.retunes = c.retunes = 0xFFFFFFFF
    unit = LinearUnit()
    for k in range(3000):
        y, h, p = unit.step(unit.y0 + (0.02 if (k // 25) % 2 else -0.02))
        assert py.tick(y, h, p, 0.04) == lib.gfw_selftune_tick(C.byref(c), y, h, p, 0.04)
    assert_selftune(py, c, "wrap")
    assert 0 < py.retunes < 3000


@functools.lru_cache(maxsize=1)
def _trained_once() -> S.SelfTuner:
    py = S.SelfTuner()
    py.configure(**_DEFAULTS)
    unit = LinearUnit()
    for k in range(120):
        py.tick(*unit.step(unit.y0 + (0.02 if (k // 10) % 2 else -0.02)), 0.04)
    assert py.turbine.updates > 0
    return py


def _trained() -> S.SelfTuner:
    """A Python self-tuner after some estimator steps (so a reset would show)."""
    return copy.deepcopy(_trained_once())


_num = st.one_of(st.floats(allow_nan=True, allow_infinity=True),
                 st.sampled_from((0.0, -0.0, 0.5, 1.0, 0.4999, 1.0000000000000002, 0.1, 0.10000000000000002,
                                  5e-324, 1e308, math.nan, math.inf)))
_int = st.one_of(st.integers(-2, 3), st.sampled_from((2 ** 31 - 1, -2 ** 31)))
_doubles = [n for n in SELFTUNE_SETTINGS if n not in ("enabled", "decimation", "min_updates", "prbs_clock")]


@settings(max_examples=500, deadline=None)
@given(bad=st.lists(st.sampled_from(SELFTUNE_SETTINGS[1:]), min_size=1, max_size=3, unique=True),
       nums=st.lists(_num, min_size=3, max_size=3), ints=st.lists(_int, min_size=3, max_size=3),
       enabled=st.booleans())
def test_configure_refuses_like_python_and_writes_nothing(lib, bad, nums, ints, enabled):
    args = dict(_DEFAULTS, enabled=enabled)
    for i, name in enumerate(bad):
        args[name] = nums[i] if name in _doubles else ints[i]
    py = _trained()
    py_before = copy.deepcopy({n: getattr(py, n) for n in S.SelfTuner.__slots__
                               if n not in ("turbine", "column", "prbs")})
    py_records = [copy.deepcopy([getattr(r, n) for n in type(r).__slots__]) for r in (py.turbine, py.column, py.prbs)]
    try:
        py.configure(**args)
        err = None
    except ValueError as exc:
        err = str(exc)
    c = Selftune()
    C.memset(C.byref(c), 0x5A, C.sizeof(c))
    before = bytes(c)
    f = C.c_int(-1)
    rc = lib.gfw_selftune_configure(C.byref(c), C.byref(SelftuneParams(**args)), C.byref(f))
    name = lib.gfw_selftune_field_name(f.value).decode()
    if err is None:
        assert rc == 0 and name == ""
    else:
        prefix = "rls" if name == "forgetting" else "selftune"
        assert rc in (-2, -3) and err.startswith(f"{prefix} {name}:"), f"C names {name!r}, the Python says {err!r}"
        assert bytes(c) == before, "a refused configure wrote the C record"
        assert {n: getattr(py, n) for n in py_before} == py_before, "a refused configure wrote the Python record"
        assert [[getattr(r, n) for n in type(r).__slots__] for r in (py.turbine, py.column, py.prbs)] == py_records


def test_configure_prbs_refuses_like_python(lib):
    py, c = _pair(lib)
    for amp, clock in ((0.2, 5), (math.nan, 5), (-0.0, 0), (0.05, -3), (0.1, 1), (-1e-9, 1)):
        before = bytes(c)
        try:
            py.configure_prbs(amp, clock)
            err = None
        except ValueError as exc:
            err = str(exc)
        f = C.c_int(-1)
        rc = lib.gfw_selftune_configure_prbs(C.byref(c), amp, clock, C.byref(f))
        name = lib.gfw_selftune_field_name(f.value).decode()
        if err is None:
            assert rc == 0
            assert_selftune(py, c, f"prbs {amp} {clock}")
        else:
            assert rc == -2 and err.startswith(f"selftune {name}:") and bytes(c) == before


def test_null_records(lib):
    f = C.c_int(-1)
    assert lib.gfw_selftune_configure(None, C.byref(SelftuneParams(**_DEFAULTS)), C.byref(f)) == -1
    assert f.value == 0
    c = Selftune()
    assert lib.gfw_selftune_configure(C.byref(c), None, None) == -1
    assert lib.gfw_selftune_configure_prbs(None, 0.0, 1, None) == -1
    assert not lib.gfw_selftune_tick(None, 0.5, 1.0, 0.3, 0.04)
    lib.gfw_selftune_reset(None)
    lib.gfw_selftune_idle(None)
    lib.gfw_selftune_construct(None)
    assert lib.gfw_selftune_field_name(99) == b""
