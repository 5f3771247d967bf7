"""C99 reference of the PID kernels (governor_fw/c) against the golden vectors.

The three kernel files (double, float32, Q2.29 integer-only) are compiled
with the system compiler exactly as a port would be built for the check
(``cc -std=c99 -O2 -ffp-contract=off -Wall -Werror``) into a temporary
directory, loaded with ctypes and replayed on every stored vector: outputs
and observable state must match bit for bit in every number format.  The
fixed-point kernels take their configuration precomputed
(:mod:`tests.golden.qconfig`), as a target build does.
"""

from __future__ import annotations

import ctypes as C
import math
import random

import pytest

from governor_fw.control import pid_fixed as pf
from governor_fw.control.pid import pid_coefficients
from tests.golden import generate as g
from tests.golden import qconfig
from tests.support.c_pid_records import KINDS, SIZE_INDEX, Coef, ConfigQ, GainsQ, Pos, build_lib


@pytest.fixture(scope="module")
def lib(tmp_path_factory):
    return build_lib(tmp_path_factory.mktemp("gpid"))


@pytest.fixture(scope="module")
def lib_halves(tmp_path_factory):
    """The fixed-point product from 16-bit halves (the ARMv6-M code path), on the host."""
    return build_lib(tmp_path_factory.mktemp("gpid_halves"), ["-DGPID_MUL32_HALVES=1"])


def config_of(form: str, p: dict) -> ConfigQ:
    kw = {k: p[k] for k in ("out_min", "out_max", "rate_max")}
    if form == "pseudo":
        kw["follow_band"] = p["follow_band"]
    return config_struct(qconfig.config_q(form, p["kp"], p["ti"], p["td"], p["period"], **kw))


def config_struct(cfg: dict) -> ConfigQ:
    return ConfigQ(gains_struct(cfg["gains"]), cfg["out_min"], cfg["out_max"], cfg["dmax"],
                   cfg["follow_band"])


def gains_struct(gains) -> GainsQ:
    return GainsQ(*(Coef(m, s) for m, s in gains))


def test_record_layout_matches_ctypes_mirror(lib):
    for i, rec in SIZE_INDEX.items():
        answers = [lib.gpid_sizeof(i), lib.gpid_sizeof_f(i), lib.gpid_sizeof_q(i)]
        assert [a for a in answers if a != -1] == [C.sizeof(rec)], (i, rec)


def _c_state(form: str, arith: str, s) -> list:
    if form == "pseudo":
        s = s.y0                    # the command is the positional law's output
    f = 1 if s.core.fault else 0
    if form == "incremental":
        return [g.enc(arith, s.accumulator), f]
    return [g.enc(arith, s.output), g.enc(arith, s.integral), f]


def _init_args(form: str, arith: str, p: dict) -> list:
    if arith == "fixed":
        return [C.byref(config_of(form, p))]
    return [p[k] for k in g.PARAM_KEYS] + ([p["follow_band"]] if form == "pseudo" else [])


def run_c(lib, form: str, arith: str, case: dict) -> list:
    pre, rec, _sig = KINDS[(form, arith)]
    p = g.decode_params(case["params"])
    s = rec()
    rc = getattr(lib, pre + "_init")(C.byref(s), *_init_args(form, arith, p))
    assert rc == 0, f"{case['name']}: {pre}_init returned {rc}"
    out = []
    for name, a, _res, _state in case["ops"]:
        vals = g.decode_args(arith, name, a)
        r = None
        if name == "step":
            r = getattr(lib, pre + "_step")(C.byref(s), *vals)
        elif name == "set_gains":
            if arith == "fixed":
                vals = [C.byref(gains_struct(qconfig.gains_q(*vals, p["period"])))]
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


@pytest.mark.parametrize("form", g.FORMS)
def test_c_fixed_product_from_halves_matches_golden(lib_halves, form):
    """The ARMv6-M product (16-bit halves, no __aeabi_lmul) gives the same bits."""
    doc = g.load(form, "fixed")
    for case in doc["cases"]:
        got = run_c(lib_halves, form, "fixed", case)
        assert got == case["ops"], f"{form}/fixed case {case['name']!r}"


