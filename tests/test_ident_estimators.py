"""The identification library's estimators on synthetic data with known answers (hil/ident):
LS, RLS, ELS (ARMAX), IV, COR, COR-LS, order tests, whiteness, the model conversions and the
delta method."""
from __future__ import annotations

import numpy as np
import pytest
from scipy import signal

from hil.ident import convert as C
from hil.ident import least_squares as L
from hil.ident.correlation import cor_impulse, cor_ls
from hil.ident.order import aic, f_test, select_order, whiteness
from hil.ident.prbs import bits, excitation_order

RNG = np.random.default_rng(7)
A2 = np.array([1.0, -1.5, 0.7])          # poles 0.75 +- 0.37j
B2 = np.array([0.0, 1.0, 0.5])


def _arx_data(N=4000, noise=0.05, colored=False):
    u = bits(10, 3, N)
    e = RNG.standard_normal(N) * noise
    v = signal.lfilter([1.0, 0.8], [1.0], e) if colored else e
    y = signal.lfilter(B2, A2, u) + signal.lfilter([1.0], A2, v)
    return u, y


def test_ls_recovers_arx_with_white_equation_error_and_rls_ends_on_it():
    u, y = _arx_data()
    reg = L.regression(y, [u], 2, 2, 1)
    f = L.ls(reg)
    assert np.allclose(f.theta, [-1.5, 0.7, 1.0, 0.5], atol=0.02)
    assert np.all(np.abs(f.theta - [-1.5, 0.7, 1.0, 0.5]) < 4 * f.std())
    r = L.rls(reg)
    assert np.allclose(r.theta, f.theta, atol=1e-4)
    assert r.extra["trajectory"].shape == (reg.Y.size, 4)
    rf = L.rls(reg, lam=0.995)                # forgetting: a windowed estimate (~200 samples), still close
    assert np.allclose(rf.theta, [-1.5, 0.7, 1.0, 0.5], atol=0.05)
    with pytest.raises(ValueError):
        L.rls(reg, lam=1.5)


def test_els_removes_the_bias_of_ls_with_coloured_noise():
    u, y = _arx_data(N=6000, noise=0.3, colored=True)
    biased = L.ls(L.regression(y, [u], 2, 2, 1)).theta
    f = L.els(y, [u], 2, 2, 1, 1)
    assert np.abs(biased[:2] - [-1.5, 0.7]).max() > 0.02
    assert np.allclose(f.theta[:4], [-1.5, 0.7, 1.0, 0.5], atol=0.02)
    assert f.c == pytest.approx([1.0, 0.8], abs=0.05)
    assert np.all(np.abs(f.theta[:4] - [-1.5, 0.7, 1.0, 0.5]) < 4 * f.std()[:4])


def test_iv_is_consistent_with_a_noisy_regressor():
    N = 8000
    x = signal.lfilter([0.2], [1.0, -0.8], bits(9, 5, N))       # smooth true input
    y = signal.lfilter([0.5, 0.3], [1.0, -0.9], x)
    xm = x + 0.2 * RNG.standard_normal(N)                         # measured with noise
    ym = y + 0.05 * RNG.standard_normal(N)
    reg = L.regression(ym, [xm], 1, 2, 0)
    ls_theta = L.ls(reg).theta
    Z = L.regression(L.simulate(np.r_[1, -0.9], [np.r_[0.5, 0.3]], [x]), [x], 1, 2, 0).Phi
    f = L.iv(reg, Z, sources=[([1.0, -0.9], 0.05 ** 2), ([-0.5, -0.3], 0.2 ** 2)])
    assert abs(ls_theta[0] + 0.9) > 0.01
    assert np.allclose(f.theta, [-0.9, 0.5, 0.3], atol=0.02)
    assert np.all(np.abs(f.theta - [-0.9, 0.5, 0.3]) < 4 * f.std())


def test_cor_pulse_response_and_cor_ls_from_the_m_sequence():
    n, a = 8, 0.5
    N = (1 << n) - 1
    u = bits(n, 9, 3 * N) * a
    y = signal.lfilter(B2, A2, u) + 0.01 * RNG.standard_normal(u.size)
    cor = cor_impulse(u, y, n, a, 0.1)
    g_true = signal.dimpulse((B2, A2, 0.1), n=N)[1][0].ravel()
    assert cor.periods == 2
    assert np.allclose(cor.g[:40], g_true[:40], atol=0.01)
    aa, bb = cor_ls(cor, n, a, 2, 2)
    assert np.allclose(aa, A2, atol=0.01) and np.allclose(bb, B2, atol=0.02)
    with pytest.raises(ValueError, match="whole PRBS periods"):
        cor_impulse(u[:N], y[:N], n, a, 0.1)


