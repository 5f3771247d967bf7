"""Fixed-point (Q2.29) PID kernels: helpers, agreement with the double
kernels within a stated quantization bound, same firmware semantics.

Quantization bound (inputs already on the Q2.29 grid, so only the kernel
quantizes): every product is rounded to 0.5 LSB and every coefficient
carries a relative error <= 2^-30; clamps, slew limits and the anti-windup
rule are 1-Lipschitz and continuous across their branches, so errors only
add.  Per step at most C = 3 LSB + 2^-30 (|Kp e| + |KI (e + e1)| + |KD de|
+ |KD (de - de1)|) is added (products, limit and slew quantization), hence

    |y_fixed(k) - y_double(k)| <= (k + 2) * C_max      (LSB = 2^-29 pu)

checked below for all three forms, with and without limits, as long as no
int32 saturation occurs (signals well inside +/-4 pu).
"""

from __future__ import annotations

import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from governor_fw.control import pid_fixed as pf
from governor_fw.control.pid import IncrementalPID, PositionalPID, PseudoIncrementalPID
from governor_fw.control.pid_fixed import (
    LSB,
    Q_INVALID,
    Q_MAX,
    Q_ONE,
    IncrementalPIDFixed,
    PositionalPIDFixed,
    PseudoIncrementalPIDFixed,
    coef_q,
    from_q,
    mulq,
    sat32,
    to_q,
)

PAIRS = {
    "positional": (PositionalPID, PositionalPIDFixed),
    "incremental": (IncrementalPID, IncrementalPIDFixed),
    "pseudo": (PseudoIncrementalPID, PseudoIncrementalPIDFixed),
}


# ---------------------------------------------------------------- helpers

def test_q_format_constants():
    assert Q_ONE == 2**29 and LSB == 2.0**-29
    assert Q_MAX == 2**31 - 1 and Q_INVALID == -(2**31)
    assert to_q(1.0) == Q_ONE and to_q(-1.0) == -Q_ONE
    assert from_q(Q_ONE) == 1.0 and math.isnan(from_q(Q_INVALID))
    assert to_q(math.nan) == Q_INVALID and to_q(math.inf) == Q_INVALID
    assert to_q(100.0) == Q_MAX and to_q(-100.0) == -Q_MAX      # symmetric saturation
    assert to_q(0.5 * LSB) == 1 and to_q(-0.5 * LSB) == 0      # round half up
    assert to_q(1e300) == Q_MAX


def test_sat32_and_rounding_shift():
    assert sat32(2**40) == Q_MAX and sat32(-2**40) == -Q_MAX and sat32(-Q_MAX - 1) == -Q_MAX
    assert mulq(1 << 29, 30, 3) == 2          # 0.5 * 3 = 1.5 -> 2
    assert mulq(1 << 29, 30, -3) == -1        # -1.5 -> -1: half up, like (x + 2^(s-1)) >> s in C
    assert mulq(1 << 30, 1, Q_MAX) == Q_MAX   # 2^29 * x saturates


@given(st.floats(-1e4, 1e4).filter(lambda c: c != 0.0 and abs(c) > 1e-9))
def test_coefficient_relative_error(c):
    m, s = coef_q(c)
    assert 2**29 <= abs(m) <= 2**30 and 0 <= s <= 62
    assert abs(m * 2.0**-s - c) <= abs(c) * 2.0**-30


def test_small_error_still_integrates():
    """Q16.16 would stall here; Q2.29 keeps the integral moving."""
    kw = dict(out_min=0.0, out_max=1.0)
    d = PositionalPID(2.0, 10.0, 0.0, 0.02, **kw)
    q = PositionalPIDFixed(2.0, 10.0, 0.0, 0.02, **kw)
    e = from_q(to_q(1e-5))
    d.track(0.5)
    q.track(to_q(0.5))
    for _ in range(5000):
        yd = d.step(e)
        yq = q.step(to_q(e))
    assert yd - 0.5 == pytest.approx(2.0 * 0.02 / 20.0 * 2 * e * 5000, rel=1e-9)
    assert abs(from_q(yq) - yd) <= 5002 * 3 * LSB
    assert yq > to_q(0.5) + 1000


# ---------------------------------------------------------------- agreement

gain_s = st.tuples(
    st.floats(0.1, 20.0),                                          # kp
    st.one_of(st.just(math.inf), st.floats(0.5, 20.0)),           # ti, s
    st.one_of(st.just(0.0), st.floats(0.0, 2.0)),                  # td, s
    st.sampled_from([0.01, 0.02]),                                 # T, s
)


def _bound_terms(kp, ki, kd, es):
    e1 = 0.0
    de1 = 0.0
    c_max = 0.0
    for e in es:
        de = e - e1
        c = 3 * LSB + 2.0**-30 * (abs(kp * e) + abs(ki * (e + e1)) + abs(kd * de) + abs(kd * (de - de1)))
        c_max = max(c_max, c)
        e1 = e
        de1 = de
    return c_max


def _observe(form, d, q, e, eq, y):
    if form == "pseudo":
        return d.step(e, y), from_q(q.step(eq, to_q(y)))
    if form == "incremental":
        d.step(e)
        q.step(eq)
        return d.accumulator, from_q(q.accumulator)
    return d.step(e), from_q(q.step(eq))


