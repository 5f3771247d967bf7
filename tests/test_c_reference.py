"""C99 reference of the PID kernels (governor_fw/c) against the golden vectors.

The C file is compiled with the system compiler exactly as a port would be
built for the check (``cc -std=c99 -O2 -ffp-contract=off -Wall -Werror``)
into a temporary directory, loaded with ctypes and replayed on every stored
vector: outputs and observable state must match bit for bit, in double and
in fixed point.
"""

from __future__ import annotations

import ctypes as C
import math
import random

import pytest

from governor_fw.control import pid_fixed as pf
from governor_fw.control.pid import pid_coefficients
from tests.golden import generate as g
from tests.support.c_build import build_shared



class Coef(C.Structure):
    _fields_ = [("m", C.c_int32), ("s", C.c_int32)]


_D = C.c_double
_I32 = C.c_int32
_INT = C.c_int


class Core(C.Structure):
    _fields_ = [(n, _D) for n in ("kp", "ki", "kd", "period", "out_min", "out_max", "dmax",
                                  "e_prev", "de_prev")] + \
               [("fault", _INT), ("fresh", _INT)]


class Pos(C.Structure):
    _fields_ = [("core", Core), ("integral", _D), ("output", _D)]


class Inc(C.Structure):
    _fields_ = [("core", Core), ("accumulator", _D)]


class Pse(C.Structure):
    _fields_ = [("y0", Pos), ("follow_band", _D)]


class CoreQ(C.Structure):
    _fields_ = [("kp", Coef), ("ki", Coef), ("kd", Coef), ("period", _D)] + \
               [(n, _I32) for n in ("out_min", "out_max", "dmax", "e_prev", "de_prev")] + \
               [("fault", _INT), ("fresh", _INT)]


class PosQ(C.Structure):
    _fields_ = [("core", CoreQ), ("integral", _I32), ("output", _I32)]


class IncQ(C.Structure):
    _fields_ = [("core", CoreQ), ("accumulator", _I32)]


class PseQ(C.Structure):
    _fields_ = [("y0", PosQ), ("follow_band", _I32)]


# form, arith -> (C prefix, record type, signal ctype)
KINDS = {
    ("positional", "double"): ("gpid_pos", Pos, _D),
    ("incremental", "double"): ("gpid_inc", Inc, _D),
    ("pseudo", "double"): ("gpid_pse", Pse, _D),
    ("positional", "fixed"): ("gpid_pos_q", PosQ, _I32),
    ("incremental", "fixed"): ("gpid_inc_q", IncQ, _I32),
    ("pseudo", "fixed"): ("gpid_pse_q", PseQ, _I32),
}
SIZE_INDEX = [("positional", "double"), ("incremental", "double"), ("pseudo", "double"),
              ("positional", "fixed"), ("incremental", "fixed"), ("pseudo", "fixed")]


@pytest.fixture(scope="module")
def lib(tmp_path_factory):
    so = build_shared(tmp_path_factory.mktemp("gpid"), ["governor_pid.c"], "governor_pid")
    for (form, arith), (pre, rec, sig) in KINDS.items():
        P = C.POINTER(rec)
        n_limits = 4 if form == "pseudo" else 3
        getattr(so, pre + "_init").argtypes = [P] + [_D] * (4 + n_limits)
        getattr(so, pre + "_init").restype = _INT
        getattr(so, pre + "_reset").argtypes = [P]
        getattr(so, pre + "_reset").restype = None
        getattr(so, pre + "_set_gains").argtypes = [P, _D, _D, _D]
        getattr(so, pre + "_set_gains").restype = _INT
        getattr(so, pre + "_track").argtypes = [P, sig]
        getattr(so, pre + "_track").restype = None
        getattr(so, pre + "_step").argtypes = [P] + [sig] * (2 if form == "pseudo" else 1)
        getattr(so, pre + "_step").restype = sig
    so.gpid_sat32.argtypes = [C.c_int64]
    so.gpid_sat32.restype = _I32
    so.gpid_mulq.argtypes = [Coef, _I32]
    so.gpid_mulq.restype = _I32
    so.gpid_to_q.argtypes = [_D]
    so.gpid_to_q.restype = _I32
    so.gpid_coef_q.argtypes = [_D, C.POINTER(Coef)]
    so.gpid_coef_q.restype = _INT
    so.gpid_sizeof.argtypes = [_INT]
    so.gpid_sizeof.restype = _INT
    return so


