"""The derivative on measurement of the double C kernels (governor_pid.c: gpid_*_init_dm,
gpid_*_step_dm) against pid.py's ``derivative_filter=N``, bit for bit.

The three forms are driven through ctypes beside the Python kernels with the same seeded random
sequences: errors and measurements (random walks, set-point steps), the stroke of the pseudo
form, NaN / +-inf / 1e308 in any input, track(), set_gains() (valid and refused), reset(), with
and without limits. After every call the output and every field of the record (the core with
m(k-1), D(k-1), a and (1 - a) KD, the integral, the output / accumulator / command) are equal.
Init refuses what the Python refuses (derivative_filter NaN, infinite, <= 0) and writes nothing;
the plain init and step stay the derivative on the error (the golden vectors:
tests/test_c_reference.py)."""
from __future__ import annotations

import ctypes as C
import math
import random
import struct

import pytest

from governor_fw.control.pid import IncrementalPID, PositionalPID, PseudoIncrementalPID
from tests.support.c_pid_records import DERIVATIVE_FIELDS, Inc, Pos, Pse, build_lib

_D = C.c_double
_CORE = ("kp", "ki", "kd", "period", "out_min", "out_max", "dmax", "e_prev", "de_prev", "fault",
         "fresh") + DERIVATIVE_FIELDS
_SPECIALS = (math.nan, math.inf, -math.inf, 1e308, -1e308)
_FORMS = {"positional": ("gpid_pos", Pos, PositionalPID), "incremental": ("gpid_inc", Inc, IncrementalPID),
          "pseudo": ("gpid_pse", Pse, PseudoIncrementalPID)}


@pytest.fixture(scope="module")
def lib(tmp_path_factory):
    so = build_lib(tmp_path_factory.mktemp("gpid_dm"))
    for form, (pre, rec, _) in _FORMS.items():
        P = C.POINTER(rec)
        n = 9 if form == "pseudo" else 8
        fn = getattr(so, pre + "_init_dm")
        fn.argtypes = [P] + [_D] * n
        fn.restype = C.c_int32
        fn = getattr(so, pre + "_step_dm")
        fn.argtypes = [P] + [_D] * (3 if form == "pseudo" else 2)
        fn.restype = _D
    return so


def _same(a, b) -> bool:
    if isinstance(a, float):
        return (a != a and b != b) or struct.pack("<d", a) == struct.pack("<d", b)
    return a == b


def _assert_same(form: str, py, c, where: str) -> None:
    core = c.y0.core if form == "pseudo" else c.core
    for n in _CORE:
        assert _same(getattr(py, n), getattr(core, n)), f"{where}: {n} {getattr(py, n)!r} != C {getattr(core, n)!r}"
    if form == "incremental":
        assert _same(py.accumulator, c.accumulator), f"{where}: accumulator"
    elif form == "positional":
        assert _same(py.integral, c.integral) and _same(py.output, c.output), f"{where}: integral/output"
    else:
        assert _same(py.integral, c.y0.integral) and _same(py.command, c.y0.output), f"{where}: integral/command"
        assert _same(py.follow_band, c.follow_band)


def _make(lib, form, kp, ti, td, period, limits, n, band):
    pre, rec, cls = _FORMS[form]
    kw = dict(limits, derivative_filter=n)
    if form == "pseudo":
        kw["follow_band"] = band
    try:
        py = cls(kp, ti, td, period, **kw)
    except ValueError as exc:
        py = exc
    c = rec()
    C.memset(C.byref(c), 0xA5, C.sizeof(c))
    before = bytes(c)
    args = [kp, ti, td, period, limits["out_min"], limits["out_max"], limits["rate_max"]]
    args += [band] if form == "pseudo" else []
    rc = getattr(lib, pre + "_init_dm")(C.byref(c), *args, 0.0 if n is None else n)
    return py, c, rc, before