@settings(max_examples=150, deadline=None)
@given(st.sampled_from(sorted(PAIRS)), gain_s, st.lists(st.integers(-10**6, 10**6), min_size=1, max_size=300),
       st.booleans(), st.one_of(st.just(math.inf), st.floats(0.05, 5.0)),
       st.one_of(st.none(), st.tuples(st.integers(0, 299), st.floats(0.1, 20.0), st.floats(0.5, 20.0),
                                      st.floats(0.0, 2.0))))
def test_fixed_tracks_double_within_bound(form, g, raw, limited, rate, change):
    """|y_fixed - y_double| <= (k + 2) C_max, across a set_gains() too (2 more steps of C)."""
    kp, ti, td, T = g
    gain_sets = [(kp, ti, td)] + ([change[1:]] if change else [])
    kd_max = max(k_ * t_ / T for k_, _, t_ in gain_sets)
    kp_max = max(k_ for k_, _, _ in gain_sets)
    # amplitude such that P, D and sums stay well inside +/-4 pu (no int32 saturation)
    amp = min(0.1, 0.5 / (kp_max + 2.0 * kd_max + 1.0))
    es_q = [to_q(amp * r / 10**6) for r in raw]
    es = [from_q(v) for v in es_q]                    # on the Q grid: exact inputs for both
    ys = [from_q(to_q(0.1 + 0.3 * math.sin(0.03 * k))) for k in range(len(es))]
    kw = dict(rate_max=rate)
    if limited:
        kw.update(out_min=-0.3, out_max=0.6)
    Dcls, Qcls = PAIRS[form]
    d = Dcls(kp, ti, td, T, **kw)
    q = Qcls(kp, ti, td, T, **kw)
    c_max = max(_bound_terms(k_, k_ * T / (2 * i_), k_ * t_ / T, es) for k_, i_, t_ in gain_sets)
    extra = 0
    for k, (e, eq) in enumerate(zip(es, es_q)):
        if change and k == change[0]:
            d.set_gains(*change[1:])
            q.set_gains(*change[1:])
            extra = 2
        yd, yq = _observe(form, d, q, e, eq, ys[k])
        assert abs(yq - yd) <= (k + 2 + extra) * c_max, (k, yq, yd)


@pytest.mark.parametrize("form", sorted(PAIRS))
def test_fixed_fault_and_track_semantics(form):
    _, Qcls = PAIRS[form]
    q = Qcls(2.0, 4.0, 0.2, 0.02, out_min=0.0, out_max=1.0)
    y = to_q(0.4)

    def step(e):
        return q.step(e, y) if form == "pseudo" else q.step(e)

    for k in range(20):
        step(to_q(0.01 * k))
    held = (q.accumulator if form == "incremental" else q.command if form == "pseudo" else q.output)
    r = step(Q_INVALID)
    assert q.fault
    assert r == {"positional": held, "incremental": 0, "pseudo": held - y}[form]
    r = step(to_q(0.01))
    assert not q.fault
    now = (q.accumulator if form == "incremental" else q.command if form == "pseudo" else q.output)
    assert abs(now - held) <= 2 * abs(mulq(q.ki_m, q.ki_s, to_q(0.01))) + 2
    q.track(to_q(2.5))                  # clamped to out_max
    step(0)
    now = (q.accumulator if form == "incremental" else q.command if form == "pseudo" else q.output)
    assert now == Q_ONE
    q.track(Q_INVALID)
    assert q.fault


@pytest.mark.parametrize("form", sorted(PAIRS))
def test_fixed_integral_does_not_wind_up(form):
    _, Qcls = PAIRS[form]
    q = Qcls(2.0, 1.0, 0.0, 0.02, out_min=0.0, out_max=1.0)
    y = to_q(0.5)
    for _ in range(10000):
        q.step(to_q(0.3), y) if form == "pseudo" else q.step(to_q(0.3))
    if form != "incremental":
        assert q.integral <= Q_ONE                      # held at the limit, not wound up
    q.step(to_q(-0.3), y) if form == "pseudo" else q.step(to_q(-0.3))
    out = q.accumulator if form == "incremental" else q.command if form == "pseudo" else q.output
    assert out < Q_ONE                                  # leaves the limit at once


@pytest.mark.parametrize("form", sorted(PAIRS))
@pytest.mark.parametrize("over", [dict(out_max=4.0), dict(out_min=-4.5), dict(rate_max=1e-9),
                                  dict(kp=2.0**31), dict(kp=math.nan), dict(ti=0.0),
                                  dict(out_min=0.5, out_max=0.4)])
def test_fixed_configuration_errors(form, over):
    _, Qcls = PAIRS[form]
    p = dict(kp=2.0, ti=5.0, td=0.5, period=0.02)
    ext = {k: v for k, v in over.items() if k not in p}
    p.update({k: v for k, v in over.items() if k in p})
    with pytest.raises(ValueError):
        Qcls(p["kp"], p["ti"], p["td"], p["period"], **ext)


def test_fixed_follow_band_below_one_lsb_rejected():
    with pytest.raises(ValueError, match="follow_band"):
        PseudoIncrementalPIDFixed(2.0, 5.0, 0.5, 0.02, follow_band=1e-12)


def test_module_exports():
    for name in pf.__all__:
        assert hasattr(pf, name)