def test_record_layout_matches_ctypes_mirror(lib):
    for i, key in enumerate(SIZE_INDEX):
        assert lib.gpid_sizeof(i) == C.sizeof(KINDS[key][1]), key
    assert lib.gpid_sizeof(6) == C.sizeof(Coef)


def _c_state(form: str, arith: str, s) -> list:
    if form == "pseudo":
        s = s.y0                    # the command is the positional law's output
    f = 1 if s.core.fault else 0
    if form == "incremental":
        return [g.enc(arith, s.accumulator), f]
    return [g.enc(arith, s.output), g.enc(arith, s.integral), f]


def run_c(lib, form: str, arith: str, case: dict) -> list:
    pre, rec, _sig = KINDS[(form, arith)]
    p = g.decode_params(case["params"])
    s = rec()
    args = [p[k] for k in g.PARAM_KEYS] + ([p["follow_band"]] if form == "pseudo" else [])
    rc = getattr(lib, pre + "_init")(C.byref(s), *args)
    assert rc == 0, f"{case['name']}: {pre}_init returned {rc}"
    out = []
    for name, a, _res, _state in case["ops"]:
        vals = g.decode_args(arith, name, a)
        r = None
        if name == "step":
            r = getattr(lib, pre + "_step")(C.byref(s), *vals)
        elif name == "set_gains":
            rc = getattr(lib, pre + "_set_gains")(C.byref(s), *vals)
            assert rc == 0
        elif name == "track":
            getattr(lib, pre + "_track")(C.byref(s), vals[0])
        elif name == "reset":
            getattr(lib, pre + "_reset")(C.byref(s))
        out.append([name, a, None if r is None else g.enc(arith, r), _c_state(form, arith, s)])
    return out


@pytest.mark.parametrize("arith", g.ARITHS)
@pytest.mark.parametrize("form", g.FORMS)
def test_c_matches_golden_bit_for_bit(lib, form, arith):
    doc = g.load(form, arith)
    n_ops = 0
    for case in doc["cases"]:
        got = run_c(lib, form, arith, case)
        for i, (want, have) in enumerate(zip(case["ops"], got)):
            assert have == want, f"{form}/{arith} case {case['name']!r} op {i}: C {have} != golden {want}"
        n_ops += len(got)
    assert n_ops > 1000


def test_c_fixed_helpers_match_python(lib):
    rng = random.Random(7)
    edges = [0, 1, -1, pf.Q_MAX, -pf.Q_MAX, pf.Q_MAX + 1, -pf.Q_MAX - 1, 2**40, -2**40,
             2**62, -2**62]
    for x in edges + [rng.randint(-2**63, 2**63 - 1) for _ in range(500)]:
        assert lib.gpid_sat32(x) == pf.sat32(x), x
    coefs = [0.0, 1.0, -1.0, 2.0, 0.002, 1e-5, -3e-7, 1000.0, 5000.0, 1e-12, 3e-20,
             2.0**29 * 1.5, 0.1, 1.0 / 3.0]
    coefs += [rng.uniform(-50, 50) for _ in range(200)] + [10 ** rng.uniform(-12, 4) for _ in range(200)]
    for c in coefs:
        cq = Coef()
        assert lib.gpid_coef_q(c, C.byref(cq)) == 0, c
        m, sh = pf.coef_q(c)
        assert (cq.m, cq.s) == (m, sh), c
        for x in [0, 1, -1, pf.Q_MAX, -pf.Q_MAX] + [rng.randint(-pf.Q_MAX, pf.Q_MAX) for _ in range(20)]:
            assert lib.gpid_mulq(cq, x) == pf.mulq(m, sh, x), (c, x)
    for c in (2.0**30, -2.0**31, math.inf, math.nan):
        cq = Coef()
        assert lib.gpid_coef_q(c, C.byref(cq)) != 0, c
        with pytest.raises(ValueError):
            pf.coef_q(c)
    xs = [0.0, -0.0, 1.0, -1.0, 3.999999999, -3.999999999, 4.0, -4.0, 1e300, -1e300, 0.5 * pf.LSB,
          -0.5 * pf.LSB, 1.5 * pf.LSB, math.inf, -math.inf, math.nan]
    xs += [rng.uniform(-5, 5) for _ in range(500)]
    for x in xs:
        assert lib.gpid_to_q(x) == pf.to_q(x), x


