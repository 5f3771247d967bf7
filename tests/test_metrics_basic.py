"""Metric computations against hand-made traces with known answers."""
import math

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from hil.bench import metrics as M

T = 0.02


def damped_step(zeta=0.3, wn=1.0, t_end=40.0, t0=1.0, step=1.0):
    """Second-order step response starting at t0 (known overshoot exp(-pi zeta / sqrt(1-zeta^2)))."""
    t = np.arange(0.0, t_end, T)
    tau = np.clip(t - t0, 0.0, None)
    wd = wn * math.sqrt(1 - zeta**2)
    y = 1 - np.exp(-zeta * wn * tau) * (np.cos(wd * tau) + zeta / math.sqrt(1 - zeta**2) * np.sin(wd * tau))
    return t, step * y


def test_overshoot_of_second_order_step():
    for zeta in (0.2, 0.4, 0.6):
        t, y = damped_step(zeta)
        expected = math.exp(-math.pi * zeta / math.sqrt(1 - zeta**2))
        assert M.overshoot(t, y, 1.0, 0.0, 1.0) == pytest.approx(expected, rel=2e-3)


def test_overshoot_downward_step_and_none():
    t, y = damped_step(0.4, step=-0.5)
    assert M.overshoot(t, y, 1.0, 0.0, -0.5) == pytest.approx(math.exp(-math.pi * 0.4 / math.sqrt(1 - 0.16)), rel=2e-3)
    t = np.arange(0, 10, T)
    y = 1 - np.exp(-t)  # first order: never passes the final value
    assert M.overshoot(t, y, 0.0, 0.0, 1.0) == 0.0
    with pytest.raises(ValueError):
        M.overshoot(t, y, 0.0, 1.0, 1.0)


def test_count_overshoots_hand_made():
    # approach from below, then +0.3, -0.2, +0.05, -0.01 around final 1.0
    t = np.arange(0, 12, 1.0)
    y = np.array([0.0, 0.5, 1.3, 1.0, 0.8, 1.0, 1.05, 1.0, 0.99, 1.0, 1.0, 1.0])
    assert M.count_overshoots(t, y, 0.0, 0.0, 1.0, band=0.02) == 3
    assert M.count_overshoots(t, y, 0.0, 0.0, 1.0, band=0.1) == 2
    assert M.count_overshoots(t, y, 0.0, 0.0, 1.0, band=0.5) == 0
    # the approach itself (below final, before crossing) is not an overshoot
    assert M.count_overshoots(t, np.minimum(y, 1.0) * 0 + np.linspace(0, 1, 12), 0.0, 0.0, 1.0, 0.01) == 0


def test_count_overshoots_noise_on_band_edge_is_one():
    t = np.arange(0, 10, 1.0)
    y = np.array([0.0, 1.06, 1.04, 1.06, 1.04, 1.06, 1.0, 1.0, 1.0, 1.0])
    assert M.count_overshoots(t, y, 0.0, 0.0, 1.0, band=0.05) == 1


def test_count_peaks_above_with_hysteresis():
    t = np.arange(0, 10, 1.0)
    y = np.array([1.0, 1.20, 1.05, 0.98, 1.04, 1.02, 1.031, 1.029, 1.031, 1.0])
    assert M.count_peaks_above(t, y, 0.0, 1.03) == 4
    assert M.count_peaks_above(t, y, 0.0, 1.03, hysteresis=0.005) == 3
    assert M.count_peaks_above(t, y, 2.5, 1.03, hysteresis=0.005) == 2


def test_settling_time_enters_and_stays():
    t = np.arange(0, 10, 1.0)
    y = np.array([0, 0.5, 1.1, 1.0, 1.03, 0.99, 1.01, 1.0, 1.0, 1.0])
    assert M.settling_time(t, y, 0.0, 1.0, 0.02) == 5.0
    assert M.settling_time(t, y, 0.0, 1.0, 0.05) == 3.0
    assert M.settling_time(t, y, 0.0, 1.0, 0.2) == 2.0
    y2 = y.copy()
    y2[-1] = 1.5
    assert M.settling_time(t, y2, 0.0, 1.0, 0.02) == math.inf


def test_settling_time_of_first_order_lag():
    t = np.arange(0, 30, 0.001)
    y = 1 - np.exp(-t / 2.0)  # 2 % band: 2 ln(50) = 7.824 s
    assert M.settling_time(t, y, 0.0, 1.0, 0.02) == pytest.approx(2 * math.log(50), abs=2e-3)


def test_rise_time_first_order():
    t = np.arange(0, 30, 0.001)
    y = 1 - np.exp(-t)
    assert M.rise_time(t, y, 0.0, 0.0, 1.0) == pytest.approx(math.log(9), abs=2e-3)