def test_c_fixed_helpers_match_python(lib, lib_halves):
    rng = random.Random(7)
    edges = [0, 1, -1, pf.Q_MAX, -pf.Q_MAX, pf.Q_MAX + 1, -pf.Q_MAX - 1, 2**40, -2**40,
             2**62, -2**62]
    for x in edges + [rng.randint(-2**63, 2**63 - 1) for _ in range(500)]:
        assert lib.gpid_sat32(x) == pf.sat32(x), x
    ints = [0, 1, -1, 0xFFFF, -0xFFFF, 0x10000, -0x10000, pf.Q_MAX, -pf.Q_MAX, pf.Q_INVALID,
            1 << 30, -(1 << 30)]
    pairs = [(a, b) for a in ints for b in ints]
    pairs += [(rng.randint(-2**31, 2**31 - 1), rng.randint(-2**31, 2**31 - 1)) for _ in range(2000)]
    for a, b in pairs:
        assert lib.gpid_mul32(a, b) == a * b, (a, b)
        assert lib_halves.gpid_mul32(a, b) == a * b, (a, b)
    coefs = [0.0, 1.0, -1.0, 2.0, 0.002, 1e-5, -3e-7, 1000.0, 5000.0, 1e-12, 3e-20,
             2.0**29 * 1.5, 0.1, 1.0 / 3.0]
    coefs += [rng.uniform(-50, 50) for _ in range(200)] + [10 ** rng.uniform(-12, 4) for _ in range(200)]
    for c in coefs:
        m, sh = pf.coef_q(c)            # offline, in Python: the target never sees the float
        cq = Coef(m, sh)
        for x in [0, 1, -1, pf.Q_MAX, -pf.Q_MAX] + [rng.randint(-pf.Q_MAX, pf.Q_MAX) for _ in range(20)]:
            assert lib.gpid_mulq(cq, x) == pf.mulq(m, sh, x), (c, x)
            assert lib_halves.gpid_mulq(cq, x) == pf.mulq(m, sh, x), (c, x)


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


FLOAT_ARITHS = ("double", "float32")
BASE = dict(kp=2.0, ti=5.0, td=0.5, period=0.02, out_min=-math.inf, out_max=math.inf,
            rate_max=math.inf, follow_band=math.inf)


def _float_args(form: str, p: dict) -> list:
    return [p[k] for k in g.PARAM_KEYS] + ([p["follow_band"]] if form == "pseudo" else [])


def _poisoned(rec):
    """A record full of 0xA5 bytes: any write by a refused call shows."""
    s = rec()
    C.memmove(C.byref(s), b"\xa5" * C.sizeof(rec), C.sizeof(rec))
    return s


@pytest.mark.parametrize("arith", FLOAT_ARITHS)
@pytest.mark.parametrize("form", g.FORMS)
def test_c_rejects_what_python_rejects(lib, form, arith):
    """Double and float32 init refuse what the Python kernels refuse, and write nothing then."""
    pre, rec, _ = KINDS[(form, arith)]
    bad = list(BAD_CONFIGS)
    if form == "pseudo":
        bad += [dict(follow_band=0.0), dict(follow_band=-1.0), dict(follow_band=math.nan),
                dict(kp=1e307, td=100.0, follow_band=0.05)]     # KD overflows after a good band
    if arith == "float32":
        bad += [dict(kp=1e38, td=100.0), dict(ti=1e-50)]        # KD overflows / ti rounds to 0
    for over in bad:
        p = {**BASE, **over}
        s = _poisoned(rec)
        before = bytes(s)
        assert getattr(lib, pre + "_init")(C.byref(s), *_float_args(form, p)) < 0, over
        assert bytes(s) == before, f"{pre}_init half-wrote the record on {over}"
        with pytest.raises(ValueError):
            g.make_kernel(form, arith, p)
    # set_gains refuses bad gains and leaves the record untouched
    s = rec()
    assert getattr(lib, pre + "_init")(C.byref(s), *_float_args(form, BASE)) == 0
    before = bytes(s)
    for kp, ti, td in [(math.nan, 1.0, 0.0), (1.0, 0.0, 0.0), (1.0, 1.0, -1.0), (1e307, 1.0, 100.0),
                       (1e308, 1e-300, 0.0)]:
        assert getattr(lib, pre + "_set_gains")(C.byref(s), kp, ti, td) < 0
    assert bytes(s) == before