def test_c_arithmetic_shift_rounds_half_up(lib):
    one = Coef(1 << 29, 30)          # 0.5
    assert lib.gpid_mulq(one, 3) == 2     # 1.5 -> 2
    assert lib.gpid_mulq(one, -3) == -1   # -1.5 -> -1 (half up, not away from zero)
    assert lib.gpid_mulq(one, -5) == -2


BAD_CONFIGS = [
    dict(kp=math.nan), dict(kp=math.inf), dict(ti=0.0), dict(ti=-1.0), dict(ti=math.nan),
    dict(td=-0.1), dict(td=math.inf), dict(td=math.nan), dict(period=0.0), dict(period=-0.02),
    dict(period=math.inf), dict(period=math.nan), dict(out_min=1.0, out_max=0.0),
    dict(out_min=math.nan), dict(out_max=math.nan), dict(out_min=math.inf),
    dict(out_max=-math.inf), dict(rate_max=0.0), dict(rate_max=-1.0), dict(rate_max=math.nan),
    dict(kp=1e307, td=100.0), dict(kp=1e308, ti=1e-300),     # KD / KI overflow
]


@pytest.mark.parametrize("arith", g.ARITHS)
@pytest.mark.parametrize("form", g.FORMS)
def test_c_rejects_what_python_rejects(lib, form, arith):
    pre, rec, _ = KINDS[(form, arith)]
    base = dict(kp=2.0, ti=5.0, td=0.5, period=0.02, out_min=-math.inf, out_max=math.inf,
                rate_max=math.inf, follow_band=math.inf)
    bad = list(BAD_CONFIGS)
    if form == "pseudo":
        bad += [dict(follow_band=0.0), dict(follow_band=-1.0), dict(follow_band=math.nan)]
    if arith == "fixed":
        bad += [dict(out_max=4.0), dict(out_min=-5.0), dict(rate_max=1e-9), dict(kp=2.0**31)]
    for over in bad:
        p = {**base, **over}
        s = rec()
        args = [p[k] for k in g.PARAM_KEYS] + ([p["follow_band"]] if form == "pseudo" else [])
        assert getattr(lib, pre + "_init")(C.byref(s), *args) < 0, over
        with pytest.raises(ValueError):
            g.make_kernel(form, arith, p)
    # set_gains refuses bad gains and leaves the record untouched
    p = base
    s = rec()
    args = [p[k] for k in g.PARAM_KEYS] + ([p["follow_band"]] if form == "pseudo" else [])
    assert getattr(lib, pre + "_init")(C.byref(s), *args) == 0
    before = bytes(s)
    for kp, ti, td in [(math.nan, 1.0, 0.0), (1.0, 0.0, 0.0), (1.0, 1.0, -1.0), (1e307, 1.0, 100.0),
                       (1e308, 1e-300, 0.0)]:
        assert getattr(lib, pre + "_set_gains")(C.byref(s), kp, ti, td) < 0
    assert bytes(s) == before


def test_c_coefficients_equal_python(lib):
    s = Pos()
    assert lib.gpid_pos_init(C.byref(s), 2.7, 3.3, 0.7, 0.01, -math.inf, math.inf, math.inf) == 0
    assert (s.core.kp, s.core.ki, s.core.kd) == pid_coefficients(2.7, 3.3, 0.7, 0.01)