def test_dead_time_of_delayed_ramp():
    t = np.arange(0, 5, T)
    y = np.where(t < 1.0 + 0.18, 0.8, 0.8 - 0.5 * (t - 1.18))  # rejection at 1.0 s, moves at 1.18 s
    assert M.dead_time(t, y, 1.0, threshold=0.002) == pytest.approx(0.18 + 0.02, abs=1e-9)
    assert M.dead_time(t, np.full_like(t, 0.8), 1.0, 0.002) == math.inf
    with pytest.raises(ValueError):
        M.dead_time(t, y, 1.0, 0.0)


def test_max_deviation_directions_and_time_of_max():
    t = np.arange(0, 6, 1.0)
    y = np.array([1.0, 1.2, 1.5, 0.7, 1.0, 1.0])
    assert M.max_deviation(t, y, 1.0) == pytest.approx(0.5)
    assert M.max_deviation(t, y, 1.0, direction="down") == pytest.approx(0.3)
    assert M.max_deviation(t, y, 1.0, t0=3.0, direction="up") == pytest.approx(0.0)
    assert M.time_of_max(t, y, 1.0) == 1.0
    with pytest.raises(ValueError):
        M.max_deviation(t, y, 1.0, direction="sideways")


def test_droop_error():
    # b_p = 0.04, gate +0.1 -> speed must drop 0.004
    assert M.steady_state_droop_error(1.0, 0.996, 0.5, 0.6, 0.04) == pytest.approx(0.0)
    assert M.steady_state_droop_error(1.0, 0.997, 0.5, 0.6, 0.04) == pytest.approx(0.001)


def test_swing_itae_flag_delay():
    t = np.arange(0, 180, T)
    y = 1 + 0.001 * np.sin(2 * np.pi * t / 7.0)
    assert M.swing(t, y) == pytest.approx(0.002, rel=1e-3)
    tt = np.linspace(0, 2, 2001)
    assert M.itae(tt, np.ones_like(tt) * 2.0, 0.0, 1.0) == pytest.approx(2.0, rel=1e-6)  # ∫ t dt from 0 to 2
    flag = (t >= 10.04).astype(int)
    assert M.flag_delay(t, flag, 10.0) == pytest.approx(0.04, abs=1e-9)
    assert M.flag_delay(t, np.zeros_like(t), 10.0) == math.inf


def test_static_characteristic_with_known_droop_and_dead_band():
    b_p, dead = 0.04, 0.0004  # 4 % droop, 0.04 % speed dead band
    xs_up = 1.0 + np.array([-0.004, -0.002, 0.0, 0.002, 0.004])
    xs = np.concatenate([xs_up, xs_up[::-1][1:]])
    # rising frequency: stroke lags by dead/2 in frequency; falling the other way
    shift = np.concatenate([np.full(5, +dead / 2), np.full(4, -dead / 2)])
    shift[4] = 0.0  # the turning point sits on the line
    ys = 0.5 - (xs - 1.0 + shift) / b_p
    sc = M.static_characteristic(xs, ys)
    assert sc["b_p"] == pytest.approx(b_p, rel=0.02)
    assert sc["i_x"] == pytest.approx(dead, rel=0.05)
    assert M.permanent_droop(xs, ys) == pytest.approx(sc["b_p"])
    sc0 = M.static_characteristic(xs, 0.5 - (xs - 1.0) / b_p)
    assert sc0["i_x"] == pytest.approx(0.0, abs=1e-12)
    assert sc0["epsilon"] == pytest.approx(0.0, abs=1e-9)


def test_plateau_means():
    t = np.arange(0, 30, 1.0)
    y = np.repeat([1.0, 2.0, 3.0], 10)
    assert list(M.plateau_means(t, y, [0, 10, 20, 30], hold=3)) == [1.0, 2.0, 3.0]


@settings(max_examples=40, deadline=None)
@given(amp=st.floats(0.01, 1.0), delay=st.integers(1, 50), band=st.floats(0.001, 0.05))
def test_properties_of_step_with_delay(amp, delay, band):
    t = np.arange(0, 20, T)
    k0 = 50
    y = np.zeros_like(t)
    y[k0 + delay:] = amp
    # no overshoot, one crossing, settles exactly when it steps
    assert M.overshoot(t, y, t[k0], 0.0, amp) == 0.0
    assert M.dead_time(t, y, t[k0], amp / 2) == pytest.approx(delay * T, abs=1e-9)
    assert M.settling_time(t, y, t[k0], amp, min(band, amp / 2)) == pytest.approx(delay * T, abs=1e-9)
    assert M.count_overshoots(t, y, t[k0], 0.0, amp, band) == 0
