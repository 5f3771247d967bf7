"""Analog-governor parameters <-> PID gains, and the analog-equivalent
structure against the continuous G_PID(s) of seed 000 and against the
seed's own trapezoidal difference form."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy import signal as sps
from scipy.integrate import solve_ivp

from governor_fw.control.analog import AnalogPID, analog_to_pid, pid_to_analog


# -- conversion ----------------------------------------------------------------

def test_analog_to_pid_hand_values():
    # b_t = 0.5, T_d = 5 s, T_n = 1 s: Kp = 6/2.5 = 2.4, Ki = 1/2.5 = 0.4, Kd = 2
    kp, ti, td = analog_to_pid(0.5, 5.0, 1.0)
    assert kp == pytest.approx(2.4)
    assert kp / ti == pytest.approx(0.4)          # Ki = 1/(b_t T_d)
    assert kp * td == pytest.approx(2.0)          # Kd = T_n/b_t
    assert ti == pytest.approx(6.0) and td == pytest.approx(5.0 / 6.0)
    # PI governor
    assert analog_to_pid(0.4, 8.0) == pytest.approx((2.5, 8.0, 0.0))


def test_pid_to_analog_hand_values():
    bt, tdash, tn = pid_to_analog(2.4, 6.0, 5.0 / 6.0)
    assert (bt, tdash, tn) == pytest.approx((0.5, 5.0, 1.0))
    assert pid_to_analog(2.5, 8.0, 0.0) == pytest.approx((0.4, 8.0, 0.0))


@pytest.mark.parametrize("args, field", [
    ((0.0, 5.0, 1.0), "temporary_droop"), ((-0.1, 5.0, 1.0), "temporary_droop"),
    ((0.5, 0.0, 1.0), "dashpot_time"), ((0.5, 5.0, -1.0), "derivative_time"),
    ((math.nan, 5.0, 1.0), "temporary_droop"), ((0.5, math.inf, 0.0), "dashpot_time"),
])
def test_analog_to_pid_rejects_impossible(args, field):
    with pytest.raises(ValueError, match=field):
        analog_to_pid(*args)


@pytest.mark.parametrize("args, word", [
    ((0.0, 5.0, 0.0), "kp"), ((-1.0, 5.0, 0.0), "kp"), ((2.0, math.inf, 0.0), "ti"),
    ((2.0, 0.0, 0.0), "ti"), ((2.0, 5.0, -0.1), "td"), ((2.0, 4.0, 1.01), "4 td"),
    ((math.nan, 5.0, 0.0), "kp"),
])
def test_pid_to_analog_rejects_impossible(args, word):
    with pytest.raises(ValueError, match=word):
        pid_to_analog(*args)


pos = st.floats(min_value=1e-2, max_value=1e2, allow_nan=False, allow_infinity=False)


@settings(max_examples=300, deadline=None)
@given(bt=st.floats(0.01, 2.0), tdash=pos, tn=st.floats(0.0, 50.0))
def test_round_trip_analog_pid_analog(bt, tdash, tn):
    kp, ti, td = analog_to_pid(bt, tdash, tn)
    bt2, tdash2, tn2 = pid_to_analog(kp, ti, td)
    # T_d is the larger root by convention: swap when T_n > T_d
    big, small = max(tdash, tn), min(tdash, tn)
    assert tdash2 == pytest.approx(big, rel=1e-6, abs=1e-9)
    assert tn2 == pytest.approx(small, rel=1e-5, abs=1e-6 * big)
    # the gains (what the governor does) are reproduced either way
    assert analog_to_pid(bt2, tdash2, tn2) == pytest.approx((kp, ti, td), rel=1e-6, abs=1e-9)


@settings(max_examples=300, deadline=None)
@given(kp=pos, ti=pos, frac=st.floats(0.0, 0.25))
def test_round_trip_pid_analog_pid(kp, ti, frac):
    td = frac * ti                      # realisable: T_I >= 4 T_D
    bt, tdash, tn = pid_to_analog(kp, ti, td)
    assert bt > 0 and tdash > 0 and tn >= 0 and tdash >= tn
    assert analog_to_pid(bt, tdash, tn) == pytest.approx((kp, ti, td), rel=1e-6, abs=1e-9)


# -- analog-equivalent structure vs the continuous G_PID(s) --------------------

BP, BT, TD, TN, TAL = 0.04, 0.5, 5.0, 0.8, 0.15


def e_of_t(t):
    """Smooth test error (pu): a step-like rise plus a slow oscillation."""
    return 0.02 * (1.0 - np.exp(-t / 1.5)) + 0.01 * np.sin(0.7 * t) - 0.004 * np.sin(2.3 * t)


def continuous_response(t_end: float, t_eval):
    """y(t) of G_PID(s) = (T_d s+1)(T_n s+1)/(T_AL T_d s^2 + T_ALP s + b_p) driven by e(t)."""
    talp = TAL + (BP + BT) * TD
    num = np.polymul([TD, 1.0], [TN, 1.0])
    den = [TAL * TD, talp, BP]
    A, B, C, D = sps.tf2ss(num, den)

    def f(t, x):
        return A @ x + B[:, 0] * e_of_t(t)

    sol = solve_ivp(f, (0.0, t_end), np.zeros(A.shape[0]), t_eval=t_eval, rtol=1e-11,
                    atol=1e-13, method="DOP853")
    assert sol.success
    return (C @ sol.y)[0] + D[0, 0] * e_of_t(t_eval)


def kernel_response(period: float, n: int):
    k = AnalogPID(BP, BT, TD, TN, TAL, period)
    t = np.arange(n) * period
    y = np.empty(n)
    for i in range(n):
        y[i] = k.step(float(e_of_t(t[i])))
    return t, y


def test_analog_kernel_matches_continuous_ode_with_shrinking_error():
    t_end = 20.0
    errs = []
    for period in (0.04, 0.02, 0.01):
        n = int(round(t_end / period)) + 1
        t, y = kernel_response(period, n)
        y_ref = continuous_response(t[-1] + 1e-9, t)
        errs.append(float(np.max(np.abs(y - y_ref))))
    # trapezoidal rule, second order.  Stated bound for this input (|y| up to
    # 0.16 pu): |y_k - y(kT)| <= 0.01 T^2 pu (T in s); measured 0.0045 T^2.
    for period, err in zip((0.04, 0.02, 0.01), errs):
        assert err <= 0.01 * period ** 2, (period, err)
    assert errs[0] / errs[1] > 3.0 and errs[1] / errs[2] > 3.0, errs


def test_analog_kernel_steady_state_is_the_droop_line():
    k = AnalogPID(0.05, 0.4, 4.0, 0.5, 0.1, 0.02)
    k.stroke_setpoint = 0.6
    k.track(0.6)
    for _ in range(int(600 / 0.02)):      # >> b_t T_d / b_p = 32 s
        y = k.step(0.01)
    assert y == pytest.approx(0.6 + 0.01 / 0.05, abs=1e-6)    # b_p (y - Yc) = e


def seed_difference_form(period: float, alpha, bp=BP, bt=BT, tdash=TD, tn=TN, tal=TAL):
    """Seed 000's trapezoidal difference form of the PID governor equation,
    with the seed's ``(y - y_0 - 2)/2`` printed as the trapezoid
    ``(y + y_0 - 2)/2`` (and the same for alpha)."""
    talp = tal + (bp + bt) * tdash
    tnd = tn + tdash
    dt = period
    c = tdash * tal
    y0, z0, a0, w0 = 1.0, 0.0, alpha[0], 0.0
    out = [y0]
    for a in alpha[1:]:
        # 2((y - y0)/dt - Z0) + TALP/c (y - y0) + bp/c (y + y0 - 2)/2 dt
        #   + 1/c (a + a0 - 2)/2 dt + Tnd/c (a - a0) + 2 Tn/TAL ((a - a0)/dt - W0) = 0
        const = (-2.0 * y0 / dt - 2.0 * z0 - talp / c * y0 + bp / c * (y0 - 2.0) * dt / 2.0
                 + (a + a0 - 2.0) * dt / (2.0 * c) + tnd / c * (a - a0)
                 + 2.0 * tn / tal * ((a - a0) / dt - w0))
        coef = 2.0 / dt + talp / c + bp * dt / (2.0 * c)
        y = -const / coef
        z0 = 2.0 * (y - y0) / dt - z0
        w0 = 2.0 * (a - a0) / dt - w0
        y0, a0 = y, a
        out.append(y)
    return np.array(out)


@pytest.mark.parametrize("period", [0.02, 0.01])
def test_analog_kernel_equals_seed_difference_form_tick_for_tick(period):
    n = int(10.0 / period)
    t = np.arange(n) * period
    e = e_of_t(t)
    alpha = 1.0 - e                      # alpha = n/n_r, X0 = 1: e = 1 - alpha
    y_seed = seed_difference_form(period, alpha)
    _, y = kernel_response(period, n)
    # seed stroke y = 1 + Y1, the kernel's droop reference Yc = 0 -> Y1
    assert np.max(np.abs((y_seed - 1.0) - y)) < 1e-9


def test_analog_limits_act_as_servomotor_stops_without_windup():
    k = AnalogPID(0.0, 0.5, 5.0, 0.0, 0.1, 0.02, out_min=0.0, out_max=0.5, rate_max=0.1)
    ys = [k.step(0.2) for _ in range(1000)]
    assert max(ys) == 0.5
    assert max(b - a for a, b in zip(ys, ys[1:])) <= 0.1 * 0.02 + 1e-12
    # reverse the error: the stroke leaves the stop at once (no wind-up)
    y1 = k.step(-0.2)
    y2 = k.step(-0.2)
    assert y2 < y1 <= 0.5 and y2 < 0.5


def test_analog_track_is_bumpless_and_set_analog_keeps_stroke():
    k = AnalogPID(0.04, 0.5, 5.0, 0.8, 0.15, 0.02)
    for _ in range(100):
        k.step(0.02)
    k.track(0.4)
    y = k.step(0.05)
    assert abs(y - 0.4) < 1e-3          # no P/D kick on take-over
    y_prev = y
    k.set_analog(0.3, 3.0, 0.2)
    y = k.step(0.05)
    assert abs(y - y_prev) < 2e-3
    assert k.set_gains(2.0, 5.0, 0.5)
    assert not k.set_gains(2.0, 1.0, 0.5)   # T_I < 4 T_D: refused, nothing changed
    assert k.temporary_droop == pytest.approx(pid_to_analog(2.0, 5.0, 0.5)[0])


def test_analog_nan_input_holds_and_recovers():
    k = AnalogPID(0.04, 0.5, 5.0, 0.8, 0.15, 0.02)
    for _ in range(50):
        y = k.step(0.01)
    assert k.step(math.nan) == y and k.fault
    assert k.step(math.inf) == y and k.fault
    y2 = k.step(0.01)
    assert not k.fault and math.isfinite(y2) and abs(y2 - y) < 1e-3
    k.track(math.nan)
    assert k.fault and k.output == y2


@pytest.mark.parametrize("kw, field", [
    (dict(temporary_droop=0.0), "temporary_droop"), (dict(dashpot_time=-1.0), "dashpot_time"),
    (dict(servo_time=0.0), "servo_time"), (dict(permanent_droop=-0.01), "permanent_droop"),
    (dict(derivative_time=math.nan), "derivative_time"), (dict(period=0.0), "period"),
])
def test_analog_kernel_config_errors(kw, field):
    with pytest.raises(ValueError, match=field):
        AnalogPID(**kw)


def test_seed_printed_difference_form_has_a_typo():
    """As printed, the seed integrates (y - 1) as (y - y_0 - 2)/2 dt; that is
    not a trapezoid and loses the droop equilibrium: with a constant error
    the printed form drifts away from the ODE while the corrected one (and
    the kernel) stays on it."""
    period = 0.02
    n = int(800.0 / period)             # >> b_t T_d / b_p = 62.5 s
    e = np.full(n, 0.005)
    e[0] = 0.0
    alpha = 1.0 - e

    def printed(alpha, bp=BP, bt=BT, tdash=TD, tn=TN, tal=TAL, dt=period):
        talp = tal + (bp + bt) * tdash
        tnd = tn + tdash
        c = tdash * tal
        y0, z0, a0, w0 = 1.0, 0.0, alpha[0], 0.0
        out = [y0]
        for a in alpha[1:]:
            # 2((y-y0)/dt - Z0) + TALP/c (y-y0) + bp/c (y-y0-2)/2 dt + 1/c (a-a0-2)/2 dt + ...
            const = (-2.0 * y0 / dt - 2.0 * z0 - talp / c * y0 + bp / c * (-y0 - 2.0) * dt / 2.0
                     + (a - a0 - 2.0) * dt / (2.0 * c) + tnd / c * (a - a0)
                     + 2.0 * tn / tal * ((a - a0) / dt - w0))
            y = -const / (2.0 / dt + talp / c + bp * dt / (2.0 * c))
            z0 = 2.0 * (y - y0) / dt - z0
            w0 = 2.0 * (a - a0) / dt - w0
            y0, a0 = y, a
            out.append(y)
        return np.array(out)

    y_printed = printed(alpha) - 1.0
    y_fixed = seed_difference_form(period, alpha) - 1.0
    k = AnalogPID(BP, BT, TD, TN, TAL, period)
    y_kernel = np.array([k.step(float(v)) for v in e])
    assert np.max(np.abs(y_fixed - y_kernel)) < 1e-9
    # steady state of the ODE: b_p y = e -> y = 0.125
    assert y_kernel[-1] == pytest.approx(0.005 / BP, rel=2e-3)
    assert abs(y_printed[-1] - 0.005 / BP) > 1.0
