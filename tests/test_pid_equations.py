"""The double PID kernels against a direct, independent evaluation of the
seed 000 formulas (numpy cumulative sums), and their configuration errors."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from governor_fw.control.pid import IncrementalPID, PositionalPID, PseudoIncrementalPID


def seed_positional(e: np.ndarray, kp: float, ti: float, td: float, T: float) -> np.ndarray:
    """Y0(k) = Kp e(k) + KI sum_{j<=k}[e(j)+e(j-1)] + KD [e(k)-e(k-1)], e(-1) = 0."""
    KI = 0.0 if math.isinf(ti) else kp * T / (2 * ti)
    KD = kp * td / T
    e1 = np.concatenate(([0.0], e[:-1]))
    return kp * e + KI * np.cumsum(e + e1) + KD * (e - e1)


def seed_incremental(e: np.ndarray, kp: float, ti: float, td: float, T: float) -> np.ndarray:
    """dY0(k) = Kp de(k) + KI [e(k)+e(k-1)] + KD [de(k)-de(k-1)], e(-1) = e(-2) = 0."""
    KI = 0.0 if math.isinf(ti) else kp * T / (2 * ti)
    KD = kp * td / T
    e1 = np.concatenate(([0.0], e[:-1]))
    de = e - e1
    de1 = np.concatenate(([0.0], de[:-1]))
    return kp * de + KI * (e + e1) + KD * (de - de1)


gains = st.tuples(
    st.floats(0.05, 20.0),                                        # kp
    st.one_of(st.just(math.inf), st.floats(0.2, 50.0)),          # ti, s
    st.one_of(st.just(0.0), st.floats(0.0, 3.0)),                 # td, s
    st.sampled_from([0.01, 0.02, 0.015]),                         # T, s
)
signals = st.lists(st.floats(-0.2, 0.2), min_size=1, max_size=300)


def _tol(*arrays) -> float:
    scale = sum(float(np.sum(np.abs(a))) for a in arrays)
    return 1e-13 * (1.0 + scale)


@settings(max_examples=150, deadline=None)
@given(gains, signals)
def test_positional_equals_seed_formula(g, es):
    kp, ti, td, T = g
    e = np.array(es)
    want = seed_positional(e, kp, ti, td, T)
    pid = PositionalPID(kp=kp, ti=ti, td=td, period=T)
    got = np.array([pid.step(x) for x in es])
    np.testing.assert_allclose(got, want, rtol=0, atol=_tol(kp * e, want, kp * td / T * e))


@settings(max_examples=150, deadline=None)
@given(gains, signals)
def test_incremental_equals_seed_formula(g, es):
    kp, ti, td, T = g
    e = np.array(es)
    want = seed_incremental(e, kp, ti, td, T)
    pid = IncrementalPID(kp=kp, ti=ti, td=td, period=T)
    got = np.array([pid.step(x) for x in es])
    np.testing.assert_allclose(got, want, rtol=0, atol=_tol(want, kp * td / T * e))
    # the accumulator is the running sum of the increments
    assert pid.accumulator == pytest.approx(float(np.sum(got)), abs=_tol(got))


@settings(max_examples=100, deadline=None)
@given(gains, st.lists(st.tuples(st.floats(-0.2, 0.2), st.floats(0.0, 1.0)), min_size=1, max_size=200))
def test_pseudo_incremental_equals_seed_formula(g, ey):
    kp, ti, td, T = g
    e = np.array([a for a, _ in ey])
    y = np.array([b for _, b in ey])
    want = seed_positional(e, kp, ti, td, T) - y          # dY0'(k) = Y0(k) - Y(k)
    pid = PseudoIncrementalPID(kp=kp, ti=ti, td=td, period=T)
    got = np.array([pid.step(a, b) for a, b in ey])
    np.testing.assert_allclose(got, want, rtol=0, atol=_tol(want, y, kp * td / T * e))


def test_seed_example_by_hand():
    # Kp = 2, T_I = 5 s, T_D = 0.5 s, T = 20 ms: KI = 0.004, KD = 50
    pid = PositionalPID(kp=2.0, ti=5.0, td=0.5, period=0.02)
    assert (pid.kp, pid.ki, pid.kd) == (2.0, pytest.approx(0.004), pytest.approx(50.0))
    y0 = pid.step(0.01)      # 2*0.01 + 0.004*(0.01+0) + 50*0.01
    assert y0 == pytest.approx(0.02 + 0.00004 + 0.5, abs=1e-15)
    y1 = pid.step(0.01)      # 0.02 + 0.004*(0.01 + 0.02) + 0
    assert y1 == pytest.approx(0.02 + 0.00012, abs=1e-15)
    inc = IncrementalPID(kp=2.0, ti=5.0, td=0.5, period=0.02)
    assert inc.step(0.01) == pytest.approx(y0, abs=1e-15)
    assert inc.step(0.01) == pytest.approx(y1 - y0, abs=1e-15)


def test_disabled_terms():
    p = PositionalPID(kp=3.0, ti=math.inf, td=0.0, period=0.02)
    for e in (0.1, 0.1, -0.2, 0.05):
        assert p.step(e) == 3.0 * e            # pure P: no I, no D
    assert p.integral == 0.0


ALL = [PositionalPID, IncrementalPID, PseudoIncrementalPID]
BAD = [
    (dict(kp=math.nan), "kp"), (dict(kp=math.inf), "kp"), (dict(kp="x"), "kp"),
    (dict(ti=0.0), "ti"), (dict(ti=-2.0), "ti"), (dict(ti=math.nan), "ti"), (dict(ti=-math.inf), "ti"),
    (dict(td=-0.1), "td"), (dict(td=math.inf), "td"), (dict(td=math.nan), "td"),
    (dict(period=0.0), "period"), (dict(period=-0.02), "period"), (dict(period=math.inf), "period"),
    (dict(period=math.nan), "period"),
    (dict(out_min=1.0, out_max=0.0), "out_min"), (dict(out_min=math.nan), "out_min"),
    (dict(out_max=math.nan), "out_max"), (dict(out_min=math.inf), "out_min"),
    (dict(out_max=-math.inf), "out_max"),
    (dict(rate_max=0.0), "rate_max"), (dict(rate_max=-1.0), "rate_max"), (dict(rate_max=math.nan), "rate_max"),
    # finite gains whose KD = kp td/T or KI = kp T/(2 ti) overflows would make NaN outputs
    (dict(kp=1e307, td=100.0), "td"), (dict(kp=1e300, period=1e-10), "td"), (dict(kp=1e308, ti=1e-300), "ti"),
]


@pytest.mark.parametrize("cls", ALL)
@pytest.mark.parametrize("over,key", BAD)
def test_configuration_errors_raise_valueerror_naming_the_key(cls, over, key):
    kw = dict(kp=2.0, ti=5.0, td=0.5, period=0.02)
    pos = {k: kw.pop(k) if k not in over else over[k] for k in ("kp", "ti", "td", "period")}
    ext = {k: v for k, v in over.items() if k not in pos}
    with pytest.raises(ValueError, match=key):
        cls(pos["kp"], pos["ti"], pos["td"], pos["period"], **ext)


@pytest.mark.parametrize("band", [0.0, -0.1, math.nan])
def test_pseudo_follow_band_must_be_positive(band):
    with pytest.raises(ValueError, match="follow_band"):
        PseudoIncrementalPID(2.0, 5.0, 0.5, 0.02, follow_band=band)


@pytest.mark.parametrize("cls", ALL)
def test_set_gains_rejects_bad_gains_and_keeps_state(cls):
    pid = cls(2.0, 5.0, 0.5, 0.02, out_min=0.0, out_max=1.0)
    for e in (0.01, 0.02, 0.03):
        pid.step(e, 0.4) if cls is PseudoIncrementalPID else pid.step(e)
    before = {s: getattr(pid, s) for c in type(pid).__mro__ for s in getattr(c, "__slots__", ())}
    for kp, ti, td in [(math.nan, 5.0, 0.5), (2.0, 0.0, 0.5), (2.0, 5.0, -1.0), (math.inf, 5.0, 0.5),
                       (1e307, 5.0, 100.0), (1e308, 1e-300, 0.0)]:
        with pytest.raises(ValueError):
            pid.set_gains(kp, ti, td)
    after = {s: getattr(pid, s) for s in before}
    assert after == before


@pytest.mark.parametrize("cls", ALL)
def test_limits_are_keyword_only(cls):
    with pytest.raises(TypeError):
        cls(2.0, 5.0, 0.5, 0.02, 0.0, 1.0)


@pytest.mark.parametrize("cls", ALL)
def test_state_record_has_slots_only(cls):
    pid = cls(2.0, 5.0, 0.5, 0.02)
    assert not hasattr(pid, "__dict__")
    with pytest.raises(AttributeError):
        pid.some_new_attribute = 1.0