@pytest.mark.parametrize("seed", range(6))
@pytest.mark.parametrize("form", list(_FORMS))
def test_random_sequences_bit_identical(lib, form, seed):
    rng = random.Random(seed * 7 + len(form))
    pre = _FORMS[form][0]
    kp = rng.choice((2.2, 0.5, 8.0))
    ti = rng.choice((5.5, math.inf, 0.3))
    td = rng.choice((0.4545, 0.0, 2.0))
    period = rng.choice((0.02, 0.01, 0.1))
    n = rng.choice((8.0, 1.0, 20.0, 0.5))
    limits = rng.choice((dict(out_min=-math.inf, out_max=math.inf, rate_max=math.inf),
                         dict(out_min=0.0, out_max=1.0, rate_max=0.5)))
    band = rng.choice((math.inf, 0.05))
    py, c, rc, _ = _make(lib, form, kp, ti, td, period, limits, n, band)
    assert rc == 0
    _assert_same(form, py, c, "init")
    step = getattr(lib, pre + "_step_dm")
    e_base, m, y = 0.0, 0.0, 0.3
    for k in range(1500):
        m += rng.gauss(0.0, 1e-3)
        if rng.random() < 0.01:
            e_base = rng.choice((0.0, 0.01, -0.02, 0.1))      # a set-point step
        e = e_base - m + rng.gauss(0.0, 1e-4)
        y = min(max(y + rng.gauss(0.0, 0.01), -0.1), 1.1)
        vals = [e, m, y]
        if rng.random() < 0.02:
            vals[rng.randrange(3)] = rng.choice(_SPECIALS)
        r = rng.random()
        if r < 0.01:
            py.track(vals[2])
            getattr(lib, pre + "_track")(C.byref(c), vals[2])
        elif r < 0.02:
            g = (rng.choice((2.2, 1.0, math.nan)), rng.choice((5.5, math.inf, 0.0)), rng.choice((0.4545, 0.0, -1.0)))
            try:
                py.set_gains(*g)
                ok = True
            except ValueError:
                ok = False
            before = bytes(c)
            rc = getattr(lib, pre + "_set_gains")(C.byref(c), *g)
            assert (rc == 0) == ok, f"set_gains{g}: C {rc}"
            if not ok:
                assert bytes(c) == before
        elif r < 0.022:
            py.reset()
            getattr(lib, pre + "_reset")(C.byref(c))
        if form == "pseudo":
            want = py.step(vals[0], vals[2], vals[1])
            got = step(C.byref(c), vals[0], vals[2], vals[1])
        else:
            want = py.step(vals[0], vals[1])
            got = step(C.byref(c), vals[0], vals[1])
        assert _same(want, got), f"step {k}: {want!r} != C {got!r} ({vals})"
        _assert_same(form, py, c, f"{form} seed {seed} step {k}")


@pytest.mark.parametrize("form", list(_FORMS))
def test_init_refuses_the_filter_like_python_and_writes_nothing(lib, form):
    free = dict(out_min=-math.inf, out_max=math.inf, rate_max=math.inf)
    cases = [(n, None) for n in (math.nan, math.inf, -math.inf, -1.0, -5e-324)]
    cases += [(8.0, dict(kp=1e307, td=100.0)), (math.nan, dict(kp=1e307, td=100.0)),
              (math.nan, dict(rate_max=0.0)), (5e-324, None), (1e308, None)]
    for n, over in cases:
        p = dict(kp=2.0, ti=5.0, td=0.5, period=0.02, **free) | (over or {})
        lim = {k: p[k] for k in free}
        py, c, rc, before = _make(lib, form, p["kp"], p["ti"], p["td"], p["period"], lim, n, 0.05)
        if isinstance(py, ValueError):
            assert rc < 0 and bytes(c) == before, (n, over, rc)
            assert (rc == -10) == ("derivative_filter" in str(py)), (n, over, rc, str(py))
        else:
            assert rc == 0, (n, over)
            _assert_same(form, py, c, f"N {n}")


@pytest.mark.parametrize("form", list(_FORMS))
def test_plain_init_is_the_derivative_on_the_error(lib, form):
    """gpid_*_init and *_step are *_init_dm with N = 0 and m = 0: pid.py without a filter."""
    pre, rec, cls = _FORMS[form]
    kw = dict(follow_band=0.05) if form == "pseudo" else {}
    py = cls(2.2, 5.5, 0.4545, 0.02, **kw)
    c = rec()
    args = [2.2, 5.5, 0.4545, 0.02, -math.inf, math.inf, math.inf] + ([0.05] if form == "pseudo" else [])
    assert getattr(lib, pre + "_init")(C.byref(c), *args) == 0
    rng = random.Random(1)
    for k in range(300):
        e, y = rng.gauss(0.0, 0.01), 0.3
        want = py.step(e, y) if form == "pseudo" else py.step(e)
        got = getattr(lib, pre + "_step")(C.byref(c), *((e, y) if form == "pseudo" else (e,)))
        assert _same(want, got)
        _assert_same(form, py, c, f"plain step {k}")
    assert py.d_filter == 0.0 and py.d_state == 0.0


def test_null_records(lib):
    assert lib.gpid_pos_init_dm(None, 1.0, 1.0, 0.0, 0.02, -1.0, 1.0, 1.0, 8.0) == -9
    assert lib.gpid_inc_step_dm(None, 1.0, 1.0) == 0.0
    assert lib.gpid_pse_step_dm(None, 1.0, 0.5, 1.0) == 0.0
