"""The derivative on measurement of the three digital forms (pid.py, ``derivative_filter=N``):
the filtered recurrence D(k) = a D(k-1) + (1 - a) KD [m(k) - m(k-1)], a = T_f/(T_f + T),
T_f = T_D/N, in place of KD de(k); no kick from the error alone; bumpless resume and gain change.
The default (derivative on the error) is pinned by the golden vectors (test_pid_golden.py)."""
from __future__ import annotations

import math

import numpy as np
import pytest

from governor_fw.control.pid import IncrementalPID, PositionalPID, PseudoIncrementalPID

KP, TI, TD, T, N = 2.2, 5.5, 0.4545, 0.02, 8.0


def _reference(e, m):
    """Y0(k) = Kp e + KI sum [e(j) + e(j-1)] + D(k), D filtered on m, from the seed's e(-1) = 0."""
    ki, kd = KP * T / (2 * TI), KP * TD / T
    tf = TD / N
    a = tf / (tf + T)
    out, integ, d, e1, m1 = [], 0.0, 0.0, 0.0, 0.0
    for ek, mk in zip(e, m):
        integ += ki * (ek + e1)
        d = a * d + (1 - a) * kd * (mk - m1)
        out.append(KP * ek + integ + d)
        e1, m1 = ek, mk
    return np.array(out)


def _signals(n=400, seed=3):
    rng = np.random.default_rng(seed)
    m = np.cumsum(rng.normal(0, 1e-3, n))
    e = -m + 0.01 * (np.arange(n) > 100) + rng.normal(0, 1e-4, n)   # a set-point step at k = 101
    return e, m


def test_all_three_forms_follow_the_filtered_recurrence():
    e, m = _signals()
    want = _reference(e, m)
    pos = PositionalPID(KP, TI, TD, T, derivative_filter=N)
    inc = IncrementalPID(KP, TI, TD, T, derivative_filter=N)
    pse = PseudoIncrementalPID(KP, TI, TD, T, derivative_filter=N)
    got_pos = [pos.step(ek, mk) for ek, mk in zip(e, m)]
    got_inc = []
    for ek, mk in zip(e, m):
        inc.step(ek, mk)
        got_inc.append(inc.accumulator)
    got_pse = []
    for ek, mk in zip(e, m):
        pse.step(ek, 0.0, mk)
        got_pse.append(pse.command)
    for got in (got_pos, got_inc, got_pse):
        np.testing.assert_allclose(got, want, rtol=0, atol=1e-12)


def test_the_derivative_sees_the_measurement_not_the_error():
    """A step of e with m still (a set-point step, or the stroke droop's feedback) moves Y0 by
    Kp de + KI [...] only; the same step on e with derivative on the error kicks by KD de."""
    on_m = PositionalPID(KP, TI, TD, T, derivative_filter=N)
    on_e = PositionalPID(KP, TI, TD, T)
    for pid in (on_m, on_e):
        for _ in range(10):
            pid.step(0.0, 0.0)
    jump_m = on_m.step(0.01, 0.0)
    jump_e = on_e.step(0.01, 0.0)
    ki, kd = KP * T / (2 * TI), KP * TD / T
    assert jump_m == pytest.approx(KP * 0.01 + ki * 0.01, abs=1e-15)
    assert jump_e == pytest.approx(KP * 0.01 + ki * 0.01 + kd * 0.01, abs=1e-15)


def test_without_a_filter_the_measurement_is_ignored():
    e, m = _signals()
    a, b = PositionalPID(KP, TI, TD, T), PositionalPID(KP, TI, TD, T)
    assert [a.step(ek, mk) for ek, mk in zip(e, m)] == [b.step(ek) for ek in e]


@pytest.mark.parametrize("form", [PositionalPID, IncrementalPID, PseudoIncrementalPID])
def test_track_resumes_without_a_derivative_kick_and_gain_change_is_bumpless(form):
    pid = form(KP, TI, TD, T, derivative_filter=N)

    def step(e, m):
        if form is PseudoIncrementalPID:
            return pid.step(e, 0.0, m) + 0.0
        if form is IncrementalPID:
            pid.step(e, m)
            return pid.accumulator
        return pid.step(e, m)

    for k in range(50):
        step(0.002, -1.0 - 0.001 * k)               # speed ramping: the derivative is working
    pid.track(0.4)
    assert step(0.002, -0.7) == pytest.approx(0.4 + 2 * pid.ki * 0.002, abs=1e-15)   # m jumped: no kick
    for k in range(50):
        y = step(0.002, -0.7 - 0.001 * k)
    # a new gain set at a standstill of m and e: the output does not move
    for _ in range(400):
        y = step(0.0, -0.75)
    pid.set_gains(2 * KP, TI, TD)
    assert step(0.0, -0.75) == pytest.approx(y, abs=1e-12)


@pytest.mark.parametrize("bad", [0.0, -1.0, math.inf, math.nan, "x"])
def test_a_bad_filter_is_refused_naming_it(bad):
    with pytest.raises(ValueError, match="derivative_filter"):
        PositionalPID(KP, TI, TD, T, derivative_filter=bad)


def test_a_non_finite_measurement_holds_the_output():
    pid = PositionalPID(KP, TI, TD, T, derivative_filter=N)
    y = pid.step(0.01, -1.0)
    assert pid.step(0.01, math.nan) == y and pid.fault
    assert pid.step(0.01, -1.0) == pytest.approx(y + 2 * pid.ki * 0.01, abs=1e-15)   # bumpless resume