@pytest.mark.parametrize("form", g.FORMS)
def test_fixed_config_refused_offline_and_malformed_integers_refused_in_c(lib, form):
    """The generator refuses what the fixed kernels refuse (ValueError); init refuses a
    malformed integer configuration and writes nothing."""
    pre, rec, _ = KINDS[(form, "fixed")]
    bad = list(BAD_CONFIGS) + [dict(out_max=4.0), dict(out_min=-5.0), dict(rate_max=1e-9),
                               dict(kp=2.0**31)]
    if form == "pseudo":
        bad += [dict(follow_band=0.0), dict(follow_band=math.nan), dict(follow_band=1e-12)]
    for over in bad:
        p = {**BASE, **over}
        with pytest.raises(ValueError):
            config_of(form, p)
    good = qconfig.config_q(form, 2.0, 5.0, 0.5, 0.02, out_min=0.0, out_max=1.0, rate_max=0.5,
                            follow_band=0.05)
    (pm, ps), ki, kd = good["gains"]
    malformed = [
        (dict(gains=((pm, 63), ki, kd)), -1), (dict(gains=((pm, -1), ki, kd)), -1),
        (dict(gains=(((1 << 30) + 1, ps), ki, kd)), -1), (dict(gains=((pf.Q_INVALID, ps), ki, kd)), -1),
        (dict(gains=((pm, ps), (ki[0], 70), kd)), -2), (dict(gains=((pm, ps), ki, (-(1 << 31), 3))), -3),
        (dict(out_min=good["out_max"] + 1), -5), (dict(out_min=pf.Q_INVALID), -5),
        (dict(out_max=pf.Q_INVALID), -5), (dict(dmax=0), -6), (dict(dmax=-5), -6),
    ]
    if form == "pseudo":
        malformed += [(dict(follow_band=0), -7), (dict(follow_band=-1), -7)]
    for over, code in malformed:
        s = _poisoned(rec)
        before = bytes(s)
        assert getattr(lib, pre + "_init")(C.byref(s), C.byref(config_struct({**good, **over}))) == code, over
        assert bytes(s) == before, f"{pre}_init half-wrote the record on {over}"
    s = rec()
    assert getattr(lib, pre + "_init")(C.byref(s), C.byref(config_struct(good))) == 0
    before = bytes(s)
    for gains in [((pm, 63), ki, kd), ((pm, ps), (ki[0], -2), kd), ((pm, ps), ki, ((1 << 30) + 7, 0))]:
        assert getattr(lib, pre + "_set_gains")(C.byref(s), C.byref(gains_struct(gains))) < 0
    assert bytes(s) == before


@pytest.mark.parametrize("kind", sorted(KINDS))
def test_c_api_edge_takes_null(lib, kind):
    """A NULL record (or configuration) is refused, never dereferenced."""
    form, arith = kind
    pre, rec, sig = KINDS[kind]
    n_step = 2 if form == "pseudo" else 1
    if arith == "fixed":
        cfg = config_of(form, BASE)
        assert getattr(lib, pre + "_init")(None, C.byref(cfg)) == -9
        assert getattr(lib, pre + "_init")(C.byref(rec()), None) == -9
        assert getattr(lib, pre + "_set_gains")(None, C.byref(cfg.gains)) == -9
        assert getattr(lib, pre + "_set_gains")(C.byref(rec()), None) == -9
    else:
        assert getattr(lib, pre + "_init")(None, *_float_args(form, BASE)) == -9
        assert getattr(lib, pre + "_set_gains")(None, 1.0, 1.0, 0.0) == -9
    assert getattr(lib, pre + "_step")(None, *([1] * n_step)) == 0
    getattr(lib, pre + "_track")(None, 0)
    getattr(lib, pre + "_reset")(None)


def test_c_coefficients_equal_python(lib):
    s = Pos()
    assert lib.gpid_pos_init(C.byref(s), 2.7, 3.3, 0.7, 0.01, -math.inf, math.inf, math.inf) == 0
    assert (s.core.kp, s.core.ki, s.core.kd) == pid_coefficients(2.7, 3.3, 0.7, 0.01)