def test_order_tests_find_the_true_order():
    u, y = _arx_data(N=3000, noise=0.05)
    fits = {na: L.ls(L.regression(y, [u], na, na, 1, first=4)) for na in (1, 2, 3, 4)}
    table = select_order(fits, fits[1].residuals.size)
    assert table.chosen_f == 2 and table.chosen_aic in (2, 3)
    t, crit, sig = f_test(1.0, 2, 0.5, 4, 1000)
    assert sig and t > crit
    assert aic(0.5, 4, 1000) < aic(1.0, 2, 1000)


def test_whiteness_band():
    w = whiteness(RNG.standard_normal(5000), lags=40)
    assert w["fraction_outside"] < 0.1 and w["band"] == pytest.approx(2.576 / np.sqrt(5000), rel=1e-3)
    w2 = whiteness(signal.lfilter([1.0], [1.0, -0.9], RNG.standard_normal(5000)), lags=40)
    assert w2["fraction_outside"] > 0.5


@pytest.mark.parametrize("num, den, T", [([1.0], [0.1, 1.0], 0.02), ([-2.0, 1.0], [0.05, 0.6, 1.0], 0.1),
                                         ([1.0], [0.025, 0.55, 1.0], 0.02)])
def test_zoh_inverse_round_trip(num, den, T):
    a, b = C.continuous_to_zoh(num, den, T)
    n2, d2, dead = C.zoh_to_continuous(a, b, T)
    want_n, want_d = C.normalize(num, den)
    assert dead == 0.0
    assert np.allclose(d2, want_d, rtol=1e-8) and np.allclose(n2[-want_n.size:], want_n, rtol=1e-7, atol=1e-10)


def test_zoh_inverse_refuses_non_physical_models_and_reports_dead_time():
    with pytest.raises(C.NonPhysicalFit, match="negative real axis"):
        C.zoh_to_continuous([1.0, 0.5], [0.0, 1.0], 0.1)
    with pytest.raises(C.NonPhysicalFit, match="unit circle"):
        C.zoh_to_continuous([1.0, -1.2], [0.0, 1.0], 0.1)
    a, b = C.continuous_to_zoh([1.0], [1.0, 1.0], 0.1)
    _, _, dead = C.zoh_to_continuous(a, np.r_[0.0, 0.0, b[1:]], 0.1)
    assert dead == pytest.approx(0.1)


def test_tustin_inverse_of_a_first_order_trapezoid_model():
    T, tau, k = 0.02, 2.0, 3.0
    z = (2 * tau - T) / (2 * tau + T)          # bilinear image of 1/(tau s + 1)
    g = k * T / (2 * tau + T)
    num, den = C.tustin_to_continuous([1.0, -z], [g, g], T)
    assert np.allclose(den, [tau, 1.0]) and np.allclose(num[-1], k) and abs(num[0]) < 1e-9 if num.size > 1 else True


def test_hankel_realization_is_exact_on_a_pulse_response():
    g = signal.dimpulse((B2, A2, 1.0), n=10)[1][0].ravel()
    a, b = C.hankel_realization(g, 2)
    assert np.allclose(a, A2) and np.allclose(b, B2)


def test_delta_method_matches_the_analytic_variance():
    cov = np.diag([0.01 ** 2, 0.02 ** 2])
    v, c = C.propagate(lambda t: np.array([t[0] * t[1], t[0] / t[1]]), np.array([2.0, 4.0]), cov)
    assert v == pytest.approx([8.0, 0.5])
    assert c[0, 0] == pytest.approx(4.0 ** 2 * 1e-4 + 2.0 ** 2 * 4e-4, rel=1e-5)


def test_persistent_excitation_order():
    assert excitation_order(np.ones(500)) == 0
    assert excitation_order(np.sin(0.3 * np.arange(5000)), 6) == 2   # one sine: order 2
    assert excitation_order(bits(9, 1, 511), 8) == 8
